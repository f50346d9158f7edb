"""`seamtrack run` records; `runs`, `report`, `export`, `replay`; errors are one line, exit 2, nothing touched."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SRC = str(Path(__file__).parents[2] / "src")


def seamtrack(*args, cwd=None):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([SRC, os.environ.get("PYTHONPATH", "")])}
    return subprocess.run(
        [sys.executable, "-m", "seamtrack", *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
        timeout=300,
    )


def test_run_records_into_the_database_and_says_the_run_id(tmp_path):
    db = tmp_path / "x.db"
    p = seamtrack("run", "--world", "straight", "--noise", "ideal", "--out", tmp_path / "run", "--db", db, "--json")
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["run_id"] == 1 and Path(s["db"]) == db and Path(s["log"]) == tmp_path / "run" / "run.mcap"
    p = seamtrack("runs", "--db", db, "--json")
    (row,) = [json.loads(line) for line in p.stdout.splitlines()]
    assert row["id"] == 1 and row["images"] == s["images"] and row["world"] == "straight"
    assert row["state"] == s["ended"]
    p = seamtrack("replay", tmp_path / "run" / "run.mcap", "--json")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["different"] == 0


def test_report_and_export_of_a_recorded_run(short_run, tmp_path):
    db, _, run_id, _ = short_run
    out = tmp_path / "r.html"
    p = seamtrack("report", run_id, "--db", db, "--out", out)
    assert p.returncode == 0, p.stderr
    assert out.read_text(encoding="utf-8").startswith("<!DOCTYPE html>")
    assert "report written to" in p.stdout
    p = seamtrack("export", run_id, "--db", db, "--csv", tmp_path / "r.csv")
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(open(tmp_path / "r.csv", encoding="utf-8")))
    from seamtrack.records.store import Store

    with Store(db) as st:
        assert len(rows) == st.run(run_id)["n_readings"] > 0
    assert {r["verdict"] for r in rows} <= {"ok", "out", "unknown"}
    assert all(r["s_frame"] in ("world", "odom") for r in rows)


def test_report_with_tighter_tolerances_changes_the_verdict(short_run, tmp_path):
    db, _, run_id, _ = short_run
    tol = tmp_path / "tight.toml"
    tol.write_text("[gap]\nmin_mm = 0.99\nmax_mm = 1.0\n[flush]\nmax_abs_mm = 0.001\n")
    p = seamtrack("report", run_id, "--db", db, "--out", tmp_path / "r.html", "--tolerances", tol)
    assert p.returncode == 0 and "FAIL" in p.stdout


@pytest.mark.parametrize("make", ["unknown-run", "missing-db", "corrupt-db", "foreign-db"])
@pytest.mark.parametrize("command", ["report", "export", "runs"])
def test_errors_are_one_line_exit_2_and_nothing_is_overwritten(short_run, tmp_path, make, command):
    db, _, _, _ = short_run
    target = tmp_path / "db.db"
    run_id = 1
    if make == "unknown-run":
        shutil.copy(db, target)
        run_id = 999
        if command == "runs":
            pytest.skip("runs takes no run id")
    elif make == "corrupt-db":
        target.write_bytes(b"\x00garbage" * 500)
    elif make == "foreign-db":
        import sqlite3

        c = sqlite3.connect(target)
        c.execute("CREATE TABLE runs (id)")
        c.commit()
        c.close()
    before = target.read_bytes() if target.exists() else None
    out = tmp_path / "existing.out"
    out.write_text("keep me")
    args = {
        "report": ["report", run_id, "--db", target, "--out", out],
        "export": ["export", run_id, "--db", target, "--csv", out],
        "runs": ["runs", "--db", target],
    }[command]
    p = seamtrack(*args)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: "), p.stderr
    assert "Traceback" not in p.stderr
    assert out.read_text() == "keep me"
    assert (target.read_bytes() if target.exists() else None) == before


def test_replay_of_a_missing_or_foreign_file_is_one_line_exit_2(tmp_path):
    p = seamtrack("replay", tmp_path / "none.mcap")
    assert p.returncode == 2 and p.stderr.startswith("Error: no log")
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file")
    p = seamtrack("replay", bad)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
