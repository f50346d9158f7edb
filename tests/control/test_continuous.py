"""The continuous tracker on measurements made by hand (real Measurement and SeamLine objects,
as the vision makes them; no images, no simulator)."""

import math

import pytest

from seamtrack.control.continuous import ContinuousController, ContinuousParams, Mode
from seamtrack.geometry import Pose2
from seamtrack.messages import Drive
from seamtrack.messages.examples import measurement, seam_line, straight_line


def line(y_at_o: float, psi_deg: float = 0.0, quality: float = 1.0):
    """A straight seam through (0, y_at_o) heading psi (left +), as the stripes see it."""
    return straight_line(math.radians(90.0 - psi_deg), y_at_o, quality=quality)


def drive_of(decision) -> Drive:
    (d,) = [a for a in decision.actions if isinstance(a, Drive)]
    return d


def settled_controller() -> ContinuousController:
    c = ContinuousController(ContinuousParams(speed=150.0))
    for _ in range(3):
        c.decide(measurement(line(0.0)), Pose2())
    return c


def test_on_the_seam_it_drives_at_full_speed_straight_ahead():
    d = drive_of(settled_controller().decide(measurement(line(0.0)), Pose2()))
    assert d.vx == pytest.approx(150.0)
    assert abs(d.vy) < 1e-6 and abs(d.omega) < 1e-6


@pytest.mark.parametrize("y,psi,sign_vy,sign_w", [(2.0, 0.0, 1, 0), (-2.0, 0.0, -1, 0), (0.0, 2.0, 0, 1),
                                                  (0.0, -2.0, 0, -1)])
def test_it_corrects_sideways_and_in_heading_at_once_towards_the_seam(y, psi, sign_vy, sign_w):
    c = settled_controller()
    d = drive_of(c.decide(measurement(line(y, psi)), Pose2()))
    # the seam left of O (y > 0) calls for a move left; a seam heading left (psi > 0) for a CCW turn
    assert (d.vy > 0.5) - (d.vy < -0.5) == sign_vy
    assert (d.omega > 1e-3) - (d.omega < -1e-3) == sign_w


def test_off_the_seam_at_first_it_lines_up_before_driving_on():
    c = ContinuousController(ContinuousParams())
    d = drive_of(c.decide(measurement(line(-40.0, 20.0)), Pose2()))
    assert c.mode is Mode.ACQUIRE and d.vx == 0.0
    assert d.vy < 0 and d.omega > 0


def test_no_seam_in_sight_at_the_start_is_a_bounded_search():
    c = ContinuousController(ContinuousParams())
    d = c.decide(measurement(), Pose2())
    assert d.search and abs(drive_of(d).omega) > 0


def test_an_acute_corner_seen_ahead_slows_it_down_before_the_corner():
    c = settled_controller()
    # the next leg comes back at 50 deg, crossing the stripes to the right: the corner 40 mm past them
    theta_next = math.radians(40.0)
    psi = math.radians(90.0) - theta_next
    nxt = seam_line([(s, x, -(110.0 - x) * math.tan(psi)) for s, x in (("a", 65.0), ("b", 70.0))])
    assert nxt.theta == pytest.approx(theta_next)
    decisions = [c.decide(measurement(nxt, line(0.0)), Pose2()) for _ in range(3)]
    speeds = [drive_of(d).vx for d in decisions]
    assert "corner" in decisions[-1].note
    # it plans to stop the stripes' centre on the corner, 42.5 mm ahead: sqrt(2 a d) + 2 < full speed
    assert speeds[-1] < 150.0


def test_of_two_lines_on_the_seam_it_steers_on_the_one_the_stripes_show_better():
    # two readings of the leg 4 mm apart in one picture (within the map's same-line tolerance): a dim,
    # half-seen pair of crossings listed first and a clean pair second; the clean one is steered on,
    # wherever it is listed
    for order in (1, -1):
        c = settled_controller()
        dim, clean = line(2.0, quality=0.2), line(-2.0, quality=0.9)
        d = drive_of(c.decide(measurement(*(dim, clean)[::order]), Pose2()))
        assert d.vy < -0.5  # towards the clean line, right of O


def _turn_as_told(c: ContinuousController, m, pictures: int):
    """Feed the same picture, turning the pose as each decision says, one frame period a picture."""
    pose, decisions = Pose2(), []
    for _ in range(pictures):
        d = c.decide(m, pose)
        decisions.append(d)
        if d.lost or d.finished:
            break
        pose = Pose2(pose.x, pose.y, pose.yaw + drive_of(d).omega * c.p.frame_period_s)
    return decisions, pose


def test_with_no_seam_at_the_start_the_bounded_search_ends_and_the_run_is_lost():
    c = ContinuousController(ContinuousParams())
    # the sweeps: +90, -90, +150, -150 deg from the start heading, 810 deg of turning in all, at most
    # omega_max (60 deg/s): at least 13.5 s; slower near each sweep's end
    decisions, _ = _turn_as_told(c, measurement(), pictures=2000)
    assert decisions[-1].lost and all(d.search for d in decisions[:-1])
    assert 810.0 / 60.0 <= len(decisions) * c.p.frame_period_s <= 3 * 810.0 / 60.0


def test_a_seam_found_by_the_search_at_the_start_is_acquired():
    c = ContinuousController(ContinuousParams())
    _, pose = _turn_as_told(c, measurement(), pictures=10)
    d = c.decide(measurement(line(-5.0, 3.0)), pose)
    assert c.mode is Mode.ACQUIRE and not d.search
