"""The calibrated head file: the ``--sensor`` format with the uncertainties of the calibration."""

from __future__ import annotations

import datetime as _dt

from seamtrack.sensor.head_file import head_toml

__all__ = ["calibrated_head_toml"]


def calibrated_head_toml(cal, *, source: str) -> str:
    """Text of the head file for a :class:`~seamtrack.calibration.pipeline.Calibration`."""
    m = cal.mount
    comment = (
        f"Calibrated by `seamtrack calibrate all` from {source} on "
        f"{_dt.datetime.now(_dt.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}.\n"
        f"Intrinsics: RMS reprojection {cal.camera.rms_px:.3f} px over {len(cal.camera.views)} views "
        "(k3 held at the drawing's value).\n"
        + "".join(f"Laser {n}: plane RMS {f.rms_mm * 1000:.1f} um over {f.n_points} points in {f.n_views} views.\n"
                  for n, f in cal.lasers.items())
        + f"Mount: x, y from turning in place (centre wander RMS {m.turn_rms_mm:.3f} mm); yaw against the\n"
        f"measured driving direction (residual creep RMS {m.creep_rms_mm:.3f} mm); height, roll, pitch from the plate.\n"
        f"Uncertainties: one standard deviation, delete-a-group jackknife over {cal.n_replicates} groups of views."
    )
    std = cal.std or None
    cov = (list(cal.params), cal.covariance) if cal.covariance is not None else None
    return head_toml(cal.head, comment=comment, uncertainty=std, covariance=cov)
