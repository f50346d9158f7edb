"""Mecanum kinematics and the limits (seamtrack.robot.mecanum)."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from seamtrack.robot.mecanum import MecanumGeometry, MotionLimits, Twist, integrate_twist, limit_accel, limit_twist

GEOM = MecanumGeometry(40.0, 100.0, 95.0)
LIMITS = MotionLimits(
    max_speed_mm_s=150.0, max_accel_mm_s2=300.0, max_yaw_rate=1.0, max_yaw_accel=3.0, max_wheel_speed=12.0
)
speeds = st.floats(-500, 500, allow_nan=False)
rates = st.floats(-3, 3, allow_nan=False)


@given(speeds, speeds, rates)
def test_forward_inverts_inverse(vx, vy, omega):
    back = GEOM.forward(GEOM.inverse(Twist(vx, vy, omega)))
    assert back.array() == pytest.approx([vx, vy, omega], abs=1e-9)


@given(speeds, speeds, rates)
def test_inverse_of_forward_reproduces_consistent_wheel_speeds(vx, vy, omega):
    wheels = GEOM.inverse(Twist(vx, vy, omega))
    np.testing.assert_allclose(GEOM.inverse(GEOM.forward(wheels)), wheels, atol=1e-9)


def test_equal_wheel_speeds_drive_straight_forward():
    t = GEOM.forward(np.full(4, 2.0))
    assert t.array() == pytest.approx([2.0 * 40.0, 0.0, 0.0])


def test_front_left_alone_pushes_forward_and_right():
    # the roller convention written down in mecanum.py
    t = GEOM.forward(np.array([1.0, 0.0, 0.0, 0.0]))
    assert t.vx > 0 and t.vy < 0 and t.omega < 0


def test_sideways_left_spins_fl_and_rr_backwards():
    w = GEOM.inverse(Twist(0.0, 100.0, 0.0))
    assert np.sign(w).tolist() == [-1, 1, 1, -1]


def test_ccw_rotation_spins_left_wheels_backwards():
    w = GEOM.inverse(Twist(0.0, 0.0, 1.0))
    assert np.sign(w).tolist() == [-1, 1, -1, 1]
    assert abs(w[0]) == pytest.approx(GEOM.k_mm / GEOM.wheel_radius_mm)


@given(speeds, speeds, rates)
def test_limit_twist_keeps_direction(vx, vy, omega):
    t = Twist(vx, vy, omega)
    out = limit_twist(t, LIMITS, GEOM)
    a, b = t.array(), out.array()
    # out = factor * t with 0 < factor <= 1: parallel, same sense, not longer
    assert np.linalg.norm(np.cross(a, b)) <= 1e-9 * max(1.0, np.linalg.norm(a)) ** 2
    assert np.dot(a, b) >= 0
    assert np.linalg.norm(b) <= np.linalg.norm(a) + 1e-12


@given(speeds, speeds, rates)
def test_limit_twist_meets_every_limit(vx, vy, omega):
    out = limit_twist(Twist(vx, vy, omega), LIMITS, GEOM)
    assert out.speed <= LIMITS.max_speed_mm_s * (1 + 1e-12)
    assert abs(out.omega) <= LIMITS.max_yaw_rate * (1 + 1e-12)
    assert np.max(np.abs(GEOM.inverse(out))) <= LIMITS.max_wheel_speed * (1 + 1e-12)


def test_limit_twist_leaves_a_command_within_limits_alone():
    t = Twist(50.0, -20.0, 0.2)
    assert limit_twist(t, LIMITS, GEOM) == t


def test_limit_twist_is_bound_by_the_tightest_limit():
    # 300 mm/s forward: the speed limit (150) is tighter than the wheel limit (12 rad/s * 40 = 480)
    out = limit_twist(Twist(300.0, 0.0, 0.0), LIMITS, GEOM)
    assert out.vx == pytest.approx(150.0)


@given(speeds, speeds, rates, speeds, speeds, rates)
def test_limit_accel_bounds_the_change_and_keeps_its_direction(ax, ay, aw, bx, by, bw):
    cur, tgt, dt = Twist(ax, ay, aw), Twist(bx, by, bw), 0.005
    out = limit_accel(cur, tgt, dt, LIMITS)
    d_out = out.array() - cur.array()
    d_want = tgt.array() - cur.array()
    assert math.hypot(d_out[0], d_out[1]) <= LIMITS.max_accel_mm_s2 * dt * (1 + 1e-9) + 1e-12
    assert abs(d_out[2]) <= LIMITS.max_yaw_accel * dt * (1 + 1e-9) + 1e-12
    assert np.linalg.norm(np.cross(d_out, d_want)) <= 1e-6 * max(1.0, np.linalg.norm(d_want)) ** 2
    assert np.dot(d_out, d_want) >= 0


def test_integrate_twist_matches_fine_integration_of_an_arc():
    d = Twist(100.0, 30.0, 1.2)  # displacement over one step at constant twist
    x = y = th = 0.0
    n = 100_000
    for _ in range(n):
        x += (d.vx * math.cos(th) - d.vy * math.sin(th)) / n
        y += (d.vx * math.sin(th) + d.vy * math.cos(th)) / n
        th += d.omega / n
    # Euler with n steps: error O(|d| * omega / n) ~ 1e-3 mm
    assert integrate_twist(d) == pytest.approx((x, y, th), abs=5e-3)


def test_geometry_rejects_a_non_positive_radius():
    with pytest.raises(ValueError, match="wheel_radius_mm"):
        MecanumGeometry(0.0, 100.0, 95.0)
