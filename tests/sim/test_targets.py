"""The calibration plate as the true camera sees it, and the heads drawn off the drawing."""

from __future__ import annotations

import math

import numpy as np

from seamtrack.calibration.board import Board
from seamtrack.calibration.detect import detect_board
from seamtrack.geometry import Pose2
from seamtrack.sensor import reference_head
from seamtrack.sensor.head_file import mount_angles
from seamtrack.sim.targets import BuildTolerances, Placement, TargetRenderer, draw_true_head, plate_pose


def test_drawn_heads_stay_within_the_build_tolerances():
    nom = reference_head()
    tol = BuildTolerances()
    for seed in range(20):
        h = draw_true_head(nom, seed, tol)
        assert abs(h.camera.fx / nom.camera.fx - 1) <= tol.focal_frac
        assert abs(h.camera.cx - nom.camera.cx) <= tol.principal_px
        assert np.all(np.abs(h.T_base_cam.t - nom.T_base_cam.t) <= tol.mount_mm + 1e-12)
        assert np.all(np.abs(np.degrees(mount_angles(h))) <= tol.mount_deg + 1e-9)
        for a, b in zip(h.lasers, nom.lasers, strict=False):
            assert abs(a.x_mm - b.x_mm) <= tol.laser_mm
            assert abs(math.degrees(a.tilt - b.tilt)) <= tol.laser_deg


def test_plate_corners_are_found_where_the_true_head_images_them():
    board = Board()
    true = draw_true_head(reference_head(), 5)
    target = TargetRenderer(board, true, "ideal", 5)
    T = plate_pose(board, Placement(75.0, 3.0, board.thickness_mm + 5.0, yaw_deg=3.0, roll_deg=8.0))
    det = detect_board(target.render(T, Pose2(), laser=False), board)
    assert det, det.reason
    expected = true.project_base(T.apply(det.object_points))
    err = np.linalg.norm(det.image_points - expected, axis=1)
    # pixel-area integration and a symmetric blur leave the corners where the geometry puts
    # them; what is left is the detector's own sub-pixel error on a sharp-edged print
    assert np.sqrt(np.mean(err**2)) < 0.15


def _band_under_stripes(noise: str, y_mm: float = 0.0):
    """A seed-6 head and the plate flat on the skin with its blank band under the TRUE stripes."""
    board = Board()
    true = draw_true_head(reference_head(), 6)
    target = TargetRenderer(board, true, noise, 6)
    x_mid = float(np.mean([true.stripe_on_plane(l, 0.0, board.thickness_mm)[0] for l in true.lasers]))
    return board, true, target, x_mid, plate_pose(board, Placement(x_mid, y_mm, board.thickness_mm))


def test_laser_on_adds_light_only_along_the_sheets():
    board, true, target, _, T = _band_under_stripes("ideal")
    on = target.irradiance(T, laser=True)
    off = target.irradiance(T, laser=False)
    extra = on - off
    rows = {l.name: true.project_base(true.stripe_on_plane(l, 0.0, board.thickness_mm))[1] for l in true.lasers}
    col = true.camera.width // 2
    for v in rows.values():
        assert extra[int(round(v)), col] > 0.3
    far = [r for r in range(true.camera.height) if all(abs(r - v) > 8 for v in rows.values())]
    assert np.max(extra[far, col]) < 0.02


def test_plate_speckle_is_frozen_while_nothing_moves_and_renews_when_the_plate_travels():
    # speckle is the lit print's own structure through the optics: the same plate under the same
    # camera shows the same pattern frame after frame; laid again elsewhere it is a new one
    board, true, target, x_mid, T = _band_under_stripes("realistic")
    target.render(T, laser=True)
    first = target.irradiance(T, laser=True)
    target.render(T, laser=True)
    assert target.travel_mm == 0.0
    np.testing.assert_array_equal(target.irradiance(T, laser=True), first)
    moved = plate_pose(board, Placement(x_mid, 20.0, board.thickness_mm))
    target.render(moved, laser=True)
    target.render(T, laser=True)  # back where it was: the travel has renewed the pattern
    assert target.travel_mm > 10.0
    again = target.irradiance(T, laser=True)
    rows = [int(round(true.project_base(true.stripe_on_plane(l, 0.0, board.thickness_mm))[1])) for l in true.lasers]
    a, b = first[rows].ravel(), again[rows].ravel()
    # the same light, another grain: the two frames' stripe rows are far from identical
    assert np.corrcoef(a, b)[0, 1] < 0.95 and abs(a.mean() / b.mean() - 1) < 0.1
