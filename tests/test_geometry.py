import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from seamtrack.geometry import Pose2, Rigid3, fit_line, rotation_xyz, wrap_angle

coords = st.floats(-5000, 5000)
angles = st.floats(-10, 10)


@given(coords, coords, angles)
def test_pose_composed_with_its_inverse_is_identity(x, y, yaw):
    p = Pose2(x, y, yaw)
    e = p @ p.inverse()
    # 1e-9 relative to 5 m coordinates: floating-point rounding only
    assert abs(e.x) < 1e-8 and abs(e.y) < 1e-8 and abs(e.yaw) < 1e-12


@given(coords, coords, angles, coords, coords)
def test_pose_apply_matches_its_matrix(x, y, yaw, px, py):
    p = Pose2(x, y, yaw)
    expected = (p.matrix() @ np.array([px, py, 1.0]))[:2]
    assert np.allclose(p.apply([px, py]), expected, atol=1e-8)


def test_pose_composition_is_applying_in_turn():
    a, b = Pose2(10, -3, 0.4), Pose2(-7, 2, -1.1)
    pt = np.array([3.0, 4.0])
    assert np.allclose((a @ b).apply(pt), a.apply(b.apply(pt)))


def test_wrap_angle_range():
    v = wrap_angle(np.linspace(-20, 20, 1001))
    assert np.all(v >= -math.pi) and np.all(v < math.pi)


def test_rigid3_inverse_round_trip():
    T = Rigid3(rotation_xyz(0.1, -0.2, 1.3), [4.0, 5.0, -6.0])
    p = np.random.default_rng(0).normal(size=(10, 3)) * 100
    assert np.allclose(T.inverse().apply(T.apply(p)), p)


def test_fit_line_recovers_a_line_and_orders_its_direction():
    t = np.linspace(0, 10, 50)
    pts = np.column_stack([2 + t * math.cos(0.3), -1 + t * math.sin(0.3)])
    fit = fit_line(pts)
    assert fit and fit.rms < 1e-9
    assert np.allclose(fit.direction, [math.cos(0.3), math.sin(0.3)])


def test_fit_line_on_one_point_is_a_falsy_failure_with_a_reason():
    fit = fit_line(np.zeros((1, 2)))
    assert not fit and fit.reason


def test_fit_line_matches_the_principal_axis_of_the_scatter():
    # the closed form against the eigen-decomposition of the same covariance:
    # the same axis (to rounding) and the same residual RMS
    rng = np.random.default_rng(3)
    for _ in range(20):
        ang = rng.uniform(-math.pi, math.pi)
        t = rng.uniform(-30, 30, 40)
        pts = np.column_stack([t * math.cos(ang), t * math.sin(ang)]) + rng.normal(0, 0.5, (40, 2))
        fit = fit_line(pts)
        q = pts - pts.mean(axis=0)
        evals, evecs = np.linalg.eigh(q.T @ q / len(q))
        assert abs(abs(float(fit.direction @ evecs[:, 1])) - 1.0) < 1e-12
        assert math.isclose(fit.rms, math.sqrt(evals[0]), rel_tol=1e-9)


def test_fit_line_weights_count_as_repeated_points():
    rng = np.random.default_rng(4)
    pts = rng.normal(0, 1, (12, 2)) * [10.0, 1.0]
    w = rng.integers(1, 4, 12)
    weighted = fit_line(pts, w)
    repeated = fit_line(np.repeat(pts, w, axis=0))
    assert np.allclose(weighted.point, repeated.point) and math.isclose(weighted.rms, repeated.rms)
    assert abs(abs(float(weighted.direction @ repeated.direction)) - 1.0) < 1e-12


def test_fit_line_of_coincident_points_is_a_falsy_failure():
    fit = fit_line(np.ones((5, 2)))
    assert not fit and fit.reason == "points coincide"
