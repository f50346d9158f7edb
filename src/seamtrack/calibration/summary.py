"""Plain-data summaries of a calibration's steps (for the CLI's text and JSON, and the report)."""

from __future__ import annotations

import math

from seamtrack.calibration.camera import CameraCalibration
from seamtrack.calibration.mount import MountFit

__all__ = ["camera_summary", "lasers_summary", "mount_summary", "full_summary"]


def camera_summary(cam: CameraCalibration) -> dict:
    return {
        "parameters": cam.params(),
        "std_opencv": cam.std,
        "rms_px": cam.rms_px,
        "views": {v.name: {"corners": v.n_corners, "rms_px": v.rms_px, "tilt_deg": v.tilt_deg} for v in cam.views},
        "rejected": dict(cam.rejected),
        "coverage": cam.coverage,
        "max_tilt_deg": cam.max_tilt_deg,
        "warnings": list(cam.warnings),
    }


def lasers_summary(fits: dict, stripes: dict) -> dict:
    out = {}
    for name, f in fits.items():
        out[name] = {
            "normal_cam": [float(v) for v in f.normal],
            "offset_cam_mm": f.offset,
            "rms_mm": f.rms_mm,
            "points": f.n_points,
            "views": f.n_views,
            "spread_mm": f.spread_mm,
            "std_tilt_deg": [math.degrees(math.sqrt(max(f.cov[i, i], 0.0))) for i in (0, 1)],
            "std_offset_mm": math.sqrt(max(f.cov[2, 2], 0.0)),
            "view_rms_mm": f.view_rms_mm,
        }
    out["rejected"] = {n: sv.reason for n, sv in stripes.items() if not sv}
    return out


def mount_summary(m: MountFit) -> dict:
    roll, pitch, yaw = m.angles_deg
    t = m.T_base_cam.t
    return {
        "x_mm": float(t[0]),
        "y_mm": float(t[1]),
        "z_mm": float(t[2]),
        "roll_deg": roll,
        "pitch_deg": pitch,
        "yaw_deg": yaw,
        "height_rms_mm": m.height_rms_mm,
        "tilt_rms_deg": m.tilt_rms_deg,
        "turn_centre_wander_rms_mm": m.turn_rms_mm,
        "turn_centre_wander_max_mm": m.turn_max_mm,
        "turn_xy_std_mm": [math.sqrt(max(m.turn_cov_xy[i, i], 0.0)) for i in (0, 1)],
        "turn_xy_std_from_walk_mm": [math.sqrt(max(m.turn_walk_cov_xy[i, i], 0.0)) for i in (0, 1)],
        "turn_centre_walk_mm_per_sqrt_rad": list(m.turn_walk_mm_per_sqrt_rad),
        "turn_centre_steps_at_reversals_mm": [float(math.hypot(*v)) for v in m.turn_sweep_shifts_mm],
        "turn_centre_creep_mm_per_rad": [float(v) for v in m.turn_creep_mm_per_rad],
        "turn_span_deg": m.turn_span_deg,
        "turn_scale_vs_odometry": m.turn_scale,
        "drive_span_mm": m.drive_span_mm,
        "drive_scale_vs_odometry": m.drive_scale,
        "creep_residual_rms_mm": m.creep_rms_mm,
        "creep_residual_max_mm": m.creep_max_mm,
        "drive_heading_change_deg": m.drive_heading_change_deg,
        "drive_legs_deg": list(m.drive_legs_deg),
        "driving_direction_std_deg": math.degrees(math.sqrt(max(m.drive_direction_var, 0.0))),
        "driving_direction_std_from_walk_deg": math.degrees(math.sqrt(max(m.drive_direction_walk_var, 0.0))),
        "drive_sideways_walk_mm_per_sqrt_mm": m.drive_walk_mm_per_sqrt_mm,
    }


def full_summary(cal) -> dict:
    return {
        "head": cal.head.name,
        "parameters": {k: {"value": v, "std": cal.std.get(k)} for k, v in cal.params.items()},
        "jackknife_replicates": cal.n_replicates,
        "camera": {k: v for k, v in camera_summary(cal.camera).items() if k not in ("views",)},
        "lasers": lasers_summary(cal.lasers, cal.stripe_views),
        "mount": mount_summary(cal.mount),
    }
