"""Every recorded reading carries its u and U, and the verdict judges the fused readings."""

from __future__ import annotations

import csv
import sqlite3

from seamtrack.records.report import judge
from seamtrack.records.store import Store
from seamtrack.records.tolerances import Tolerances


def test_every_reading_is_stored_with_its_uncertainty(short_run):
    db, _, run_id, result = short_run
    with Store(db) as st:
        rows = st.readings(run_id)
    assert rows
    for r in rows:
        assert r["flush_U95_mm"] > r["flush_u_mm"] > 0
        assert r["flush_U95_mm"] == r["flush_k"] * r["flush_u_mm"]
        if r["gap_mm"] is not None:
            assert r["gap_U95_mm"] > r["gap_u_mm"] >= r["gap_u_sys_mm"] >= 0


def test_the_verdict_judges_fused_readings_which_are_fewer_and_tighter(short_run):
    db, _, run_id, _ = short_run
    with Store(db) as st:
        run, rows = st.run(run_id), st.readings(run_id)
    j = judge(run, rows, Tolerances())
    fused = [r for r in j["judged"] if r["kind"] == "fused" and r["n"] > 1]
    assert fused and j["readings"] < j["raw_readings"]
    # every raw reading is in exactly one judged reading
    members = sorted(i for r in j["judged"] for i in r["members"])
    assert members == list(range(len(rows)))
    # the mean of n frames: its U below its members' (the systematic part stays, the rest averages down)
    for r in fused:
        if r["flush_U95_mm"] is not None:
            assert r["flush_U95_mm"] < max(rows[i]["flush_U95_mm"] for i in r["members"])


def test_a_version_2_database_gains_the_uncertainty_columns(short_run, tmp_path):
    db, _, _, _ = short_run
    old = tmp_path / "v2.db"
    c = sqlite3.connect(old)
    c.executescript("PRAGMA application_id = 1398033201;")
    from seamtrack.records.store import MIGRATIONS, SCHEMA_VERSION, _statements

    for v in (1, 2):
        for stmt in _statements(MIGRATIONS[v]):
            c.execute(stmt)
    c.execute("PRAGMA user_version = 2")
    c.commit()
    c.close()
    with Store(old) as st:
        assert st.schema_version == SCHEMA_VERSION  # migrated on to the newest
        cols = {r[1] for r in st.conn.execute("PRAGMA table_info(readings)")}
    assert {"gap_u_mm", "gap_U95_mm", "flush_u_mm", "flush_U95_mm", "gap_k", "flush_u_sys_mm"} <= cols


def test_the_csv_export_carries_u_and_U(short_run, tmp_path):
    import subprocess
    import sys

    db, _, run_id, _ = short_run
    out = tmp_path / "r.csv"
    p = subprocess.run(
        [sys.executable, "-m", "seamtrack", "export", str(run_id), "--csv", str(out), "--db", str(db)],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(out.open()))
    assert rows and all(float(r["flush_U95_mm"]) > 0 for r in rows)
