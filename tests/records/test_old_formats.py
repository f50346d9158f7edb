"""Logs and databases written before a format change still read.

The fixtures were written by seamtrack 0.1.0 (log schema 1, database schema 1)
on a two-image stepwise run on ``straight`` (tests/records/conftest.py's
``record_short_run(images=2, world_name="straight")``), before the record
vocabulary was made one; they are kept as they were written.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

FIXTURES = Path(__file__).parent / "fixtures"
LOG_V1 = FIXTURES / "log-v1.mcap"
DB_V1 = FIXTURES / "runs-v1.db"


def test_replay_reads_a_log_of_schema_1():
    pytest.importorskip("mcap")
    from seamtrack.records.replay import replay
    from seamtrack.sensor.config import load_sensor_config
    from seamtrack.vision.measure import measure

    res = replay(LOG_V1, measure_fn=measure, load_head=lambda text: load_sensor_config(None))
    # both logged images are measured again (whether the vision has changed since is replay's
    # answer, not this test's: the format is what is checked here)
    assert res["images"] == 2
    assert res["identical"] + res["different"] == 2
    assert res["run"]["world"] == "straight"


def test_the_logged_figures_of_schema_1_read_in_todays_vocabulary():
    pytest.importorskip("mcap")
    from seamtrack.records.replay import read_log

    metadata, frames = read_log(LOG_V1)
    got = list(frames)
    assert [idx for idx, _, _ in got] == [0, 1]
    for _, image, logged in got:
        assert image.ndim == 2 and image.dtype.kind == "u"
        assert logged["case"] in ("none", "single", "double")


def test_a_database_of_schema_1_opens_migrated(tmp_path):
    from seamtrack.records.store import SCHEMA_VERSION, Store

    db = tmp_path / "runs.db"
    shutil.copy(DB_V1, db)
    with Store(db) as st:
        assert st.schema_version == SCHEMA_VERSION
        (run,) = st.runs()
        images = st.images(run["id"])
        assert len(images) == 2
        # the columns renamed by the migration keep their values
        assert [r["image_idx"] for r in images] == [0, 1]
        assert all(r["case"] in ("none", "single", "double") for r in images)
        assert "idx" not in images[0] and "case_" not in images[0]


def test_a_log_of_a_newer_schema_is_refused_in_one_line(tmp_path):
    pytest.importorskip("mcap")
    from mcap.writer import Writer

    from seamtrack.records.mcap_log import LOG_SCHEMA
    from seamtrack.records.replay import ReplayError, read_log

    path = tmp_path / "future.mcap"
    with path.open("wb") as fh:
        w = Writer(fh)
        w.start()
        w.add_metadata("seamtrack", {"log_schema": str(LOG_SCHEMA + 1)})
        w.finish()
    with pytest.raises(ReplayError, match=f"log schema {LOG_SCHEMA + 1}, newer"):
        read_log(path)
