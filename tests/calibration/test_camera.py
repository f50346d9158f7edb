"""Intrinsics from synthetic corner detections: recovery within the noise, outlier views rejected."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from seamtrack.calibration.board import Board
from seamtrack.calibration.camera import calibrate_camera
from seamtrack.calibration.detect import BoardDetection
from seamtrack.geometry import rotation_xyz
from seamtrack.sensor import reference_head

BOARD = Board()


def _views(camera, rng, noise_px=0.05, n=14):
    pts = BOARD.corner_points()
    centre = np.array([BOARD.field_size_mm[0] / 2, BOARD.pattern_size_mm[1] / 2, 0.0])
    out = []
    for k in range(n):
        R = rotation_xyz(
            math.radians(rng.uniform(-20, 20)), math.radians(rng.uniform(-20, 20)), math.radians(rng.uniform(-5, 5))
        )
        t = np.array([rng.uniform(-10, 10), rng.uniform(-5, 5), rng.uniform(140, 170)]) - R @ centre
        pc = pts @ R.T + t
        px = camera.project(pc)
        ok = (px[:, 0] > 0) & (px[:, 0] < camera.width - 1) & (px[:, 1] > 0) & (px[:, 1] < camera.height - 1)
        ids = np.flatnonzero(ok)
        img = px[ok] + noise_px * rng.standard_normal((ok.sum(), 2))
        out.append((f"v{k}", BoardDetection(ids, img, pts[ok], 20, 0)))
    return out


def test_intrinsics_are_recovered_within_their_reported_uncertainty():
    nominal = reference_head().camera
    true = replace(
        nominal,
        fx=nominal.fx * 1.01,
        fy=nominal.fy * 1.01,
        cx=nominal.cx + 12,
        cy=nominal.cy - 9,
        dist=(-0.055, 0.012, 0.0003, -0.0002, 0.0),
    )
    cal = calibrate_camera(_views(true, np.random.default_rng(4)), nominal)
    assert 0.03 < cal.rms_px < 0.08  # the 0.05 px corner noise, per axis times sqrt(2) at most
    for name, value in zip(("fx", "fy", "cx", "cy"), (true.fx, true.fy, true.cx, true.cy), strict=False):
        assert abs(cal.params()[name] - value) < 5 * cal.std[name] + 1e-6, name


def test_a_view_with_wrong_correspondences_is_rejected_with_its_error():
    nominal = reference_head().camera
    views = _views(nominal, np.random.default_rng(5))
    name, det = views[3]
    shuffled = det.image_points[np.random.default_rng(0).permutation(det.n)]
    views[3] = (name, BoardDetection(det.ids, shuffled, det.object_points, det.n_markers, 0))
    cal = calibrate_camera(views, nominal)
    assert [r[0] for r in cal.rejected] == [name] and "reprojection error" in cal.rejected[0][1]
    assert cal.rms_px < 0.1
