"""The wheels' traction bounds the motion limits (seamtrack.robot.traction and the robot file's check)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seamtrack.robot.config import ConfigError, default_robot_text, load_robot_config
from seamtrack.robot.traction import G_MM_S2, Traction, friction_share


def _statics(traction: Traction, wheelbase_mm: float, track_mm: float):
    """The four wheels' forces along their roller axes for a body force (per unit mass, mm/s²) and an
    angular acceleration (rad/s²): the least-squares split of F = sum f_i e_i, tau = sum f_i (r_i x e_i)
    over wheels at the body's corners whose 45° rollers alternate (the X layout), worked out here
    from the geometry, not from the module's closed forms."""
    lx, ly = wheelbase_mm / 2.0, track_mm / 2.0
    corners = [(lx, ly), (lx, -ly), (-lx, ly), (-lx, -ly)]  # FL, FR, RL, RR
    axes = [(1, -1), (1, 1), (1, 1), (1, -1)]  # roller axes: the X seen from above
    cols = []
    for (x, y), (ex, ey) in zip(corners, axes, strict=True):
        ex, ey = ex / math.sqrt(2.0), ey / math.sqrt(2.0)
        cols.append([ex, ey, x * ey - y * ex])
    A = np.array(cols).T  # (3, 4)
    rho2 = traction.gyration_mm**2

    def forces(ax, ay, alpha):  # per unit mass: f_i / m
        return np.linalg.pinv(A) @ np.array([ax, ay, rho2 * alpha])

    return forces


@pytest.fixture
def robot():
    return load_robot_config()


def test_the_worst_wheel_slides_at_the_ceiling_in_the_worst_direction(robot):
    # each wheel grips with mu N = mu m g / 4; on a diagonal only two wheels can push
    t = robot.traction
    forces = _statics(t, 2 * robot.geometry.half_wheelbase_mm, 2 * robot.geometry.half_track_mm)
    grip = t.friction_coefficient * G_MM_S2 / 4.0
    a = t.accel_ceiling_mm_s2
    worst = max(
        np.abs(forces(a / math.sqrt(2), a / math.sqrt(2), 0.0)).max(),
        np.abs(forces(a / 2**0.5, -a / 2**0.5, 0.0)).max(),
    )
    assert worst == pytest.approx(grip, rel=1e-9)
    # straight ahead all four share it: less than the grip at the same acceleration
    assert np.abs(forces(a, 0.0, 0.0)).max() == pytest.approx(grip / math.sqrt(2), rel=1e-9)


def test_a_turn_alone_slides_at_its_ceiling_and_shares_the_friction_with_a_push(robot):
    t = robot.traction
    forces = _statics(t, 2 * robot.geometry.half_wheelbase_mm, 2 * robot.geometry.half_track_mm)
    grip = t.friction_coefficient * G_MM_S2 / 4.0
    assert np.abs(forces(0.0, 0.0, t.yaw_accel_ceiling)).max() == pytest.approx(grip, rel=1e-9)
    # a diagonal push and a turn together: the worst wheel carries both, the shares add
    a, alpha = 600.0, 8.0
    for sx, sy, sw in ((1, 1, 1), (1, 1, -1), (1, -1, 1), (-1, 1, -1)):
        worst = np.abs(forces(sx * a / math.sqrt(2), sy * a / math.sqrt(2), sw * alpha)).max()
        assert worst / grip == pytest.approx(friction_share(t, a, alpha), rel=1e-9)


def test_the_reference_robot_leaves_the_margin(robot):
    share = friction_share(robot.traction, robot.limits.max_accel_mm_s2, robot.limits.max_yaw_accel)
    assert share <= 1.0 / robot.traction.safety_factor


def _write(tmp_path, text):
    p = tmp_path / "robot.toml"
    p.write_text(text, encoding="utf-8")
    return p


def test_an_acceleration_beyond_the_traction_is_refused_naming_it(tmp_path):
    # mu g / 2 = 2450 mm/s²: 1300 mm/s² alone already uses more than half of it
    text = default_robot_text().replace("max_accel_mm_s2 = 300.0", "max_accel_mm_s2 = 1300.0")
    with pytest.raises(ConfigError, match=r"limits\.max_accel_mm_s2: .*friction.*safety_factor = 2 allows 50%"):
        load_robot_config(_write(tmp_path, text))


def test_a_turn_acceleration_beyond_the_traction_is_refused_naming_it(tmp_path):
    text = default_robot_text().replace("max_yaw_accel_deg_s2 = 180.0", "max_yaw_accel_deg_s2 = 1700.0")
    with pytest.raises(ConfigError, match=r"limits\.max_yaw_accel_deg_s2: "):
        load_robot_config(_write(tmp_path, text))


def test_a_better_grip_allows_what_the_default_one_refuses(tmp_path):
    text = default_robot_text().replace("max_accel_mm_s2 = 300.0", "max_accel_mm_s2 = 1300.0")
    text = text.replace("friction_coefficient = 0.5", "friction_coefficient = 0.8")
    assert load_robot_config(_write(tmp_path, text)).limits.max_accel_mm_s2 == 1300.0


def test_a_bad_friction_coefficient_is_named(tmp_path):
    text = default_robot_text().replace("friction_coefficient = 0.5", "friction_coefficient = 0")
    with pytest.raises(ConfigError, match=r"traction\.friction_coefficient"):
        load_robot_config(_write(tmp_path, text))


def test_a_run_that_raises_the_acceleration_is_held_to_the_traction():
    from seamtrack.assembly import RunSetupError, RunSpec, run

    spec = RunSpec(
        world="straight",
        controller="continuous",
        max_accel_mm_s2=2000.0,
        record=False,
        write_log=False,
        write_folder=False,
    )
    with pytest.raises(RunSetupError, match=r"max_accel_mm_s2: .*friction"):
        run(spec)
