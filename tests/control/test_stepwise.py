"""The stepwise controller's adjustments on constructed measurements (DESIGN.md section 3)."""

import math

import pytest

from seamtrack.control.stepwise import StepwiseController, StepwiseParams, double_seam_adjustment, single_seam_adjustment
from seamtrack.geometry import Pose2
from seamtrack.messages import Measurement, Move, SeamLine
from seamtrack.messages.examples import measurement, straight_line

B = 70.0
deg = math.radians


def Line(theta: float, offset_mm: float) -> SeamLine:
    """The straight seam at theta whose offset at the image centre (x = b) is ``offset_mm``."""
    return straight_line(theta, offset_mm - B * math.cos(theta) / math.sin(theta), b_mm=B)


def M(case: str, seams: tuple = ()) -> Measurement:
    m = measurement(*seams)
    assert m.case == case  # what the stripes cross decides the case, as in the vision
    return m


def apply_moves(pose: Pose2, moves) -> Pose2:
    for mv in moves:
        pose = pose @ Pose2(mv.forward_mm, mv.left_mm, mv.yaw)
    return pose


def seam_in_frame(theta, l, b=B):
    """The seam line in the robot's frame: a point on it (at x = b) and its forward direction."""
    phi = math.pi / 2 - theta
    return (b, l), (math.cos(phi), math.sin(phi))


@pytest.mark.parametrize("theta_deg,l", [(70.0, -24.0), (110.0, 12.0), (90.0, 5.0), (10.0, 30.0), (170.0, -8.0)])
def test_single_seam_adjustment_puts_o_on_the_seam_heading_along_it(theta_deg, l):
    moves = single_seam_adjustment(deg(theta_deg), l, B)
    end = apply_moves(Pose2(), moves)
    p, d = seam_in_frame(deg(theta_deg), l)
    # O on the seam line, heading parallel to it
    dist = d[0] * (end.y - p[1]) - d[1] * (end.x - p[0])
    assert abs(dist) < 1e-9
    assert abs(math.sin(end.yaw - math.atan2(d[1], d[0]))) < 1e-12


def test_single_seam_turns_as_published():
    ccw = single_seam_adjustment(deg(70.0), -24.0, B)
    assert [m.left_mm for m in ccw][0] == -24.0  # sideways by l towards the seam (right)
    assert math.isclose(ccw[1].yaw, deg(20.0))  # theta < 90: CCW by 90 - theta
    assert math.isclose(ccw[2].left_mm, -B * math.sin(deg(20.0)))  # then right by b sin(90 - theta)
    cw = single_seam_adjustment(deg(115.0), 10.0, B)
    assert math.isclose(cw[1].yaw, -deg(25.0))  # theta > 90: CW by theta - 90
    assert math.isclose(cw[2].left_mm, B * math.sin(deg(25.0)))  # then left by b sin(theta - 90)


def test_double_seam_turns_as_published():
    cw = double_seam_adjustment(deg(43.3), 23.5, B)  # the published acute-corner example
    assert cw[0].left_mm == 23.5
    assert math.isclose(cw[1].yaw, -deg(90.0 + 43.3))  # theta < 90: CW by 90 + theta
    assert math.isclose(cw[2].left_mm, B * math.sin(deg(90.0 - 43.3)))  # then left by b sin(90 - theta)
    ccw = double_seam_adjustment(deg(135.0), -20.0, B)
    assert math.isclose(ccw[1].yaw, deg(270.0 - 135.0))  # theta > 90: CCW by 270 - theta
    assert math.isclose(ccw[2].left_mm, -B * math.sin(deg(45.0)))  # then right by b sin(theta - 90)


@pytest.mark.parametrize("turn_deg", [-130.0, 130.0, -150.0])
def test_double_seam_adjustment_lines_up_on_the_next_leg_of_an_acute_corner(turn_deg):
    # the next leg leaves a corner ahead, travelled the way it turns; its forward-pointing line has
    # theta = 90 - (turn + 180 or turn - 180)
    travel = deg(turn_deg)
    fwd = travel + math.pi if travel < 0 else travel - math.pi
    theta = math.pi / 2 - fwd
    moves = double_seam_adjustment(theta, 15.0, B)
    end = apply_moves(Pose2(), moves)
    p = (B, 15.0)
    d = (math.cos(travel), math.sin(travel))
    assert abs(d[0] * (end.y - p[1]) - d[1] * (end.x - p[0])) < 1e-9
    # it now heads along the next leg's direction of travel, not against it
    assert abs(float(math.remainder(end.yaw - travel, 2 * math.pi))) < 1e-9


def test_each_adjustment_is_followed_by_the_50_mm_step():
    c = StepwiseController(StepwiseParams())
    d = c.decide(M("single", (Line(deg(80.0), 3.0),)), Pose2())
    assert d.actions[-1] == Move(forward_mm=50.0, why="step")


def test_no_seam_searches_ccw_90_then_cw_180_then_stops():
    c = StepwiseController(StepwiseParams(closed_seam=True))
    none = M("none")
    first = c.decide(none, Pose2())
    second = c.decide(none, Pose2())
    third = c.decide(none, Pose2())
    assert first.search and math.isclose(first.actions[0].yaw, math.pi / 2)
    assert second.search and math.isclose(second.actions[0].yaw, -math.pi)
    assert third.lost and not third.actions


def test_a_search_that_finds_the_seam_makes_the_single_seam_adjustment():
    c = StepwiseController(StepwiseParams())
    c.decide(M("none"), Pose2())
    line = Line(deg(100.0), 4.0)
    d = c.decide(M("single", (line,)), Pose2())
    assert not d.search and d.actions[:-1] == single_seam_adjustment(line.theta, line.offset_mm, B)


def test_on_an_open_seam_a_failed_search_is_its_end():
    c = StepwiseController(StepwiseParams(closed_seam=False))
    for _ in range(2):
        c.decide(M("none"), Pose2())
    d = c.decide(M("none"), Pose2())
    assert d.finished and not d.lost


def test_unknown_theta_moves_sideways_only():
    moves = single_seam_adjustment(None, 7.0, B)
    assert moves == (Move(left_mm=7.0, why="single: seam to the image centre"),)


def test_the_run_ends_back_at_the_start_after_once_round():
    c = StepwiseController(StepwiseParams())
    line = M("single", (Line(deg(90.0), 0.0),))
    # first picture: adjust and step; the next picture's pose is the start
    c.decide(line, Pose2(0, 0, 0))
    pose = Pose2(50, 0, 0)
    assert not c.decide(line, pose).finished
    # drive round a square of side 400 mm, CCW, taking pictures every 50 mm
    x, y, yaw = 50.0, 0.0, 0.0
    finished_at = None
    for k in range(60):
        step = 50.0
        x += step * math.cos(yaw)
        y += step * math.sin(yaw)
        if k % 8 == 6:
            yaw += math.pi / 2
        d = c.decide(line, Pose2(x, y, yaw))
        if d.finished:
            finished_at = (x, y)
            break
    assert finished_at is not None
    assert math.hypot(finished_at[0] - 50.0, finished_at[1]) <= 50.0


def test_a_line_only_the_rear_stripe_crosses_is_moved_to_by_that_crossing():
    # direction unknown and no crossing on the image-centre stripe: the vision gives no offset there
    from seamtrack.messages.examples import seam_line

    line = seam_line([("a", 65.0, 6.0)])
    assert line.theta is None and line.offset_mm is None
    d = StepwiseController(StepwiseParams()).decide(M("single", (line,)), Pose2())
    assert d.actions[0] == Move(left_mm=6.0, why="single: seam to the image centre")
