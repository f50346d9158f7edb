"""The results database: schema, versions, refusals, round trip."""

from __future__ import annotations

import sqlite3

import pytest

from seamtrack.records.store import APPLICATION_ID, SCHEMA_VERSION, RunInfo, Store, StoreError, UnknownRun
from seamtrack.records.tolerances import Tolerances


def _info(**kw):
    base = {
        "controller": "stepwise",
        "simulated": True,
        "software_version": "test",
        "tolerances_json": Tolerances().to_json(),
        "world": "w",
        "noise": "ideal",
        "seed": 3,
    }
    base.update(kw)
    return RunInfo(**base)


def _image(idx):
    return {
        "image_idx": idx,
        "t_s": 0.1 * idx,
        "odom_x_mm": 1.0,
        "odom_y_mm": 2.0,
        "odom_yaw_rad": 0.1,
        "path_mm": 0.0,
        "case": "single",
        "n_seams": 1,
        "command": "[]",
        "search": 0,
        "finished": 0,
        "lost": 0,
    }


def _reading(idx, gap=1.0, flush=0.1):
    return {
        "image_idx": idx,
        "line": 0,
        "stripe": "a",
        "x_mm": 65.0,
        "y_mm": 1.0,
        "odom_x_mm": 0.0,
        "odom_y_mm": 0.0,
        "s_mm": 10.0 * idx,
        "s_frame": "odom",
        "leg": 0,
        "leg_source": "odom",
        "gap_mm": gap,
        "flush_mm": flush,
    }


def test_new_database_is_wal_with_version_and_application_id(tmp_path):
    with Store(tmp_path / "a.db", create=True) as st:
        c = st.conn
        assert c.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert c.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID
        assert st.schema_version == SCHEMA_VERSION
        assert st.integrity_check() == "ok"


def test_run_images_and_readings_round_trip(tmp_path):
    with Store(tmp_path / "a.db", create=True) as st:
        rid = st.begin_run(_info(seam_polylines=[[[0, 0], [1, 1]]]))
        for i in range(3):
            st.add_image(rid, _image(i), [_reading(i), _reading(i, gap=2.0)])
        st.end_run(rid, "finished", "done", {"images": 3})
    with Store(tmp_path / "a.db") as st:
        run = st.run(rid)
        assert (run["n_images"], run["n_readings"], run["state"]) == (3, 6, "finished")
        assert run["summary"] == {"images": 3} and run["seam_polylines"] == [[[0, 0], [1, 1]]]
        assert [i["image_idx"] for i in st.images(rid)] == [0, 1, 2]
        assert sorted({r["gap_mm"] for r in st.readings(rid)}) == [1.0, 2.0]


def test_a_run_that_never_ended_is_running_while_its_process_lives(tmp_path):
    with Store(tmp_path / "a.db", create=True) as st:
        rid = st.begin_run(_info())
        assert st.run(rid)["state"] == "running"  # this very process
        st.conn.execute("UPDATE runs SET pid = 2147483000 WHERE id = ?", (rid,))
        assert st.run(rid)["state"] == "killed"


def test_missing_database_is_refused_for_reading(tmp_path):
    with pytest.raises(StoreError, match="no results database"):
        Store(tmp_path / "none.db")
    assert not (tmp_path / "none.db").exists()


def test_a_foreign_sqlite_file_is_refused_and_left_alone(tmp_path):
    p = tmp_path / "other.db"
    c = sqlite3.connect(p)
    c.execute("CREATE TABLE t (x)")
    c.commit()
    c.close()
    before = p.read_bytes()
    for create in (False, True):
        with pytest.raises(StoreError, match="not a seamtrack results database"):
            Store(p, create=create)
    assert p.read_bytes() == before


def test_a_newer_schema_is_refused_not_misread(tmp_path):
    p = tmp_path / "new.db"
    Store(p, create=True).close()
    c = sqlite3.connect(p)
    c.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    c.commit()
    c.close()
    with pytest.raises(StoreError, match="newer than this seamtrack reads"):
        Store(p)


def test_a_corrupt_file_is_refused(tmp_path):
    p = tmp_path / "bad.db"
    p.write_bytes(b"this is not a database at all" * 100)
    with pytest.raises(StoreError, match="not a usable seamtrack database"):
        Store(p)
    with pytest.raises(StoreError):
        Store(p, create=True)


def test_unknown_run_says_how_many_there_are(tmp_path):
    with Store(tmp_path / "a.db", create=True) as st:
        st.begin_run(_info())
        with pytest.raises(UnknownRun, match="no run 7 .*1 run;"):
            st.run(7)


def test_an_image_and_its_readings_are_committed_together(tmp_path):
    with Store(tmp_path / "a.db", create=True) as st:
        rid = st.begin_run(_info())
        with pytest.raises(sqlite3.IntegrityError):
            st.add_image(rid, _image(0), [_reading(0), {**_reading(0), "stripe": None}])  # NOT NULL fails
        assert st.images(rid) == [] and st.readings(rid) == []


def test_a_zero_byte_file_is_a_new_database_not_a_foreign_one(tmp_path):
    # what a process killed while creating the database leaves (issue 11, item 16)
    p = tmp_path / "new.db"
    p.touch()
    with Store(p) as st:  # reading: an empty database, nothing written
        assert st.runs() == []
        with pytest.raises(UnknownRun, match="no runs yet"):
            st.run(1)
    assert p.read_bytes() == b""
    with Store(p, create=True) as st:  # recording: made as if new
        assert st.schema_version == SCHEMA_VERSION
        assert st.begin_run(_info()) == 1


def test_reading_a_zero_byte_database_lists_no_runs(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    p = tmp_path / "new.db"
    p.touch()
    env_src = str(Path(__file__).parents[2] / "src")
    out = subprocess.run(
        [sys.executable, "-m", "seamtrack", "runs", "--db", str(p)],
        capture_output=True,
        text=True,
        env={"PYTHONPATH": env_src, "PATH": "/usr/bin:/bin"},
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert "no runs in" in out.stdout
