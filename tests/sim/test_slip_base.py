"""The simulated base with wheel slip (seamtrack.sim.slip_base)."""

import functools
import math

import numpy as np
import pytest

from seamtrack.geometry import Pose2
from seamtrack.robot.base import BaseState, MotionFault
from seamtrack.robot.config import load_robot_config
from seamtrack.sim.slip_base import PROFILES, Motors, SlipBase, get_profile

CFG = load_robot_config()
SIDE = 500.0
POS_TOL = 0.25 + CFG.mm_per_count  # one move's closing tolerance + one count
YAW_TOL = 0.002 + CFG.mm_per_count / CFG.geometry.k_mm
FRESH_SEEDS = range(100, 112)  # not the seeds the documented ranges came from

# The documented 5th-95th percentile ranges (slip_base module docstring).
REALISTIC_TURN_SQUARE_MM = (6.0, 54.0)
REALISTIC_TURN_SQUARE_DEG = (1.0, 8.4)


def square_with_turns(profile, seed):
    b = SlipBase(CFG, profile=profile, seed=seed)
    for _ in range(4):
        b.move(SIDE, 0.0, 0.0)
        assert b.wait_until_idle(20.0)
        b.move(0.0, 0.0, math.pi / 2)
        assert b.wait_until_idle(20.0)
    return b


@functools.cache
def square_drift(profile, seed):
    """(position drift mm, heading drift deg, odometry sigma_xy mm) of one square with turns;
    cached because several tests look at the same runs."""
    b = square_with_turns(profile, seed)
    d = drift(b)
    return math.hypot(d.x, d.y), abs(math.degrees(d.yaw)), b.odometry().sigma_xy_mm


def drift(b: SlipBase) -> Pose2:
    """Where the robot truly is, seen from where its odometry says it is."""
    truth_in_odom = b.T_world_odom.inverse() @ b.true_pose
    return b.odometry().pose.inverse() @ truth_in_odom


def test_ideal_odometry_closes_the_square():
    b = square_with_turns("ideal", 0)
    p = b.odometry().pose
    # four moves' tolerances, plus the position error that three turns' yaw
    # tolerance makes over the following sides
    assert math.hypot(p.x, p.y) < 4 * POS_TOL + 3 * SIDE * YAW_TOL
    assert abs(p.yaw) < 4 * YAW_TOL


def test_ideal_odometry_is_the_truth():
    d = drift(square_with_turns("ideal", 0))
    # only encoder quantisation separates them: a few counts
    assert math.hypot(d.x, d.y) < 4 * CFG.mm_per_count
    assert abs(d.yaw) < math.radians(0.1)


def test_realistic_drift_falls_in_the_documented_range():
    pos = [square_drift("realistic", s)[0] for s in FRESH_SEEDS]
    yaw = [square_drift("realistic", s)[1] for s in FRESH_SEEDS]
    lo, hi = REALISTIC_TURN_SQUARE_MM
    inside = sum(lo <= e <= hi for e in pos)
    # a 90 % range: of 12 fresh seeds, 9 or more should fall inside (P ~ 0.97)
    assert inside >= 9, pos
    assert lo <= np.median(pos) <= hi
    lo, hi = REALISTIC_TURN_SQUARE_DEG
    assert sum(lo <= e <= hi for e in yaw) >= 9, yaw


def test_realistic_covariance_covers_the_drift():
    # an honest covariance: the true error is within 2 sigma in most runs
    runs = [square_drift("realistic", s) for s in FRESH_SEEDS]
    within = sum(err <= 2 * sigma for err, _, sigma in runs)
    assert within >= 0.75 * len(runs)


def _single_move_error(profile, seed, forward, left, yaw):
    b = SlipBase(CFG, profile=profile, seed=seed)
    b.move(forward, left, yaw)
    assert b.wait_until_idle(20.0)
    return drift(b)


def test_sideways_moves_slip_more_than_forward_ones():
    fwd = [math.hypot(*_single_move_error("realistic", s, SIDE, 0, 0).xy) for s in FRESH_SEEDS]
    side = [math.hypot(*_single_move_error("realistic", s, 0, SIDE, 0).xy) for s in FRESH_SEEDS]
    assert np.median(side) > 2 * np.median(fwd)


def test_turns_in_place_slip_more_than_straight_moves_do():
    # fractional error: of the angle turned, against of the distance driven
    seeds = range(100, 124)
    turn = [abs(_single_move_error("realistic", s, 0, 0, math.pi / 2).yaw) / (math.pi / 2) for s in seeds]
    fwd = [abs(_single_move_error("realistic", s, SIDE, 0, 0).x) / SIDE for s in seeds]
    assert np.median(turn) > np.median(fwd)


def test_harsh_drifts_more_than_realistic():
    seeds = FRESH_SEEDS[:6]
    real = [square_drift("realistic", s)[0] for s in seeds]
    harsh = [square_drift("harsh", s)[0] for s in seeds]
    assert np.median(harsh) > 2 * np.median(real)


def test_a_seed_reproduces_a_run_exactly():
    def run(seed):
        b = SlipBase(CFG, profile="realistic", seed=seed)
        b.move(300.0, 40.0, 1.0)
        b.wait_until_idle(20.0)
        return b.true_pose, b.odometry().pose

    assert run(5) == run(5)
    assert run(5)[0] != run(6)[0]


def test_time_is_simulated_not_the_wall_clock():
    b = SlipBase(CFG, profile="ideal")
    b.wait(100.0)  # would take 100 s on a wall clock
    assert b.now_s() == pytest.approx(100.0)


def test_the_world_guard_stops_the_robot_where_it_trips():
    def guard(p):
        return "left the skin at x > 50 mm" if p.x > 50.0 else ""

    b = SlipBase(CFG, profile="ideal", guard=guard)
    b.move(200.0, 0.0, 0.0)
    with pytest.raises(MotionFault, match="left the skin"):
        b.wait_until_idle(10.0)
    assert b.status().state is BaseState.FAULT
    # stopped within one step of travel at most at full speed
    assert b.true_pose.x - 50.0 < CFG.limits.max_speed_mm_s * b.step_s
    with pytest.raises(MotionFault):
        b.drive(10.0, 0.0, 0.0)


def test_the_true_pose_starts_at_the_start_pose_and_odometry_at_zero():
    start = Pose2(300.0, 200.0, 0.7)
    b = SlipBase(CFG, profile="ideal", start_pose=start)
    b.move(100.0, 0.0, 0.0)
    b.wait_until_idle(10.0)
    expected = start @ Pose2(100.0, 0.0, 0.0)
    assert (b.true_pose.x, b.true_pose.y) == pytest.approx((expected.x, expected.y), abs=POS_TOL)
    assert b.odometry().pose.x == pytest.approx(100.0, abs=POS_TOL)


def test_motors_follow_pwm_with_their_time_constant():
    m = Motors(free_speed=10.0, tau_s=0.03)
    for _ in range(30):
        m.step(np.full(4, 0.5), 0.001)  # one time constant
    np.testing.assert_allclose(m.speed, 5.0 * (1 - math.exp(-1)), rtol=1e-9)


def test_an_unknown_profile_names_the_choices():
    with pytest.raises(ValueError, match="ideal, realistic, harsh"):
        get_profile("rough")


def test_profiles_order_their_slip_as_documented():
    r = PROFILES["realistic"]
    # sideways and rotation worse than forward, by bias or spread
    assert abs(r.sideways.bias) + r.sideways.spread > abs(r.forward.bias) + r.forward.spread
    assert abs(r.rotation.bias) + r.rotation.spread > abs(r.forward.bias) + r.forward.spread


def test_drive_direction_is_the_direction_the_base_really_drives_straight():
    # creep and forward scale only (no heading drift, no random slip): told to go straight, O
    # moves on a straight line at exactly the plant's drive_direction from the body's x axis
    import math

    from seamtrack.robot.config import load_robot_config
    from seamtrack.sim.slip_base import SlipAxis, SlipBase, SlipProfile

    prof = SlipProfile("creep", forward=SlipAxis(0.0, 0.01, 0.0), creep_fwd=0.05)
    base = SlipBase(load_robot_config(None), profile=prof, seed=1)
    try:
        start = base.true_pose
        for d in (40.0, 40.0, -20.0):
            base.move(d, 0.0, 0.0)
            assert base.wait_until_idle(30.0)
        dx, dy = start.inverse().apply(base.true_pose.xy)
        assert abs(base.plant.drive_direction) > math.radians(0.05)  # this seed's robot does creep
        assert math.isclose(math.atan2(dy, dx), base.plant.drive_direction, abs_tol=1e-6)
    finally:
        base.close()
