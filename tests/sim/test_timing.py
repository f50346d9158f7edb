"""The picture's timing against the odometry: which true pose a simulated picture shows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seamtrack.geometry import Pose2
from seamtrack.messages import Twist
from seamtrack.sim.timing import FrameTiming


def test_no_timing_is_a_picture_of_the_instant_the_odometry_is_read():
    pose = Pose2(10.0, -3.0, 0.4)
    assert FrameTiming().pose_of_picture(pose, Twist(300.0, 20.0, 0.5), 0.0005) == pose


def test_on_a_straight_run_the_picture_lags_by_speed_times_its_age():
    # 300 mm/s, exposure 0.5 ms (mid-time 0.25 ms), transfer 2 ms, skew 5 ms: 7.25 ms old, 2.175 mm back
    t = FrameTiming(mid_exposure=True, transfer_s=0.002, skew_s=0.005)
    assert t.age_s(0.0005) == pytest.approx(0.00725)
    shown = t.pose_of_picture(Pose2(100.0, 0.0, math.pi / 2), Twist(300.0, 0.0, 0.0), 0.0005)
    assert shown.xy == pytest.approx([100.0, -2.175])  # heading +y: back along -y
    assert shown.yaw == pytest.approx(math.pi / 2)


def test_a_steady_turn_moves_the_picture_back_along_its_arc():
    # a constant twist run for the age and then back is the identity (the arc is exact, not first-order)
    t = FrameTiming(transfer_s=0.05)
    v = Twist(200.0, -50.0, 1.0)
    pose = Pose2(5.0, 7.0, -0.3)
    shown = t.pose_of_picture(pose, v, 0.0)
    ahead = FrameTiming(skew_s=-0.05).pose_of_picture(shown, v, 0.0)  # a negative age: forward in time
    assert ahead.xy == pytest.approx(pose.xy, abs=1e-9) and ahead.yaw == pytest.approx(pose.yaw)
    # and the distance moved is the arc's chord: 2 (|v| / w) sin(w dt / 2)
    r = math.hypot(200.0, -50.0) / 1.0
    assert float(np.hypot(*(shown.xy - pose.xy))) == pytest.approx(2 * r * math.sin(0.025))


def test_the_simulated_camera_renders_where_the_timing_says():
    from seamtrack.sensor.config import load_sensor_config
    from seamtrack.sim.camera import SimCamera
    from seamtrack.sim.render import Renderer
    from seamtrack.sim.world_file import load_world

    head, world = load_sensor_config(None), load_world("straight")
    seen = []

    class Spy(Renderer):
        def render(self, pose, *, motion=None):
            seen.append(pose)
            return np.zeros((2, 2), np.uint8)

    r = Spy(world, head, "ideal", 1)
    pose = Pose2(500.0, 0.0, 0.0)
    cam = SimCamera(
        r, lambda: pose, motion=lambda: Twist(300.0, 0.0, 0.0), timing=FrameTiming(mid_exposure=True, skew_s=0.005)
    )
    cam.capture()
    age = 0.005 + 0.5 * head.camera.exposure_s
    assert seen[0].x == pytest.approx(500.0 - 300.0 * age)
