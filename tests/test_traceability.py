"""Traceability: the record of what produced a run, in the runs row, the log, the summary, the report."""

from __future__ import annotations

import datetime as dt

import pytest

from seamtrack.configfile import ConfigError
from seamtrack.sensor.config import default_sensor_text, load_sensor_config
from seamtrack.traceability import TraceError, trace_of


def _head(extra_top: str = "", calibration: str = "") -> str:
    text = default_sensor_text().replace('name = "reference"', f'name = "reference"\n{extra_top}', 1)
    return text + (f"\n[calibration]\n{calibration}\n" if calibration else "")


def test_the_record_names_serials_dates_and_the_files_hash():
    text = _head('serial = "SH-7"', "date = 2026-01-10\nvalid_until = 2026-07-10")
    t = trace_of(
        sensor_text=text, robot_text='serial = "R-1"\n', part="P", seam_id="S", operator="O", today=dt.date(2026, 3, 1)
    )
    assert (t.part, t.seam_id, t.operator, t.robot_serial, t.sensor_serial) == ("P", "S", "O", "R-1", "SH-7")
    assert (t.calibration_date, t.calibration_valid_until, t.calibration_expired) == ("2026-01-10", "2026-07-10", False)
    assert t.warnings() == []
    # one changed character of the head file is another calibration
    assert trace_of(sensor_text=text + " ", robot_text=None).calibration_sha256 != t.calibration_sha256


def test_an_expired_calibration_is_a_warning_and_a_flag():
    text = _head(calibration='date = "2025-01-01"\nvalid_until = "2025-07-01"')
    t = trace_of(sensor_text=text, robot_text=None, today=dt.date(2025, 7, 2))
    assert t.calibration_expired is True
    assert len(t.warnings()) == 1 and "expired on 2025-07-01" in t.warnings()[0]
    assert trace_of(sensor_text=_head(), robot_text=None).calibration_expired is None  # no expiry stated


@pytest.mark.parametrize(
    "cal",
    ['date = "yesterday"', "date = 2026-02-01\nvalid_until = 2026-01-01", "date = 2026-01-01\nexpires = 2027-01-01"],
)
def test_the_head_loader_refuses_a_bad_calibration_table_naming_it(tmp_path, cal):
    p = tmp_path / "h.toml"
    p.write_text(_head(calibration=cal), encoding="utf-8")
    with pytest.raises(ConfigError, match="calibration"):
        load_sensor_config(p)
    # the record reads the table by the same schema: the same field is named
    with pytest.raises(ConfigError) as by_loader:
        load_sensor_config(p)
    with pytest.raises(TraceError) as by_record:
        trace_of(sensor_text=_head(calibration=cal), robot_text=None)
    field = str(by_record.value).split(":")[0]
    assert field.startswith("calibration") and field in str(by_loader.value)


def test_a_run_records_its_trace_in_the_row_the_log_and_the_summary(tmp_path):
    from mcap.records import Metadata

    from seamtrack.assembly import RunSpec, run
    from seamtrack.records.mcap_read import LogFile
    from seamtrack.records.store import Store

    head = tmp_path / "h.toml"
    head.write_text(_head('serial = "SH-9"', "date = 2020-01-01\nvalid_until = 2020-06-01"), encoding="utf-8")
    out = run(
        RunSpec(
            sensor_path=str(head),
            max_images=2,
            out_dir=tmp_path / "run",
            db_path=tmp_path / "r.db",
            part="P-1",
            seam_id="S-2",
            operator="ana",
        )
    )
    tr = out.summary["traceability"]
    assert tr["calibration_expired"] is True and tr["warnings"]
    with Store(tmp_path / "r.db") as st:
        row = st.run(out.recording.run_id)
    assert (row["part_id"], row["seam_id"], row["operator"], row["sensor_serial"]) == ("P-1", "S-2", "ana", "SH-9")
    assert row["calibration_sha256"] == tr["calibration_sha256"] and row["calibration_expired"] is True
    log = LogFile(tmp_path / "run" / "run.mcap")
    meta = next(
        dict(m.metadata) for m in log.records(break_chunks=False) if isinstance(m, Metadata) and m.name == "seamtrack"
    )
    assert meta["trace.part"] == "P-1" and meta["trace.calibration_sha256"] == tr["calibration_sha256"]
