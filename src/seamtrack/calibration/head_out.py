"""The calibrated head file: the ``--sensor`` format with the uncertainties of the calibration
and its ``[calibration]`` table (date, valid_until, by: the records' traceability)."""

from __future__ import annotations

import datetime as _dt

from seamtrack.sensor.head_file import head_toml

__all__ = ["calibrated_head_toml", "calibration_table_lines", "VALID_DAYS"]

#: How long a calibration holds by default (days): the drift check compares one month's
#: calibration with the next (`seamtrack calibrate compare`), so a month.
VALID_DAYS = 30


def calibration_table_lines(date: _dt.date, *, valid_days: int, by: str) -> list[str]:
    """The head file's ``[calibration]`` table (sensor.head_schema.CalibrationTable), as TOML lines."""
    if valid_days < 0:
        raise ValueError(f"valid_days must be at least 0, got {valid_days}")
    until = date + _dt.timedelta(days=valid_days)
    quoted = by.replace("\\", "\\\\").replace('"', '\\"')
    return [
        "# When this head was calibrated and the last day the calibration holds (runs after it are flagged).",
        "[calibration]",
        f"date = {date.isoformat()}",
        f"valid_until = {until.isoformat()}",
        f'by = "{quoted}"',
    ]


def calibrated_head_toml(
    cal,
    *,
    source: str,
    now: _dt.datetime | None = None,
    valid_days: int = VALID_DAYS,
    by: str = "seamtrack calibrate all",
) -> str:
    """Text of the head file for a :class:`~seamtrack.calibration.pipeline.Calibration`.

    ``now`` (UTC; default the clock) dates the calibration; it holds ``valid_days`` from then.
    """
    now = now if now is not None else _dt.datetime.now(_dt.UTC)
    m = cal.mount
    comment = (
        f"Calibrated by `seamtrack calibrate all` from {source} on {now.strftime('%Y-%m-%d %H:%M UTC')}.\n"
        f"Intrinsics: RMS reprojection {cal.camera.rms_px:.3f} px over {len(cal.camera.views)} views "
        "(k3 held at the drawing's value).\n"
        + "".join(
            f"Laser {n}: plane RMS {f.rms_mm * 1000:.1f} um over {f.n_points} points in {f.n_views} views.\n"
            for n, f in cal.lasers.items()
        )
        + f"Mount: x, y from turning in place (centre wander RMS {m.turn_rms_mm:.3f} mm); yaw against the\n"
        f"measured driving direction (residual creep RMS {m.creep_rms_mm:.3f} mm); height, roll, pitch from the "
        "plate.\n"
        f"Uncertainties: one standard deviation, delete-a-group jackknife over {cal.n_replicates} groups of views,\n"
        "plus the share of the slip's random walks (turn centre, drive) that every view has in common."
    )
    std = cal.std or None
    cov = (list(cal.params), cal.covariance) if cal.covariance is not None else None
    text = head_toml(cal.head, comment=comment, uncertainty=std, covariance=cov)
    return text + "\n" + "\n".join(calibration_table_lines(now.date(), valid_days=valid_days, by=by)) + "\n"
