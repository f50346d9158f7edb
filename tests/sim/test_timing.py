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


def test_a_clock_skew_shifts_what_the_vision_reads_by_the_distance_driven_in_it():
    # The robot drives ahead at v, its heading psi off a straight seam. A picture skew_s older shows
    # the robot v * skew_s further back along its heading, where the seam crosses the stripes
    # v * skew_s * tan(psi) further to the side (kinematics of a straight seam seen obliquely). The
    # vision's reading of the seam's offset at the image centre moves by that much between no skew
    # and 5 ms of it: 300 mm/s, 5 ms, 15°: 0.40 mm. The ideal profile renders without noise and
    # the two pictures share their blur, so the readings' difference is good to the vision's
    # sub-pixel interpolation (a few hundredths of a mm); 0.05 mm is an eighth of the shift.
    from seamtrack.sensor.config import load_sensor_config
    from seamtrack.sim.camera import SimCamera
    from seamtrack.sim.render import Renderer
    from seamtrack.sim.world_file import load_world
    from seamtrack.vision.measure import measure

    head, world = load_sensor_config(None), load_world("straight")
    v, skew, psi = 300.0, 0.005, math.radians(15.0)
    seam = world.seams[0]
    p0, t0 = seam.point_at(750.0), seam.tangent_at(750.0)
    pose = Pose2(float(p0[0]), float(p0[1]), math.atan2(t0[1], t0[0]) + psi)  # O on the seam, psi askew
    offsets = []
    for s in (0.0, skew):
        cam = SimCamera(
            Renderer(world, head, "ideal", 1, true_head=head),
            lambda: pose,
            motion=lambda: Twist(v, 0.0, 0.0),
            timing=FrameTiming(mid_exposure=True, transfer_s=0.002, skew_s=s),
        )
        m = measure(cam.capture().image, head)
        assert m.seams and m.seams[0].offset_mm is not None
        offsets.append(m.seams[0].offset_mm)
    # further back along a heading psi to the seam's left: the seam crosses further to the robot's left
    assert offsets[1] - offsets[0] == pytest.approx(v * skew * math.tan(psi), abs=0.05)


def test_the_blur_bounded_exposure_lets_the_skin_move_that_many_pixels():
    from seamtrack.sensor.config import load_sensor_config
    from seamtrack.sim.timing import blur_bounded_exposure_s, mm_per_px_along_track

    head = load_sensor_config(None)
    mm_px = mm_per_px_along_track(head)
    # a pixel's footprint on the skin: the camera's height over its focal length, near the head's 0.147 mm
    assert 0.1 < mm_px < 0.2
    e = blur_bounded_exposure_s(300.0, mm_px, 1.0)
    centre = np.array([head.image_centre_x_mm, 0.0, 0.0])
    moved = head.project_base(centre + np.array([300.0 * e, 0.0, 0.0])) - head.project_base(centre)
    assert float(np.hypot(*moved)) == pytest.approx(1.0, rel=0.01)  # projection is near-linear over a pixel
    with pytest.raises(ValueError, match="speed_mm_s"):
        blur_bounded_exposure_s(0.0, mm_px, 1.0)


def test_a_camera_capped_for_blur_starts_at_the_cap_and_is_never_set_above_it():
    from seamtrack.sensor.config import load_sensor_config
    from seamtrack.sim.camera import SimCamera
    from seamtrack.sim.render import Renderer
    from seamtrack.sim.world_file import load_world
    from seamtrack.vision.exposure import next_exposure

    head, world = load_sensor_config(None), load_world("straight")
    cap = 0.6 * head.camera.exposure_s
    cam = SimCamera(Renderer(world, head, "ideal", 1), lambda: world.start, max_exposure_s=cap)
    ctl = cam.exposure_control()
    assert ctl.exposure_s == pytest.approx(cap) and ctl.exposure_limits_s[1] == pytest.approx(cap)
    # a dark frame asks for twice the light: the exposure stays at the cap, the laser takes the rest
    exp, power = next_exposure(
        0.0,
        max_value=head.camera.max_value,
        exposure_s=ctl.exposure_s,
        exposure_limits_s=ctl.exposure_limits_s,
        laser_power=0.5,
        dark=True,
    )
    assert exp == pytest.approx(cap) and power == pytest.approx(1.0)
