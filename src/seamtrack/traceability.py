"""Traceability of a run: which part and seam it measured, with which robot, sensor head and
calibration, by whom, with which software (docs/records.md, "Traceability").

A quality record must say what produced each reading, as a calibration
certificate would: the part and seam identifiers and the operator (given by
the user: ``seamtrack run --part --seam-id --operator``), the robot's and the
sensor head's serial numbers (the ``serial`` field of their files), the
calibration the vision measured with (the SHA-256 of the head file's text,
so that the very file can be found again, and its ``[calibration]`` table's
``date`` and ``valid_until``) and the software version. The same record goes
into the database's runs row, the MCAP log's metadata, summary.json and the
report.

A run with an expired calibration is *warned about*, not refused: the run
still measures and records everything, and every record carries
``calibration_expired = true`` so that no reading of it passes unnoticed;
refusing would lose a run an engineer may want to compare with the
recalibrated head. (A site that must refuse can check the flag before
accepting the verdict.)

Pure functions over the files' text; no project imports but the version.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import tomllib
from dataclasses import asdict, dataclass

from seamtrack import __version__

__all__ = ["Trace", "calibration_dates", "trace_of", "TraceError"]


class TraceError(ValueError):
    """A traceability field that cannot be read (one line naming it)."""


@dataclass(frozen=True)
class Trace:
    """What a run's records say produced them (None: not given)."""

    part: str | None
    seam_id: str | None
    operator: str | None
    robot_serial: str | None
    sensor_serial: str | None
    calibration_sha256: str
    calibration_date: str | None
    calibration_valid_until: str | None
    calibration_expired: bool | None  # None: no expiry stated
    software_version: str

    def to_dict(self) -> dict:
        return asdict(self)

    def warnings(self) -> list[str]:
        """What a user must be told before trusting the run's readings."""
        out = []
        if self.calibration_expired:
            out.append(
                f"the sensor head's calibration expired on {self.calibration_valid_until} "
                f"(calibrated {self.calibration_date or 'on an unstated date'}): recalibrate before "
                "trusting these readings; the run is recorded with calibration_expired = true"
            )
        return out


def calibration_dates(doc: dict) -> tuple[_dt.date | None, _dt.date | None]:
    """(date, valid_until) of a head file's ``[calibration]`` table (parsed TOML), read by its
    settings schema (``sensor.head_schema.CalibrationTable``); TraceError on a bad one."""
    from pydantic import ValidationError

    from seamtrack.configfile import one_line
    from seamtrack.sensor.head_schema import CalibrationTable

    cal = doc.get("calibration")
    if cal is None:
        return None, None
    try:
        table = CalibrationTable.model_validate(cal)
    except ValidationError as exc:
        what = one_line(exc)  # "field: problem", or the problem of the table as a whole
        raise TraceError(f"calibration{'.' if what.split(' ')[0].endswith(':') else ': '}{what}") from None
    return table.date, table.valid_until


def _serial(doc: dict, what: str) -> str | None:
    v = doc.get("serial")
    if v is None:
        return None
    if not isinstance(v, str) or not v.strip():
        raise TraceError(f"{what} serial: expected a non-empty string, got {v!r}")
    return v.strip()


def trace_of(
    *,
    sensor_text: str,
    robot_text: str | None,
    part: str | None = None,
    seam_id: str | None = None,
    operator: str | None = None,
    today: _dt.date | None = None,
) -> Trace:
    """The traceability record of a run measuring with the head file ``sensor_text`` on the robot
    file ``robot_text`` (their serials and the calibration's dates); ``today`` decides expiry (UTC)."""
    try:
        head = tomllib.loads(sensor_text)
        robot = tomllib.loads(robot_text) if robot_text is not None else {}
    except tomllib.TOMLDecodeError as exc:
        raise TraceError(f"not valid TOML ({exc})") from None
    date, until = calibration_dates(head)
    today = today or _dt.datetime.now(_dt.UTC).date()
    return Trace(
        part=part,
        seam_id=seam_id,
        operator=operator,
        robot_serial=_serial(robot, "robot"),
        sensor_serial=_serial(head, "sensor head"),
        calibration_sha256=hashlib.sha256(sensor_text.encode("utf-8")).hexdigest(),
        calibration_date=None if date is None else date.isoformat(),
        calibration_valid_until=None if until is None else until.isoformat(),
        calibration_expired=None if until is None else today > until,
        software_version=__version__,
    )
