"""The calibrated head file carries its [calibration] table: when, until when, by whom."""

from __future__ import annotations

import datetime as _dt
import tomllib
from types import SimpleNamespace

import numpy as np
import pytest

from seamtrack.calibration.head_out import calibrated_head_toml, calibration_table_lines
from seamtrack.sensor import reference_head
from seamtrack.sensor.config import load_sensor_config
from seamtrack.traceability import calibration_dates


def _cal():
    """The parts of a Calibration the head file's text is made from."""
    mount = SimpleNamespace(turn_rms_mm=0.01, creep_rms_mm=0.002)
    camera = SimpleNamespace(rms_px=0.1, views=(1, 2, 3))
    lasers = {"a": SimpleNamespace(rms_mm=0.004, n_points=900, n_views=24)}
    return SimpleNamespace(
        head=reference_head(),
        mount=mount,
        camera=camera,
        lasers=lasers,
        std={},
        params={},
        covariance=None,
        n_replicates=0,
    )


def test_the_head_file_says_when_it_was_calibrated_and_until_when_it_holds(tmp_path):
    now = _dt.datetime(2026, 12, 15, 9, 30, tzinfo=_dt.UTC)
    text = calibrated_head_toml(_cal(), source="set/", now=now, valid_days=30, by="J. Smith, procedure CAL-7")
    path = tmp_path / "head.toml"
    path.write_text(text)
    load_sensor_config(path)  # the --sensor loader takes it (schema: sensor.head_schema.CalibrationTable)
    assert calibration_dates(tomllib.loads(text)) == (_dt.date(2026, 12, 15), _dt.date(2027, 1, 14))
    assert tomllib.loads(text)["calibration"]["by"] == "J. Smith, procedure CAL-7"


def test_a_quote_in_by_stays_a_string():
    lines = calibration_table_lines(_dt.date(2026, 1, 1), valid_days=0, by='the "night" shift')
    assert tomllib.loads("\n".join(lines))["calibration"]["by"] == 'the "night" shift'


def test_a_negative_validity_is_refused():
    with pytest.raises(ValueError, match="valid_days"):
        calibration_table_lines(_dt.date(2026, 1, 1), valid_days=-1, by="x")


def test_the_covariance_table_and_the_calibration_table_both_parse(tmp_path):
    cal = _cal()
    cal.std = {"camera.fx": 0.8, "camera.fy": 0.8}
    cal.params = {"camera.fx": 1.0, "camera.fy": 1.0}
    cal.covariance = np.array([[0.64, 0.6], [0.6, 0.64]])
    doc = tomllib.loads(calibrated_head_toml(cal, source="s", now=_dt.datetime(2026, 12, 1, tzinfo=_dt.UTC)))
    assert "covariance" in doc["uncertainty"] and doc["calibration"]["valid_until"] == _dt.date(2026, 12, 31)
