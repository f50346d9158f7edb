"""Laser plane fits on synthetic stripe points: recovery, robustness, conditioning."""

from __future__ import annotations

import numpy as np
import pytest

from seamtrack.calibration.errors import CalibrationError
from seamtrack.calibration.lasers import fit_laser_plane

N = np.array([0.0, 0.5, np.sqrt(0.75)])  # a sheet leaning 30 deg, camera frame
D = 140.0


def _line(z_shift, rng, n=300, noise=0.005):
    """Points of the sheet where a board at some depth cuts it (a line), with noise."""
    e1 = np.array([1.0, 0.0, 0.0])
    e2 = np.cross(N, e1)
    t = np.linspace(-60, 60, n)
    p = D * N + np.outer(t, e1) + z_shift * e2
    return p + noise * rng.standard_normal(p.shape)


def test_plane_through_lines_at_several_heights_is_recovered():
    rng = np.random.default_rng(1)
    pts = [_line(z, rng) for z in (-3.0, -1.0, 1.0, 3.0)]
    f = fit_laser_plane("a", pts, ["v0", "v1", "v2", "v3"])
    assert abs(abs(f.normal @ N) - 1) < 1e-8
    assert abs(f.offset - D) < 0.01
    assert f.rms_mm == pytest.approx(0.005, rel=0.2)


def test_stray_points_do_not_pull_the_plane():
    rng = np.random.default_rng(2)
    pts = [_line(z, rng) for z in (-3.0, -1.0, 1.0, 3.0)]
    pts[1][:15] += N * 0.5  # a reflection: 5 % of a view half a millimetre off the sheet
    f = fit_laser_plane("a", pts, ["v0", "v1", "v2", "v3"])
    assert abs(f.offset - D) < 0.01


def test_one_height_only_is_refused_by_the_conditioning():
    rng = np.random.default_rng(3)
    pts = [_line(0.0, rng) for _ in range(4)]  # four boards at one height: one line
    with pytest.raises(CalibrationError, match="not pinned down"):
        fit_laser_plane("a", pts, ["v0", "v1", "v2", "v3"])
