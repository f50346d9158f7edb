"""A campaign killed mid-way loses only the runs in flight; --resume finishes it as if never stopped."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from seamtrack.campaign.manifest import Manifest, read_manifest
from seamtrack.campaign.spec import load_spec, run_key
from seamtrack.cli import main

SRC = str(Path(__file__).parents[2] / "src")


def _campaign(*args: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([SRC, os.environ.get("PYTHONPATH", "")])}
    # a session of its own, so that the kill takes the campaign and its workers at once
    return subprocess.Popen(
        [sys.executable, "-m", "seamtrack", "campaign", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
    )


def _table(out: Path) -> dict:
    t = json.loads((out / "report.json").read_text(encoding="utf-8"))
    for r in t["runs"]:
        r.pop("wall_s")
    t["overall"].pop("run_wall_s_total")
    return t


def test_killed_mid_way_then_resumed_gives_the_uninterrupted_manifest(small_spec, tmp_path, result_of):
    keys = {run_key(p) for p in load_spec(small_spec).runs()}
    killed = tmp_path / "killed"
    child = _campaign(str(small_spec), "--out", str(killed), "--workers", "1")
    manifest = killed / "manifest.jsonl"
    deadline = time.monotonic() + 240
    try:
        while len(read_manifest(manifest)) < 2 and time.monotonic() < deadline and child.poll() is None:
            time.sleep(0.05)
    finally:
        os.killpg(child.pid, signal.SIGKILL)  # the campaign and its worker, mid-run, as a crash would
        child.wait(timeout=60)
    before = read_manifest(manifest)
    assert 2 <= len(before) < len(keys), child.stderr.read()[-2000:]

    resumed = _campaign(str(small_spec), "--out", str(killed), "--resume", "--json")
    out, err = resumed.communicate(timeout=600)
    assert resumed.returncode == 0, err[-2000:]
    status = json.loads(out)
    assert status["done_before"] == len(before) and status["ran"] == len(keys) - len(before)

    whole = tmp_path / "whole"
    full = _campaign(str(small_spec), "--out", str(whole), "--json")
    _, err = full.communicate(timeout=600)
    assert full.returncode == 0, err[-2000:]

    a, b = read_manifest(manifest), read_manifest(whole / "manifest.jsonl")
    # every run once: nothing finished before the kill was run again, nothing is missing
    assert sorted(ln["key"] for ln in a) == sorted(keys) == sorted(ln["key"] for ln in b)
    # the lines from before the kill are still there, untouched
    assert a[: len(before)] == before
    # run for run the same results (timings aside) and the same report
    assert sorted(map(result_of, a), key=lambda r: r["key"]) == sorted(map(result_of, b), key=lambda r: r["key"])
    assert _table(killed) == _table(whole)


def test_a_folder_that_holds_a_campaign_needs_resume(small_spec, tmp_path):
    out = tmp_path / "c"
    out.mkdir()
    with Manifest(out / "manifest.jsonl") as m:
        m.append({"key": "0" * 16, "params": {}, "error": "x"})
    res = CliRunner().invoke(main, ["campaign", str(small_spec), "--out", str(out)])
    assert res.exit_code == 2 and "--resume" in res.output
    assert len(read_manifest(out / "manifest.jsonl")) == 1


def test_a_torn_last_line_is_ignored_and_cut_on_the_next_append(tmp_path):
    path = tmp_path / "manifest.jsonl"
    with Manifest(path) as m:
        m.append({"key": "a", "n": 1})
    with path.open("ab") as fh:
        fh.write(b'{"key": "b", "n"')  # a kill inside the write
    assert [ln["key"] for ln in read_manifest(path)] == ["a"]
    with Manifest(path) as m:
        m.append({"key": "c", "n": 3})
    assert [ln["key"] for ln in read_manifest(path)] == ["a", "c"]
    assert path.read_bytes().count(b"\n") == 2


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_a_stop_request_stops_the_campaign_with_its_finished_runs_kept(small_spec, tmp_path, signum):
    out = tmp_path / "c"
    child = _campaign(str(small_spec), "--out", str(out), "--workers", "1")
    deadline = time.monotonic() + 240
    while not read_manifest(out / "manifest.jsonl") and time.monotonic() < deadline and child.poll() is None:
        time.sleep(0.05)
    if signum == signal.SIGINT:
        os.killpg(child.pid, signum)  # Ctrl-C reaches the whole foreground group
    else:
        os.kill(child.pid, signum)  # a service manager's stop, to the campaign's process
    _, err = child.communicate(timeout=120)
    lines = read_manifest(out / "manifest.jsonl")
    # 128 + the signal, the shell's convention (five runs of a second or more were still to come)
    assert child.returncode == 128 + int(signum), err[-2000:]
    assert "--resume" in err and "Traceback" not in err
    assert lines and all("summary" in ln and ln["summary"]["ended"] != "interrupted" for ln in lines)
