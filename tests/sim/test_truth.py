import math

import numpy as np
import pytest

from seamtrack.geometry import Pose2
from seamtrack.sensor import reference_head
from seamtrack.sim.truth import truth_at
from seamtrack.sim.world_file import load_world

HEAD = reference_head()
SAW = load_world("paper-sawtooth")


def pose_on_leg(seam, s, lateral=0.0, askew_deg=0.0):
    p = seam.point_at(s)
    t = seam.tangent_at(s)
    n = np.array([-t[1], t[0]])
    q = p + lateral * n
    return Pose2(q[0], q[1], math.atan2(t[1], t[0]) + math.radians(askew_deg))


def test_aligned_on_the_seam_is_theta_90_and_zero_offset():
    seam = load_world("straight").seams[0]
    t = truth_at(load_world("straight"), HEAD, pose_on_leg(seam, 500.0))
    assert t.case == "single"
    (s,) = t.seams
    assert math.isclose(s.theta_deg, 90.0, abs_tol=1e-9)
    assert abs(s.offset_mm) < 1e-9 and abs(s.offset_at_o_mm) < 1e-9
    assert {c.stripe for c in s.crossings} == {"a", "b"}


@pytest.mark.parametrize("lateral,askew", [(20.0, 0.0), (-15.0, 10.0), (5.0, -25.0)])
def test_offsets_and_theta_follow_the_conventions(lateral, askew):
    w = load_world("straight")
    pose = pose_on_leg(w.seams[0], 600.0, lateral, askew)
    (s,) = truth_at(w, HEAD, pose).seams
    # robot turned CCW by askew: the seam heads to its right, theta = 90 + askew
    assert math.isclose(s.theta_deg, 90.0 + askew, abs_tol=1e-9)
    # the robot is `lateral` left of the seam: at O the seam lies `lateral` to its right
    a = math.radians(askew)
    assert math.isclose(s.offset_at_o_mm, -lateral / math.cos(a), abs_tol=1e-9)
    assert math.isclose(s.offset_mm, s.offset_at_o_mm - 70.0 * math.tan(a), abs_tol=1e-9)


def test_flush_is_right_panel_minus_left_whichever_way_the_robot_faces():
    w = load_world("straight")
    seam = w.seams[0]
    fwd = truth_at(w, HEAD, pose_on_leg(seam, 700.0)).seams[0].crossings[0]
    back_pose = pose_on_leg(seam, 700.0 + 67.5, askew_deg=180.0)
    back = truth_at(w, HEAD, back_pose).seams[0].crossings[0]
    assert math.isclose(back.flush_mm, -float(seam.flush(back.s_mm)), abs_tol=1e-12)
    assert math.isclose(fwd.flush_mm, float(seam.flush(fwd.s_mm)), abs_tol=1e-12)


def test_the_stored_flush_is_relative_to_the_robots_travel_along_the_seam():
    # the records store a flush right-of-travel minus left (records.travel: the line the
    # robot faces is travelled forward); a robot driving the seam against its drawn
    # direction reads the panels the other way round, and its truth must too
    w = load_world("straight")
    seam = w.seams[0]
    fwd = truth_at(w, HEAD, pose_on_leg(seam, 700.0)).seams[0].crossings[0]
    back = truth_at(w, HEAD, pose_on_leg(seam, 700.0 + 67.5, askew_deg=180.0)).seams[0].crossings[0]
    assert math.isclose(fwd.travel_flush_mm, float(seam.flush(fwd.s_mm)), abs_tol=1e-12)
    assert math.isclose(back.travel_flush_mm, -float(seam.flush(back.s_mm)), abs_tol=1e-12)
    assert math.isclose(back.travel_flush_mm, back.flush_mm, abs_tol=1e-12)


def test_an_acute_corner_ahead_is_a_double_seam_with_the_next_leg_first():
    seam = SAW.seams[0]
    s_corner = seam.corners[5][0]  # the 50° corner at the top right
    t = truth_at(SAW, HEAD, pose_on_leg(seam, s_corner - 80.0))
    assert t.case == "double"
    nxt, cur = t.seams
    assert math.isclose(cur.theta_deg, 90.0, abs_tol=0.01)
    # the next leg runs back at 50° to the current one: its forward-pointing line is 40° from the stripes
    assert math.isclose(nxt.theta_deg, 40.0, abs_tol=0.01)


def test_past_an_acute_corner_no_stripe_sees_a_seam():
    seam = SAW.seams[0]
    s_corner = seam.corners[5][0]
    t = truth_at(SAW, HEAD, pose_on_leg(seam, s_corner - 55.0))
    assert t.case == "none" and t.seams == ()


def test_the_gap_and_flush_are_the_seams_own_at_the_crossing():
    seam = SAW.seams[0]
    t = truth_at(SAW, HEAD, pose_on_leg(seam, 2500.0, 10.0, 15.0))
    for c in t.seams[0].crossings:
        assert math.isclose(c.gap_mm, float(seam.gap(c.s_mm)), rel_tol=1e-12)


def test_json_has_the_issue_shape():
    j = truth_at(SAW, HEAD, SAW.start).to_json()
    assert set(j) == {"pose", "case", "seams"}
    assert set(j["pose"]) == {"x_mm", "y_mm", "yaw_deg"}
    assert {"theta_deg", "offset_mm", "offset_at_o_mm", "crossings"} <= set(j["seams"][0])
    assert set(j["seams"][0]["crossings"][0]) == {"stripe", "y_mm", "gap_mm", "flush_mm"}


def test_the_reference_start_is_askew_and_off_the_seam_as_published():
    (s,) = truth_at(SAW, HEAD, SAW.start).seams
    assert 45.0 <= abs(s.offset_at_o_mm) * math.cos(math.radians(20)) <= 50.0
    assert math.isclose(abs(s.theta_deg - 90.0), 20.0, abs_tol=0.1)


def test_a_driving_frame_head_is_scored_in_the_frame_turned_about_o_onto_the_driving_direction():
    # the same physical head and pose: only the frame the figures are given in turns, about O
    from dataclasses import replace

    from seamtrack.sim.truth import truth_in_frame_of

    w = load_world("straight")
    pose = pose_on_leg(w.seams[0], 600.0, 4.0, 2.0)
    creep = math.radians(0.3)
    body = truth_at(w, HEAD, pose)
    same = truth_in_frame_of(w, HEAD, pose, vision_head=HEAD, drive_direction=creep)
    assert same == body  # a body-frame head is scored against the body
    drive = truth_in_frame_of(w, HEAD, pose, vision_head=replace(HEAD, base_frame="driving"), drive_direction=creep)
    assert np.allclose(drive.pose.xy, pose.xy) and math.isclose(drive.pose.yaw, pose.yaw + creep)
    (sb,), (sd,) = body.seams, drive.seams
    # the frame turned CCW by the creep: the seam's direction in it turns CW, theta grows by it
    assert math.isclose(sd.theta, sb.theta + creep, abs_tol=1e-9)
    # the offset at O is where the seam meets the frame's y axis: its perpendicular distance
    # from O, offset * sin(theta), is the frame's own business no more
    assert math.isclose(sd.offset_at_o_mm * math.sin(sd.theta), sb.offset_at_o_mm * math.sin(sb.theta), abs_tol=1e-6)
    # the stripes cross the seam at the same world points, whichever frame they are given in
    for cb in sb.crossings:
        cd = next(c for c in sd.crossings if c.stripe == cb.stripe)
        assert np.allclose(pose.apply([cb.x_mm, cb.y_mm]), drive.pose.apply([cd.x_mm, cd.y_mm]), atol=1e-6)
        assert math.isclose(cd.gap_mm, cb.gap_mm, abs_tol=1e-9) and math.isclose(cd.flush_mm, cb.flush_mm, abs_tol=1e-9)
