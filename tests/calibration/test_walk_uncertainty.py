"""The mount's random walks reach the head's stated uncertainty, carried through the whole head."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from seamtrack.calibration.mount import MountFit
from seamtrack.calibration.pipeline import SetMeasurements, walk_covariance
from seamtrack.geometry import Rigid3
from seamtrack.sensor import reference_head


def _chain(turn_cov: np.ndarray, drive_var: float):
    """The reference head as a calibration chain would hold it: its sheets in the camera frame."""
    head = reference_head()
    T = head.T_base_cam
    lasers = {}
    for las in head.lasers:
        n_b = las.normal
        lasers[las.name] = SimpleNamespace(normal=T.R.T @ n_b, offset=las.offset - float(n_b @ T.t))
    mount = MountFit(
        T_base_cam=Rigid3(T.R, T.t),
        height_rms_mm=0.0,
        tilt_rms_deg=0.0,
        turn_rms_mm=0.0,
        turn_max_mm=0.0,
        turn_cov_xy=turn_cov,
        turn_walk_cov_xy=turn_cov,
        turn_walk_mm_per_sqrt_rad=(0.0, 0.0),
        turn_sweep_shifts_mm=np.zeros((0, 2)),
        turn_creep_mm_per_rad=np.zeros(2),
        creep_rms_mm=0.0,
        creep_max_mm=0.0,
        drive_heading_change_deg=0.0,
        drive_direction_var=drive_var,
        drive_direction_walk_var=drive_var,
        drive_walk_mm_per_sqrt_mm=0.0,
        drive_legs_deg=(),
        drive_scale=1.0,
        turn_scale=1.0,
        turn_span_deg=72.0,
        drive_span_mm=48.0,
    )
    m = SetMeasurements(head, 2.0, (0, 0, 1, 1), {}, {}, {}, {})
    return m, SimpleNamespace(camera=head.camera), lasers, mount


KEYS = ["mount.x_mm", "mount.y_mm", "mount.yaw_deg", "laser.a.x_mm", "laser.b.x_mm", "laser.a.yaw_deg"]


def test_the_turn_centres_walk_moves_the_camera_and_the_sheets_with_it():
    """A wander of the turn centre along x misplaces the camera's x from O, and every sheet
    (fitted in the camera's frame) with it, one for one; nothing in y or in the yaw."""
    s = 0.01
    m, cam, lasers, mount = _chain(np.diag([s**2, 0.0]), 0.0)
    C = walk_covariance(m, cam, lasers, mount, KEYS)
    sd = dict(zip(KEYS, np.sqrt(np.clip(np.diag(C), 0, None)), strict=True))
    for k in ("mount.x_mm", "laser.a.x_mm", "laser.b.x_mm"):
        assert math.isclose(sd[k], s, rel_tol=1e-3), (k, sd[k])
    assert sd["mount.y_mm"] < 1e-9 and sd["mount.yaw_deg"] < 1e-9
    # the sheets move together: fully correlated
    i, j = KEYS.index("laser.a.x_mm"), KEYS.index("laser.b.x_mm")
    assert math.isclose(C[i, j], s**2, rel_tol=1e-3)


def test_the_drives_walk_turns_the_mount_and_the_sheets_by_the_direction_s_scatter():
    """The driving direction's scatter is the yaw's, for the camera and for every sheet (their yaws
    are against the same frame); it also swings the camera's position about O by x * angle."""
    a = math.radians(0.01)
    m, cam, lasers, mount = _chain(np.zeros((2, 2)), a**2)
    C = walk_covariance(m, cam, lasers, mount, KEYS)
    sd = dict(zip(KEYS, np.sqrt(np.clip(np.diag(C), 0, None)), strict=True))
    assert math.isclose(sd["mount.yaw_deg"], 0.01, rel_tol=1e-3)
    assert math.isclose(sd["laser.a.yaw_deg"], 0.01, rel_tol=1e-3)
    x_cam = float(mount.T_base_cam.t[0])
    assert math.isclose(sd["mount.y_mm"], abs(x_cam) * a, rel_tol=1e-2)
