"""The continuous tracker on measurements made by hand (real Measurement and SeamLine objects,
as the vision makes them; no images, no simulator)."""

import dataclasses
import math

import numpy as np
import pytest

from seamtrack.control.continuous import ContinuousController, ContinuousParams, Mode
from seamtrack.geometry import Pose2
from seamtrack.messages import Drive
from seamtrack.messages.examples import measurement, seam_line, straight_line
from seamtrack.robot.odometry import OdometryNoise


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


@pytest.mark.parametrize(
    "y,psi,sign_vy,sign_w", [(2.0, 0.0, 1, 0), (-2.0, 0.0, -1, 0), (0.0, 2.0, 0, 1), (0.0, -2.0, 0, -1)]
)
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


# --- driven by its own commands (the pose moves exactly as told, one frame period a picture) -------


def _step(pose: Pose2, d: Drive, dt: float) -> Pose2:
    """The pose after driving the body-frame twist ``d`` for ``dt`` (exact, no slip)."""
    dx, dy = d.vx * dt, d.vy * dt
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    return Pose2(pose.x + c * dx - s * dy, pose.y + s * dx + c * dy, pose.yaw + d.omega * dt)


def _x_axis_seam(pose: Pose2):
    """The seam along the odom x axis (y = 0) as the stripes see it from ``pose``: where each
    stripe (x = const in the body frame) crosses it."""
    from seamtrack.messages.examples import seam_line

    return seam_line(
        [(name, x, -(pose.y + x * math.sin(pose.yaw)) / math.cos(pose.yaw)) for name, x in (("a", 65.0), ("b", 70.0))]
    )


def _follow_x_axis(c: ContinuousController, pictures: int) -> Pose2:
    """Follow a seam along the odom x axis as the controller drives, from O at the origin."""
    pose = Pose2()
    for _ in range(pictures):
        d = c.decide(measurement(_x_axis_seam(pose)), pose)
        pose = _step(pose, drive_of(d), c.p.frame_period_s)
    return pose


def _ended_leg(c: ContinuousController) -> Pose2:
    """Follow the x axis, then see nothing until the controller runs up to the leg's end and searches."""
    pose = _follow_x_axis(c, 30)
    for _ in range(200):
        d = c.decide(measurement(), pose)
        if c.mode is Mode.SEARCH or d.finished or d.lost:
            break
        pose = _step(pose, drive_of(d), c.p.frame_period_s)
    return pose


def _search_starts_at_x(dropouts_at: tuple[int, ...]) -> float:
    """Where O stands when the search starts after the leg along the x axis ended: as in
    :func:`_ended_leg`, but for the pictures ``dropouts_at`` (counted from the first one in
    which the leg is judged ended) showing a lone crossing on the leg's line under stripe a
    (no direction, no second stripe: a speckle dropout that lies there)."""
    c = ContinuousController(ContinuousParams(speed=150.0))
    pose = _follow_x_axis(c, 30)
    ended = 0
    for _ in range(200):
        m = measurement()
        if c.mode is Mode.TO_END:
            if ended in dropouts_at:
                m = measurement(seam_line([("a", 65.0, -(pose.y + 65.0 * math.sin(pose.yaw)) / math.cos(pose.yaw))]))
            ended += 1
        d = c.decide(m, pose)
        if c.mode is Mode.SEARCH or d.finished or d.lost:
            break
        pose = _step(pose, drive_of(d), c.p.frame_period_s)
    assert c.mode is Mode.SEARCH
    return pose.x


@pytest.mark.parametrize("dropouts", [(4,), (4, 9), (2, 12)])
def test_lone_crossings_past_where_the_leg_ended_do_not_move_the_search_on(dropouts):
    # the randomized seed 5 case: a dropout on the leg's line tens of mm past its end, seen in one
    # picture (or two, pictures apart: not the seam seen on where the stripes came to); the robot
    # searches where the leg ended (O at its last point), not past the dropouts
    plain = _search_starts_at_x(())
    assert _search_starts_at_x(dropouts) == pytest.approx(plain, abs=1.0)


def test_the_leg_seen_past_its_end_in_two_pictures_runs_on():
    # the seam running on past a stretch the vision read nothing of: two pictures show it where
    # the stripes have come to, and the robot follows it on (the search starts further on)
    plain = _search_starts_at_x(())
    assert _search_starts_at_x((4, 5)) > plain + 20.0


def test_a_leg_seen_to_run_on_past_where_it_seemed_to_end_is_followed_again():
    # ten pictures read nothing, then the seam is there again under the stripes: back to FOLLOW
    # (not left running up to an end that is no longer one)
    c = ContinuousController(ContinuousParams(speed=150.0))
    pose = _follow_x_axis(c, 30)
    modes = []
    for k in range(30):
        m = measurement() if k < 10 else measurement(_x_axis_seam(pose))
        d = c.decide(m, pose)
        modes.append(c.mode)
        pose = _step(pose, drive_of(d), c.p.frame_period_s)
    assert Mode.TO_END in modes[:10]
    assert modes[-1] is Mode.FOLLOW


def test_a_corner_the_search_finds_behind_o_is_not_turned_to():
    # the leg along +x ended with nothing in sight; searching, the stripes see a line that meets the
    # leg 60 mm behind O (a mark across the skin, the leg's own rivet row): a corner there lies on
    # the leg already driven, not ahead, and is no corner to turn at
    from seamtrack.messages.examples import seam_line

    c = ContinuousController(ContinuousParams(speed=150.0))
    pose = _ended_leg(c)
    assert c.mode is Mode.SEARCH
    behind = np.array([pose.x - 60.0, 0.0])
    for _ in range(5):
        # a line at 60 deg to the leg through the point behind O, where each stripe crosses it
        d_line = np.array([math.cos(math.radians(60.0)), math.sin(math.radians(60.0))])
        pts = []
        for name, x in (("a", 65.0), ("b", 70.0)):
            # solve for the point of the odom line behind + t d_line on the body stripe at x
            inv = pose.inverse()
            p0, dl = inv.apply(behind), inv.rotate(d_line)
            t = (x - p0[0]) / dl[0]
            pts.append((name, x, p0[1] + t * dl[1]))
        d = c.decide(measurement(seam_line(pts)), pose)
        assert not d.lost
        pose = _step(pose, drive_of(d), c.p.frame_period_s)
    assert c.mode is Mode.SEARCH


def test_the_fallback_line_keeps_the_direction_seen_when_its_points_run_across_it():
    # lining up at first sight, the stripes see a line running straight ahead (theta 90 deg, from the
    # ambient image) while its crossings, placed through odometry that slid sideways, line up at 45
    # deg: with nothing seen in the next picture, it steers on the direction seen, not across it
    from seamtrack.messages.examples import seam_line

    c = ContinuousController(ContinuousParams())
    for k in range(6):
        pose = Pose2(2.0 * k, 0.0, 0.0)
        y = 5.0 + 2.0 * k  # 5 mm and more off: lining up, not yet settled
        c.decide(measurement(seam_line([("a", 65.0, y), ("b", 70.0, y)], theta=math.radians(90.0))), pose)
    d = c.decide(measurement(), Pose2(10.0, 0.0, 0.0))
    assert c.mode is Mode.ACQUIRE
    assert abs(d.info["heading"]) < math.radians(5.0)


def _up_to_a_corner(c: ContinuousController) -> Pose2:
    """Shows ``c`` a corner 40 mm past the stripes whose next leg comes back at 50 deg (crossing
    the stripes to the right) for three pictures; returns the pose that puts the stripes' centre
    over the corner it located, along the leg."""
    theta_next = math.radians(40.0)
    psi = math.radians(90.0) - theta_next
    nxt = seam_line([(s, x, -(110.0 - x) * math.tan(psi)) for s, x in (("a", 65.0), ("b", 70.0))])
    for _ in range(3):
        c.decide(measurement(nxt, line(0.0)), Pose2())
    corner = c._s.corner
    assert corner is not None
    return Pose2(float(corner[0][0]) - c.p.pivot_x_mm, float(corner[0][1]), 0.0)


def test_a_turn_in_place_takes_little_longer_than_braking_allows():
    # O turns about a corner by the odometry alone (no line in the pictures): at full rate, then braked
    # at the base's angular acceleration so as to stop on the heading. The fastest such turn, with
    # the rate changing at once, takes |turn| / w + w / (2 a); allow two frame periods for the command
    # held a picture, and the last half degree turned slowly
    c = settled_controller()
    pose = _up_to_a_corner(c)
    assert c._s.corner is not None
    turn = abs(c._s.corner[2])
    pictures = 0
    while pictures < 400:
        d = c.decide(measurement(), pose)
        pictures += 1
        if c.mode is not Mode.TURN and pictures > 1:
            break
        pose = _step(pose, drive_of(d), c.p.frame_period_s)
    w, a, t = c.p.omega_max, c.p.yaw_accel, c.p.frame_period_s
    fastest = turn / w + w / (2 * a)
    assert pictures * t <= fastest + 2 * t


def test_at_an_open_seams_end_seen_in_the_ambient_image_the_run_finishes_at_once():
    # the ambient image shows the seam stop 30 mm past the stripes; once the stripes pass it and cross
    # nothing, the seam has ended: finished within a few pictures, no search
    from dataclasses import replace

    c = ContinuousController(ContinuousParams(speed=150.0, closed_seam=False))
    end_x = 300.0
    pose = Pose2()
    decisions = []
    for _ in range(200):
        ahead = end_x - pose.x  # the end, this far ahead of O
        if ahead > 70.0:
            ln = _x_axis_seam(pose)
            if ahead < 100.0:  # in the camera's view: the dark line seen to stop there
                ln = replace(ln, ends=(None, (ahead, -pose.y)))
            m = measurement(ln)
        else:
            m = measurement()
        d = c.decide(m, pose)
        decisions.append(d)
        if d.finished or d.lost:
            break
        pose = _step(pose, drive_of(d), c.p.frame_period_s)
    assert decisions[-1].finished and not any(d.search for d in decisions)
    # the stripes (65 mm ahead of O) passed the end when O was at 235 mm: a few pictures later it ends
    assert pose.x - (end_x - 65.0) <= 150.0 * 0.3


def test_a_closed_seam_seen_to_end_is_searched_not_finished():
    # on a closed seam a line seen to stop is a corner whose next leg is not in view: search
    from dataclasses import replace

    c = ContinuousController(ContinuousParams(speed=150.0, closed_seam=True))
    pose = Pose2()
    for _ in range(200):
        ahead = 300.0 - pose.x
        m = measurement()
        if ahead > 70.0:
            m = measurement(replace(_x_axis_seam(pose), ends=(None, (ahead, 0.0))))
        d = c.decide(m, pose)
        if d.search or d.finished:
            break
        pose = _step(pose, drive_of(d), c.p.frame_period_s)
    assert d.search and not d.finished


def test_the_blind_search_sweeps_as_fast_as_braking_allows():
    # nothing in sight: +90, -90, +150, -150 deg from the start heading, 810 deg in all. Each sweep at
    # full rate and braked at the base's angular acceleration to stop at its end: at best
    # |sweep| / w + w / (2 a) each (the rate changing at once); allow two frame periods a sweep for the
    # command held a picture and the last degrees turned slowly. Time with nothing in sight is what a
    # start heading away from the seam loses
    c = ContinuousController(ContinuousParams())
    decisions, _ = _turn_as_told(c, measurement(), pictures=2000)
    assert decisions[-1].lost
    w, a, t = c.p.omega_max, c.p.yaw_accel, c.p.frame_period_s
    sweeps = [math.radians(x) for x in (90.0, 180.0, 240.0, 300.0)]
    fastest = sum(s / w + w / (2 * a) for s in sweeps)
    assert len(decisions) * t <= fastest + len(sweeps) * 2 * t


# --- stripes alone: the picture's direction rests on two crossings 5 mm apart -------------------


def _heading_on_noisy_stripes_deg(theta_u_stated: float, creep_deg: float = 0.0) -> tuple[float, float]:
    """Follow the x-axis seam for 8 s, each crossing off by the edges' noise, the robot truly
    moving ``creep_deg`` left of where its odometry says (a Mecanum base's sideways creep, which
    odometry does not see): the true heading's (mean, RMS) over the last 6 s, settled."""
    rng = np.random.default_rng(7)
    sigma_mm = 0.03  # a crossing's place along the stripe, stripes alone (the vision's figure)
    c = ContinuousController(ContinuousParams(speed=120.0))
    true, odom, headings = Pose2(), Pose2(), []
    creep = math.radians(creep_deg)
    for k in range(200):
        pts = [
            (name, x, -(true.y + x * math.sin(true.yaw)) / math.cos(true.yaw) + rng.normal(0.0, sigma_mm))
            for name, x in (("a", 65.0), ("b", 70.0))
        ]
        d = drive_of(c.decide(measurement(seam_line(pts, theta_u=theta_u_stated)), odom))
        dt = c.p.frame_period_s
        odom = _step(odom, d, dt)
        crept = Drive(
            d.vx * math.cos(creep) - d.vy * math.sin(creep), d.vx * math.sin(creep) + d.vy * math.cos(creep), d.omega
        )
        true = _step(true, crept, dt)
        if k >= 50:
            headings.append(true.yaw)
    h = np.degrees(np.asarray(headings))
    return float(np.mean(h)), float(np.sqrt(np.mean(h**2)))


def test_on_stripes_alone_it_steers_on_the_recent_directions_not_each_pictures():
    # Two crossings 5 mm apart, each 0.03 mm off: the picture's direction is sqrt(2) 0.03 / 5 rad
    # = 0.49 deg off (1 sigma). Steered on alone at k_heading dt = 0.16 a picture, the heading
    # low-passes it to 0.49 sqrt(0.16 / (2 - 0.16)) = 0.14 deg RMS. The mean of the last ten
    # pictures' directions is a third as noisy: the heading should stay well inside 0.09 deg.
    theta_u = math.sqrt(2.0) * 0.03 / 5.0
    assert _heading_on_noisy_stripes_deg(theta_u)[1] < 0.09
    # without the stated uncertainty the picture's direction is all it has: the low-pass figure
    assert _heading_on_noisy_stripes_deg(math.nan)[1] > 0.09


def test_on_stripes_alone_the_robots_creep_does_not_bias_its_heading():
    # The map's points carry the creep (odometry places them along the heading, the robot moves
    # 0.5 deg off it), so a direction fitted to them is 0.5 deg off; the directions the pictures
    # saw, turned by the odometry's heading alone, are not. The heading's mean stays within its
    # noise's standard error (RMS 0.09 deg over ~150 correlated pictures: a few hundredths).
    mean_deg, _ = _heading_on_noisy_stripes_deg(math.sqrt(2.0) * 0.03 / 5.0, creep_deg=0.5)
    assert abs(mean_deg) < 0.05


def test_it_learns_the_bases_sideways_creep_and_holds_o_on_the_seam():
    # A base that creeps 0.5 % of its travel sideways (realistic, 1 sigma), which odometry does not
    # see: a proportional lateral loop alone holds O off the seam by creep x speed / k_lateral =
    # 0.005 x 120 / 4 = 0.15 mm. Learned over distance (ContinuousParams.creep_distance_mm) and
    # fed forward, the creep is gone after a few hundred mm: the last 3 s (360 mm) hold O within
    # 0.03 mm on average (what is left of the slowest pole, e^(-0.4 t), after 5 s).
    creep = math.atan(0.005)
    c = ContinuousController(ContinuousParams(speed=120.0))
    true, odom, lateral = Pose2(), Pose2(), []
    for k in range(325):
        d = drive_of(c.decide(measurement(_x_axis_seam(true)), odom))
        dt = c.p.frame_period_s
        odom = _step(odom, d, dt)
        crept = Drive(
            d.vx * math.cos(creep) - d.vy * math.sin(creep), d.vx * math.sin(creep) + d.vy * math.cos(creep), d.omega
        )
        true = _step(true, crept, dt)
        if k >= 250:
            lateral.append(true.y)
    assert abs(float(np.mean(lateral))) < 0.03


def test_a_large_lateral_error_teaches_it_no_creep():
    # 20 pictures 10 mm off the line (another line, or lining up after a corner) would, taken as
    # creep, saturate the estimate (10 mm x 5 mm / (100 mm)^2 = 0.005 a picture); a creep makes
    # errors of tenths of a mm, so none of this is learned
    c = settled_controller()
    for _ in range(20):
        c.decide(measurement(line(10.0)), Pose2())
        c._s.last_xy = Pose2().xy - np.array([5.0, 0.0])  # as if 5 mm were driven since the last picture
    assert c._s.creep == 0.0


def _once_round_at_a_corner(
    turned_rad: float, start_ahead_mm: float = 40.0, corners_turned_rad: float | None = None, side_mm: float = 0.0
) -> tuple[ContinuousController, object]:
    """A closed seam followed up to a corner whose next leg turns right, the stripes' centre over it;
    the robot has turned ``turned_rad`` since the start by odometry (the corners' planned turns add up
    to ``corners_turned_rad``, default the same), marked ``start_ahead_mm`` *ahead* of it on this leg's
    line (odometry drifted along the loop by more than it was past the start when the leg ended)."""
    c = ContinuousController(ContinuousParams(speed=150.0, closed_seam=True))
    pose = _up_to_a_corner(c)
    c._s.start_xy = np.array([pose.x + start_ahead_mm, side_mm])
    c._s.start_heading = np.array([1.0, 0.0])
    c._s.turned = turned_rad
    c._s.corners_turned = turned_rad if corners_turned_rad is None else corners_turned_rad
    return c, c.decide(measurement(), pose)


def test_once_round_a_closed_seam_its_first_legs_end_finishes_the_run_however_odometry_drifted():
    # turned once round and heading as at the start: this is the leg it began on, so its start lies
    # behind, whatever odometry says; turning on would go round the next legs a second time
    c, d = _once_round_at_a_corner(-2 * math.pi)
    assert d.finished and c.mode is Mode.FOLLOW


def test_once_round_the_run_finishes_at_its_first_legs_end_though_the_next_leg_went_unseen():
    # the next leg due and unseen in the last pictures would drop the corner (corner_unseen_at_turn);
    # once round, the first leg's end is the run's, whatever is seen past it
    c = ContinuousController(ContinuousParams(speed=150.0, closed_seam=True))
    pose = _up_to_a_corner(c)
    c._s.start_xy = np.array([pose.x + 40.0, 0.0])
    c._s.start_heading = np.array([1.0, 0.0])
    c._s.turned = c._s.corners_turned = -2 * math.pi
    c._s.corner_unseen = c.p.corner_unseen_at_turn
    assert c.decide(measurement(), pose).finished


@pytest.mark.parametrize(("side_mm", "finished"), [(50.0, True), (-150.0, True), (300.0, False), (-1000.0, False)])
def test_once_round_the_start_must_lie_on_the_leg_followed(side_mm, finished):
    # turned once round and past the start along the heading, but with the start far to the side of
    # the leg followed, the robot is on another leg or off the seam and spinning (realistic seed 4, a
    # turn wrongly given up: odometry once round after 4 of 9 corners, the start 1 m to the side).
    # A loop drifts odometry across the leg as along it (4-94 mm in 7 logged loops)
    c = ContinuousController(ContinuousParams(speed=150.0, closed_seam=True))
    pose = _follow_x_axis(c, 30)
    c._s.start_xy = np.array([pose.x - 100.0, side_mm])
    c._s.start_heading = np.array([1.0, 0.0])
    c._s.turned = c._s.corners_turned = -2 * math.pi
    assert c.decide(measurement(_x_axis_seam(pose)), pose).finished is finished


def test_once_round_at_a_corner_with_the_start_far_to_the_side_the_corner_is_turned_at():
    # the first leg's end finishes the run only if the start lies beside the leg (close_lateral_mm)
    c, d = _once_round_at_a_corner(-2 * math.pi, side_mm=300.0)
    assert not d.finished and c.mode is Mode.TURN


def test_before_once_round_a_corner_is_turned_at():
    c, d = _once_round_at_a_corner(-math.pi)
    assert not d.finished and c.mode is Mode.TURN


def test_once_round_by_odometry_but_not_by_the_corners_turns_a_corner_is_turned_at():
    # harsh seed 5: odometry's heading 22 deg adrift read -332 deg on the leg before the start's (once
    # round within the 30 deg tolerance); the corners' planned turns added up to -310
    c, d = _once_round_at_a_corner(math.radians(-332.0), corners_turned_rad=math.radians(-310.0))
    assert not d.finished and c.mode is Mode.TURN


def test_once_round_by_odometry_a_corner_far_short_of_the_start_is_turned_at():
    # odometry's heading drifted 22 deg in a harsh loop: on the leg before the start's, heading 50 deg
    # off the start's way, it read once round within the tolerance; the start lay 300 mm ahead
    c, d = _once_round_at_a_corner(-2 * math.pi, start_ahead_mm=300.0)
    assert not d.finished and c.mode is Mode.TURN


def _turning_at_a_corner() -> tuple[ContinuousController, Pose2]:
    """The tracker turning about a corner under its stripes' centre, 20 deg short of the next leg's
    travel (turned about the corner: the stripes' centre still over it)."""
    c = settled_controller()
    pose = _up_to_a_corner(c)
    c.decide(measurement(), pose)
    assert c.mode is Mode.TURN
    corner, travel = c._s.corner[0], c._s.corner[1]
    yaw = math.atan2(travel[1], travel[0]) - math.copysign(math.radians(20.0), c._s.corner[2])
    heading = np.array([math.cos(yaw), math.sin(yaw)])
    o = corner - c.p.pivot_x_mm * heading
    return c, Pose2(float(o[0]), float(o[1]), yaw)


def _line_across_stripes(at_y_mm: float, psi_deg: float):
    """A line the stripes cross near ``at_y_mm`` (body frame), heading ``psi_deg`` from the robot's."""
    t = math.tan(math.radians(psi_deg))
    return seam_line([(s, x, at_y_mm + (x - 67.5) * t) for s, x in (("a", 65.0), ("b", 70.0))])


def _towards_travel_deg(c: ContinuousController) -> float:
    """A heading 10 deg from the robot's, towards the planned travel (10 deg short of it)."""
    return math.copysign(10.0, c._s.corner[2])


def test_while_turning_a_line_far_to_the_side_of_the_corner_is_not_taken_for_the_next_leg():
    # 60 mm to the side of the corner, 10 deg off the planned travel and the heading: under harsh
    # speckle a stray pairing of crossings at the image's edge ended a turn on such a line
    c, pose = _turning_at_a_corner()
    planned = c._s.corner[1].copy()
    c.decide(measurement(_line_across_stripes(-60.0, _towards_travel_deg(c))), pose)
    assert c._s.corner[1] == pytest.approx(planned)


def test_while_turning_a_line_through_the_corner_says_how_far_is_left_to_turn():
    c, pose = _turning_at_a_corner()
    planned = c._s.corner[1].copy()
    c.decide(measurement(_line_across_stripes(0.0, _towards_travel_deg(c))), pose)
    assert c._s.corner[1] != pytest.approx(planned)


def test_while_turning_pictures_are_held_to_the_turns_plan_not_to_the_picture_before():
    # a picture 10 deg short of the plan is taken (within the drift allowed); one that says
    # 10 deg short of that picture's leg, 20 deg short of the plan, is not: misreads do not
    # walk the turn away a step at a time
    c, pose = _turning_at_a_corner()
    sign = math.copysign(1.0, c._s.corner[2])
    assert 10.0 < math.degrees(c.p.turn_drift(c._s.corner[2])) < 20.0
    planned = c._s.corner[1].copy()
    c.decide(measurement(_line_across_stripes(0.0, sign * 10.0)), pose)
    first = c._s.corner[1].copy()
    assert not np.allclose(first, planned)  # the first picture was taken
    c.decide(measurement(_line_across_stripes(0.0, sign * 0.5)), pose)
    assert c._s.corner[1] == pytest.approx(first)


def test_while_turning_a_line_through_the_corner_far_from_where_odometry_says_the_leg_lies_is_a_misread():
    # randomized seed 1, a -130 deg corner: 31 deg short of the next leg, a stripe's crossing placed in
    # the middle of a hole that ran along the last leg to the corner, paired with the next leg's on the
    # other stripe, said 7.5 deg were left; taken, the turn ended 23 deg short and the seam was lost.
    # Odometry drifts by the robot file's 2.5 % (at 90 deg, growing like the square root): a few degrees
    c, pose = _turning_at_a_corner()
    planned = c._s.corner[1].copy()
    gate = math.degrees(c.p.turn_drift(c._s.corner[2]))
    assert 5.0 < gate < 20.0 - 1.0  # the drift it allows for: more than odometry's, less than this misread's
    c.decide(measurement(_line_across_stripes(0.0, math.copysign(1.0, c._s.corner[2]))), pose)
    assert c._s.corner[1] == pytest.approx(planned)
    # a robot that states a turn's drift of 10 % believes it
    c, pose = _turning_at_a_corner()
    planned = c._s.corner[1].copy()
    c.p = dataclasses.replace(c.p, odometry=OdometryNoise(rotation_frac=0.10))
    c.decide(measurement(_line_across_stripes(0.0, math.copysign(1.0, c._s.corner[2]))), pose)
    assert c._s.corner[1] != pytest.approx(planned)


# --- a corner ahead is held only while its next leg stays in sight --------------------------------


def _odom_line_seen(pose: Pose2, point, direction):
    """The odom line through ``point`` along ``direction`` as the stripes see it from ``pose``
    (where each stripe crosses it), or None where it runs along them."""
    inv = pose.inverse()
    p0, dl = inv.apply(np.asarray(point, float)), inv.rotate(np.asarray(direction, float))
    if abs(dl[0]) < 1e-9:
        return None
    return seam_line([(name, x, p0[1] + (x - p0[0]) / dl[0] * dl[1]) for name, x in (("a", 65.0), ("b", 70.0))])


def _drive(c: ContinuousController, pose: Pose2, pictures: int, seen, until) -> list:
    """Drive ``c`` from ``pose`` for up to ``pictures`` pictures (exact steps), showing it the lines
    ``seen(k, pose)`` gives in picture k; stop once ``until(decisions)``. The decisions."""
    decisions: list = []
    for k in range(pictures):
        decisions.append(c.decide(measurement(*seen(k, pose)), pose))
        if until(decisions):
            break
        pose = _step(pose, drive_of(decisions[-1]), c.p.frame_period_s)
    return decisions


def _run_up(c: ContinuousController, pose: Pose2, corner_x: float, turn_deg: float, seen_in) -> list:
    """Follow the x axis towards a corner at (corner_x, 0) whose next leg leaves it turning by
    ``turn_deg``; the stripes see that leg in the pictures ``seen_in(k)`` says (k = 0, 1, ...).
    The decisions, up to the turn."""
    travel = np.array([math.cos(math.radians(turn_deg)), math.sin(math.radians(turn_deg))])

    def seen(k: int, pose: Pose2) -> list:
        nxt = _odom_line_seen(pose, (corner_x, 0.0), travel)
        return [_x_axis_seam(pose)] + ([nxt] if seen_in(k) and nxt is not None else [])

    return _drive(c, pose, 80, seen, until=lambda ds: c.mode is Mode.TURN)


def test_a_corner_whose_next_leg_vanishes_from_under_the_stripes_is_dropped():
    # a marker line the vision took for a line in two pictures, at 30 deg to the leg 45 mm to the right
    # of it: produced, it meets the leg 80 mm past the stripes, a -150 deg turn. A leg of a seam would
    # cross the stripes in every picture from there up to its corner; this one is gone: no turn onto it
    c = ContinuousController(ContinuousParams(speed=150.0))
    pose = _follow_x_axis(c, 30)
    corner_x = pose.x + 67.5 + 80.0
    decisions = _run_up(c, pose, corner_x, -150.0, seen_in=lambda k: k < 2)
    assert "corner" in decisions[1].note  # taken at first
    assert c.mode is not Mode.TURN
    assert not any("corner" in d.note for d in decisions[2 + c.p.corner_unseen_pictures :])


def test_without_the_next_leg_in_sight_rule_that_mark_is_turned_onto():
    # the same pictures, the rule switched off: the corner is held and turned at (the test above's control)
    c = ContinuousController(ContinuousParams(speed=150.0, corner_unseen_pictures=10**6, corner_unseen_at_turn=10**6))
    pose = _follow_x_axis(c, 30)
    _run_up(c, pose, pose.x + 67.5 + 80.0, -150.0, seen_in=lambda k: k < 2)
    assert c.mode is Mode.TURN


@pytest.mark.parametrize("rule", [True, False])
def test_a_mark_seen_just_short_of_where_it_would_meet_the_leg_is_not_turned_onto_unseen(rule):
    # harsh seed 2: a marker line 47 mm to the side of the leg, seen in two pictures, its line produced
    # meeting the leg 25 mm past the stripes (a -119 deg turn); run up to in four pictures, too few for
    # the corner_unseen_pictures rule, and unseen in them all. At the corner it is not turned onto;
    # without the rule at the turn (the control), it is
    off = {} if rule else {"corner_unseen_at_turn": 10**6}
    c = ContinuousController(ContinuousParams(speed=150.0, **off))
    pose = _follow_x_axis(c, 30)
    decisions = _run_up(c, pose, pose.x + 67.5 + 25.0, -119.0, seen_in=lambda k: k < 2)
    assert "corner" in decisions[1].note
    assert (c.mode is Mode.TURN) is not rule


def test_an_acute_corner_whose_next_leg_the_vision_misses_now_and_then_is_turned_at():
    # a 50 deg corner (turn -130 deg) seen 50 mm past the stripes; its next leg missed in every third
    # picture and in one burst of corner_unseen_pictures - 1: the corner is held up to the turn
    c = ContinuousController(ContinuousParams(speed=150.0))
    pose = _follow_x_axis(c, 30)
    n = c.p.corner_unseen_pictures
    _run_up(c, pose, pose.x + 67.5 + 50.0, -130.0, seen_in=lambda k: k % 3 != 2 and not 5 <= k < 5 + n - 1)
    assert c.mode is Mode.TURN


def test_an_obtuse_corner_ahead_is_held_while_its_next_leg_is_not_yet_under_the_stripes():
    # a 100 deg corner (turn -80 deg) ahead of the stripes: its next leg runs on ahead from the corner
    # and reaches the stripes only once they pass it, so nothing is due while running up; seen in two
    # pictures (the ambient image, at the edge of the view) and not again, the corner is still turned at
    from seamtrack.messages import SeamLine

    c = ContinuousController(ContinuousParams(speed=150.0))
    pose = _follow_x_axis(c, 30)
    corner_x = pose.x + 67.5 + 15.0
    travel = np.array([math.cos(math.radians(-80.0)), math.sin(math.radians(-80.0))])
    for k in range(80):
        lines = [_x_axis_seam(pose)]
        if k < 2:
            cb = pose.inverse().apply(np.array([corner_x, 0.0]))
            tb = pose.inverse().rotate(travel)
            p = cb + 10.0 * tb  # a stretch of the next leg just past the corner, seen in the ambient image
            theta = math.atan2(tb[0], tb[1])
            lines.append(SeamLine(theta, None, None, (float(p[0]), float(p[1])), (), "ambient", "none", 70.0))
        d = c.decide(measurement(*lines), pose)
        if c.mode is Mode.TURN:
            break
        pose = _step(pose, drive_of(d), c.p.frame_period_s)
    assert c.mode is Mode.TURN


def test_a_next_leg_seen_as_two_lines_in_one_picture_is_one_sighting_not_a_corner():
    # under full speckle on the stripes alone two pairings of one frame's breaks made two lines a few
    # mm apart, both taken for one next leg (randomized seed 5: a -149 deg turn at a -80 deg corner).
    # One picture is one sighting, whatever it holds: no corner until a second picture sees the leg
    def run(second_picture: bool) -> list:
        c = ContinuousController(ContinuousParams(speed=150.0))
        pose = _follow_x_axis(c, 30)
        corner = np.array([pose.x + 67.5 + 30.0, 0.0])
        travel = np.array([math.cos(math.radians(-130.0)), math.sin(math.radians(-130.0))])
        side = np.array([-travel[1], travel[0]])
        notes = []
        for k in range(3):
            lines = [_x_axis_seam(pose)]
            if k == 0 or (k == 1 and second_picture):
                lines += [_odom_line_seen(pose, corner + off * side, travel) for off in (0.0, 3.0)]
            d = c.decide(measurement(*lines), pose)
            notes.append(d.note)
            pose = _step(pose, drive_of(d), c.p.frame_period_s)
        return notes

    assert not any("corner" in n for n in run(second_picture=False))
    assert "corner" in run(second_picture=True)[1]


def _back_along_the_x_axis(offset_mm: float, angle_deg: float = 180.0, via_a_leg_between: bool = True) -> list:
    """Follow the x axis 180 mm to its end, then a leg that runs back at ``angle_deg`` to it: the
    decisions on that leg. ``via_a_leg_between``: after a short leg down from the end (a turn that
    overshot, then a search that took a line; randomized seed 5's), the leg runs through the point
    ``offset_mm`` to the side of the axis 60 mm short of its end; else it leaves the axis's end
    itself (a sharp corner), the stripes 60 mm along it."""
    c = ContinuousController(ContinuousParams(speed=150.0))
    pose = _follow_x_axis(c, 30)
    end = np.array([pose.x + 67.5, 0.0])
    a = math.radians(angle_deg)
    travel = np.array([math.cos(a), math.sin(a)])
    if via_a_leg_between:  # as a turn that ended on odometry would leave it
        c.map.advance(end, np.array([0.0, -1.0]))
        c.map.current.points += [(float(end[0]), -y) for y in (5.0, 10.0, 15.0)]
        through = end + np.array([-60.0, offset_mm])
    else:
        through = end + 60.0 * travel
    c.map.advance(end, travel)
    c.mode = Mode.FOLLOW
    return _drive(
        c,
        Pose2(*(through - 67.5 * travel), a),
        40,
        lambda k, pose: [_odom_line_seen(pose, through, travel)],
        until=lambda ds: ds[-1].lost or ds[-1].finished,
    )


def test_a_leg_followed_back_along_one_already_followed_loses_the_run():
    # a closed seam never runs back over itself: once the leg followed lies on the line of one
    # already followed, the other way, the run is lost (not, later, "once round": randomized seed 5
    # read once round after 2 of 9 corners)
    decisions = _back_along_the_x_axis(offset_mm=6.0)
    assert decisions[-1].lost and "already followed" in decisions[-1].note
    # a leg the other way 60 mm to the side is another leg of the seam (a U): followed on
    assert not any(d.lost for d in _back_along_the_x_axis(offset_mm=60.0))


def test_a_sharp_corners_next_leg_beside_the_leg_just_left_is_followed_on():
    # a 158 deg corner read at 164 deg (4 deg of odometry's drift in the turn): its leg runs back
    # beside the leg just left, within the retrace angle and 30 mm of it for a hundred mm; that
    # leg is its neighbour at a corner, not a leg found again
    decisions = _back_along_the_x_axis(offset_mm=0.0, angle_deg=-(180.0 - 16.0), via_a_leg_between=False)
    assert len(decisions) == 40 and not any(d.lost for d in decisions)


def _turn_with_the_leg_running_on(runs_on: bool) -> list:
    """Up to a corner 3 mm past the stripes' centre (its next leg, -46 deg, seen in three
    pictures), then six pictures of the turn in which the stripes cross the current leg where it
    would run on past the corner (an X: a marker line across the seam) or see nothing of it (an L)."""
    c = ContinuousController(ContinuousParams(speed=150.0))
    pose = _follow_x_axis(c, 30)
    corner = (pose.x + 67.5 + 3.0, 0.0)
    travel = (math.cos(math.radians(-46.0)), math.sin(math.radians(-46.0)))

    def seen(k: int, pose: Pose2) -> list:
        lines = [_x_axis_seam(pose)] if c.mode is not Mode.TURN or runs_on else []
        nxt = _odom_line_seen(pose, corner, travel)
        return lines + ([nxt] if k < 3 and nxt is not None else [])

    return _drive(c, pose, 60, seen, until=lambda ds: sum("turning" in d.note for d in ds) >= 6)


def test_a_turn_at_a_corner_the_current_leg_runs_on_past_is_given_up():
    # randomized seed 4: a marker line crossing the seam under the stripes, taken for a next leg
    # in the one picture that made the corner; all through the turn the stripe past the corner
    # still crossed the seam. A corner's leg ends there: three such pictures and the turn is given up
    decisions = _turn_with_the_leg_running_on(runs_on=True)
    notes = [d.note for d in decisions]
    first_turn = next(i for i, n in enumerate(notes) if "turning" in n)
    assert any("given up" in n for n in notes[first_turn : first_turn + 4])
    # at a true corner (an L) the stripes see nothing of the leg past it: the turn goes on
    assert not any("given up" in d.note for d in _turn_with_the_leg_running_on(runs_on=False))
    assert "turning" in _turn_with_the_leg_running_on(runs_on=False)[-1].note


@pytest.mark.parametrize(("turn_deg", "from_deg"), [(-46.0, 25.0)])
def test_the_leg_seen_past_the_corner_late_in_a_turn_does_not_give_it_up(turn_deg, from_deg):
    # later in a turn odometry's drift moves what the stripes see against the corner by millimetres,
    # and past 90 deg stripe a sweeps the current leg's line past the corner where the next leg's
    # first millimetres lie (realistic seed 4: a -130 deg turn given up at 120 deg, the seam lost).
    # Only the turn's first half and first 45 deg are looked at: seen from past either, the turn goes on
    c = ContinuousController(ContinuousParams(speed=150.0))
    pose = _follow_x_axis(c, 30)
    corner = (pose.x + 67.5 + 3.0, 0.0)
    travel = (math.cos(math.radians(turn_deg)), math.sin(math.radians(turn_deg)))

    def seen(k: int, pose: Pose2) -> list:
        late = c.mode is Mode.TURN and abs(pose.yaw) > math.radians(from_deg)
        lines = [_x_axis_seam(pose)] if c.mode is not Mode.TURN or late else []
        nxt = _odom_line_seen(pose, corner, travel)
        return lines + ([nxt] if k < 3 and nxt is not None else [])

    def turned(ds: list) -> bool:
        return any("turning" in d.note for d in ds) and "turning" not in ds[-1].note

    decisions = _drive(c, pose, 120, seen, until=turned)
    assert sum("turning" in d.note for d in decisions) >= 8
    assert not any("given up" in d.note for d in decisions)


@pytest.mark.parametrize("turn_deg", [-12.0, -20.0, 20.0, 30.0])
def test_a_line_paired_across_a_shallow_corners_vertex_is_no_sign_of_the_leg_running_on(turn_deg):
    # the stripes straddling the vertex, the stripes alone pair stripe a's crossing of the leg behind
    # it with stripe b's of the next leg past it: a line at about half the turn, its crossing on b
    # near the leg's line past the corner. Only a line within a quarter of the turn (and the same-line
    # angle) is the leg itself, run on
    from seamtrack.control.seam_map import LineObs

    c = ContinuousController(ContinuousParams(speed=150.0))
    _follow_x_axis(c, 30)
    corner = np.array([300.0, 0.0])
    t = math.radians(turn_deg)
    # stripe a 3 mm behind the vertex, stripe b 2 mm along the next leg past it (5 mm apart along x)
    a_pt, b_pt = corner + (-3.0, 0.0), corner + 2.0 * np.array([math.cos(t), math.sin(t)])
    across = (b_pt - a_pt) / np.linalg.norm(b_pt - a_pt)
    c._s.frame_obs = [LineObs(across, np.array([a_pt, b_pt]), 10.0)]
    assert not c._leg_runs_on_past(corner, t)
    c._s.frame_obs = [LineObs(np.array([1.0, 0.0]), np.array([a_pt, corner + (2.5, 0.0)]), 10.0)]
    assert c._leg_runs_on_past(corner, t)


def test_a_search_that_finds_a_leg_already_followed_the_other_way_takes_no_corner():
    # randomized seed 5: from a wrong heading a search swept the stripes back onto the leg two legs
    # back and took it the other way round. A corner onto a next leg that runs back along a leg
    # already followed is refused; the same corner with that leg not among those followed is taken
    from seamtrack.control.seam_map import Leg, LineObs

    def plausible(followed_before: bool) -> bool:
        c = ContinuousController(ContinuousParams(speed=150.0))
        _follow_x_axis(c, 30)  # the x axis from 0 to ~250 mm
        west, down = np.array([-1.0, 0.0]), np.array([0.0, -1.0])
        back_up = np.array([-0.6, 0.8])
        if not followed_before:
            c.map.current = Leg(down)  # (the axis not among the legs followed)
        # a wrong turn down from (250, 0) to (250, -40), then up and back, to (235, -20)
        c.map.advance(np.array([250.0, 0.0]), down)
        c.map.current.points += [(250.0, -y) for y in range(0, 42, 6)]
        c.map.advance(np.array([250.0, -40.0]), back_up)
        c.map.current.points += [(250.0 - 0.6 * t, -40.0 + 0.8 * t) for t in range(0, 26, 5)]
        # the search sees the axis the other way round in two pictures, 70-110 mm short of its end
        for k, x in enumerate((150.0, 140.0)):
            c.map.add([LineObs(west, np.array([[x, 0.0], [x - 5.0, 0.0]]), 50.0 + k)])
        corner = c.map.corner()  # where the leg up meets the axis produced: (220, 0), turning +53 deg
        assert corner is not None and math.dist(corner[0], (220.0, 0.0)) < 1.0
        return c._plausible(corner, Pose2(235.0, -20.0, math.atan2(0.8, -0.6)))

    assert plausible(followed_before=False)
    assert not plausible(followed_before=True)


@pytest.mark.parametrize(("earlier", "plausible"), [(None, False), ((-150.0, 40.0), False), ((3.0, 1.0), True)])
def test_corners_the_vision_located_count_by_the_pictures_that_located_this_one(earlier, plausible):
    # two corners located in one picture are one sighting, whatever else was glimpsed on the leg: a
    # corner located 150 mm back and 40 mm to the side in an earlier picture says nothing of this
    # one; the same corner located again in an earlier picture is a second sighting
    east, down = np.array([1.0, 0.0]), np.array([0.0, -1.0])
    c = ContinuousController(ContinuousParams(speed=150.0))
    pose = _follow_x_axis(c, 30)
    cx = pose.x + 90.0
    if earlier is not None:
        c.map.observe_corners([(np.array([cx + earlier[0], earlier[1]]), east, down)], t_s=0.5)
    c.map.observe_corners([(np.array([cx, 0.0]), east, down)] * 2, t_s=1.2)
    corner = c.map.corner()
    assert corner is not None and math.dist(corner[0], (cx, 0.0)) < 5.0
    assert c._plausible(corner, pose) is plausible


def test_following_a_leg_it_says_where_it_expects_the_seam_under_the_stripes():
    c = ContinuousController(ContinuousParams(speed=150.0))
    pose = _follow_x_axis(c, 30)
    assert c.mode is Mode.FOLLOW
    d = c.decide(measurement(_x_axis_seam(pose)), pose)
    a = d.seam_ahead
    assert a is not None
    # on the seam's line (odom y = 0) round the stripes, heading along it, its direction's
    # uncertainty no less than the odometry's heading wander over the window
    assert abs(a.y_mm) < 0.05 and abs(a.heading) < math.radians(0.05)
    assert a.heading_u >= c.p.ahead_heading_u_min
    # placed in the next picture's base frame (after this decision's drive), the stripes' crossings of
    # the seam there lie on it
    nxt = _step(pose, drive_of(d), c.p.frame_period_s)
    hint = a.hint_at(nxt)
    for x in (65.0, 70.0):
        y = -(nxt.y + x * math.sin(nxt.yaw)) / math.cos(nxt.yaw)
        assert hint.distance_mm(x, y) < 0.05


def test_just_after_a_turn_it_expects_no_seam_until_the_stripes_are_clear_of_the_corner():
    c = settled_controller()
    pose = _up_to_a_corner(c)
    assert c._s.corner is not None
    corner, travel = c._s.corner[0].copy(), c._s.corner[1].copy()
    for _ in range(400):  # the turn, by odometry alone
        d = c.decide(measurement(), pose)
        if c.mode is not Mode.TURN:
            break
        pose = _step(pose, drive_of(d), c.p.frame_period_s)
    assert c.mode is Mode.FOLLOW
    # then along the next leg, as the stripes see it: no hint while they lie within
    # ahead_corner_clear_mm of the corner turned at, hints once they are past it
    seen = []
    for _ in range(60):
        d = c.decide(measurement(_odom_line_seen(pose, corner, travel)), pose)
        stripes = pose.xy + c.p.stripe_x_mm * pose.heading
        seen.append((float((stripes - corner) @ travel), d.seam_ahead is not None))
        pose = _step(pose, drive_of(d), c.p.frame_period_s)
    assert not any(hinted for along, hinted in seen if along <= c.p.ahead_corner_clear_mm)
    assert any(hinted for along, hinted in seen if along > c.p.ahead_corner_clear_mm)


def test_searching_or_near_a_corner_it_expects_no_seam():
    c = ContinuousController(ContinuousParams(speed=150.0))
    _ended_leg(c)
    assert c.mode is Mode.SEARCH
    assert c.decide(measurement(), Pose2()).seam_ahead is None
    # a corner located ahead: the seam is expected under the stripes up to ahead_corner_clear_mm short
    # of it (there a break may hold the next leg's groove too), not nearer
    for clear_mm, expected in ((c.p.ahead_corner_clear_mm + 10.0, True), (c.p.ahead_corner_clear_mm - 5.0, False)):
        c = ContinuousController(ContinuousParams(speed=150.0))
        at = _up_to_a_corner(c)
        pose = Pose2(at.x - clear_mm, at.y, 0.0)
        d = c.decide(measurement(line(pose.y)), pose)
        assert c.mode is Mode.FOLLOW and c._s.corner is not None
        assert (d.seam_ahead is not None) is expected


def test_its_decisions_carry_the_directions_of_travel_of_the_legs_it_knows():
    from seamtrack.control.seam_map import Leg

    c = settled_controller()
    (h,) = c.decide(measurement(line(0.0)), Pose2()).travel_headings
    assert abs(h) < math.radians(0.5)  # along the leg followed, +x
    pose = _up_to_a_corner(c)
    corner, travel = c._s.corner[0].copy(), c._s.corner[1].copy()
    # a leg left two corners back, running against the next one (a U): it must sign nothing now
    c.map.done_legs.append(Leg(-travel))
    d = c.decide(measurement(), pose)
    assert c.mode is Mode.TURN
    # mid-turn: the leg come by and the next one, from the corner; not the one two corners back
    assert len(d.travel_headings) == 2
    assert abs(d.travel_headings[1] - math.atan2(travel[1], travel[0])) < 1e-9
    for _ in range(400):
        pose = _step(pose, drive_of(d), c.p.frame_period_s)
        d = c.decide(measurement(), pose)
        if c.mode is not Mode.TURN:
            break
    # turned: the new leg followed, and the one just left while the stripes are near the corner ...
    assert len(d.travel_headings) == 2 and abs(d.travel_headings[1]) < math.radians(0.5)
    # ... and beyond the map's window past it, the new leg alone
    for _ in range(80):
        pose = _step(pose, drive_of(d), c.p.frame_period_s)
        d = c.decide(measurement(_odom_line_seen(pose, corner, travel)), pose)
    stripes = pose.xy + c.p.stripe_x_mm * pose.heading
    assert float((stripes - corner) @ travel) > c.p.window_mm
    (h,) = d.travel_headings
    assert abs(h - math.atan2(travel[1], travel[0])) < math.radians(1.0)
