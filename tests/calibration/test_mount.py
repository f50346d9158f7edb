"""The mount from exact plate poses of turns and drives (no images): what the method itself does."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from seamtrack.calibration.board import Board
from seamtrack.calibration.errors import CalibrationError
from seamtrack.calibration.mount import MountView, fit_mount
from seamtrack.geometry import Pose2, Rigid3, rotation_xyz
from seamtrack.sensor import reference_head
from seamtrack.sensor.model import camera_looking_down
from seamtrack.sim.calibration_set import head_in_drive_frame
from seamtrack.sim.targets import Placement, plate_pose

BOARD = Board()


def _head():
    h = reference_head()
    T = camera_looking_down(68.3, -0.6, 160.4, math.radians(0.3), math.radians(-0.25), math.radians(0.7))
    return replace(h, T_base_cam=T)


def _view(head, pose: Pose2, kind, T_world_plate, odo=None):
    T_wb = Rigid3(rotation_xyz(0, 0, pose.yaw), np.array([pose.x, pose.y, 0.0]))
    T_cam_plate = (T_wb @ head.T_base_cam).inverse() @ T_world_plate
    return MountView(f"{kind}", kind, T_cam_plate, odo if odo is not None else pose)


def _moves(head, *, drive_deg=0.0, step_mm=(0.0, 0.0), creep_mm_per_rad=(0.0, 0.0), span_deg=18.0):
    T_plate = plate_pose(BOARD, Placement(67.5, 0.0, BOARD.thickness_mm))
    views = []
    angles = np.radians(
        np.concatenate(
            [np.linspace(0, span_deg, 5), np.linspace(span_deg, -span_deg, 9)[1:], np.linspace(-span_deg, 0, 5)[1:]]
        )
    )
    turned = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(angles)))])
    for k, (a, tu) in enumerate(zip(angles, turned, strict=False)):
        o = np.array(creep_mm_per_rad) * tu + (np.array(step_mm) if k >= 5 else 0.0)
        views.append(_view(head, Pose2(o[0], o[1], a), "turn", T_plate))
    d = math.radians(drive_deg)
    for s in (0, 4, 8, 12, 8, 4, 0, -4, -8, -12, -8, -4, 0):
        views.append(_view(head, Pose2(s * math.cos(d), s * math.sin(d), 0.0), "drive", T_plate, Pose2(s, 0, 0)))
    return views


def _check(fit, expect, tol_mm, tol_deg):
    assert np.allclose(fit.T_base_cam.t, expect.T_base_cam.t, atol=tol_mm)
    R_err = fit.T_base_cam.R @ expect.T_base_cam.R.T
    assert math.degrees(math.acos(min(1.0, (np.trace(R_err) - 1) / 2))) < tol_deg


def test_exact_moves_give_the_mount_in_the_driving_direction_frame():
    head = _head()
    fit = fit_mount(_moves(head, drive_deg=0.3), thickness_mm=BOARD.thickness_mm)
    # the yaw is measured against where the base really drives (0.3 deg of creep)
    _check(fit, head_in_drive_frame(head, math.radians(0.3)), 1e-6, 1e-5)
    assert fit.creep_rms_mm < 1e-6


def test_a_turn_centre_that_steps_at_reversals_and_creeps_does_not_bias_the_lever_arm():
    head = _head()
    views = _moves(head, step_mm=(0.03, -0.02), creep_mm_per_rad=(0.0, -0.05))
    fit = fit_mount(views, thickness_mm=BOARD.thickness_mm)
    # a step of 0.03 mm over a 0.6 rad span would bias a one-centre fit by ~0.05 mm
    _check(fit, head, 1e-6, 1e-5)


def test_turns_that_barely_turn_are_refused():
    head = _head()
    with pytest.raises(CalibrationError, match="turns in place span only"):
        fit_mount(_moves(head, span_deg=1.0), thickness_mm=BOARD.thickness_mm)


def test_no_drive_images_is_refused():
    head = _head()
    views = [v for v in _moves(head) if v.kind == "turn"]
    with pytest.raises(CalibrationError, match="straight-drive"):
        fit_mount(views, thickness_mm=BOARD.thickness_mm)


def _drives_with_a_wandering_heading(head, creep_deg: float, rng) -> list[MountView]:
    """Turn views as in _moves, then drives there and back whose heading random-walks by ~0.05 deg
    a move while the rollers keep driving at ``creep_deg`` from the body's (current) x axis."""
    views = [v for v in _moves(head) if v.kind == "turn"]
    T_plate = plate_pose(BOARD, Placement(67.5, 0.0, BOARD.thickness_mm))
    pose, odo = Pose2(), 0.0
    views.append(_view(head, pose, "drive", T_plate, Pose2(odo, 0, 0)))
    creep = math.radians(creep_deg)
    for d in ([8.0] * 3 + [-8.0] * 6 + [8.0] * 3) * 2:
        dh = math.radians(0.05) * rng.standard_normal()
        pose = pose @ Pose2(0.0, 0.0, dh / 2) @ Pose2(d * math.cos(creep), d * math.sin(creep), 0.0)
        pose = pose @ Pose2(0.0, 0.0, dh / 2)
        odo += d
        views.append(_view(head, pose, "drive", T_plate, Pose2(odo, 0, 0)))
    return views


def test_the_driving_direction_is_measured_against_the_body_not_the_wandering_heading():
    """A heading that random-walks while the robot drives turns the path's chord (by ~0.1 deg
    here), not the direction the rollers drive in relative to the body, which tracking needs:
    the plate's rotation in each view shows the heading, and the yaw comes out against the
    rollers' direction to the fit's own precision (exact poses: far below 0.001 deg)."""
    head = _head()
    rng = np.random.default_rng(5)
    views = _drives_with_a_wandering_heading(head, 0.3, rng)
    fit = fit_mount(views, thickness_mm=BOARD.thickness_mm)
    _check(fit, head_in_drive_frame(head, math.radians(0.3)), 1e-4, 1e-3)
