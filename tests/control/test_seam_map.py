"""The seam map on constructed observations (odom frame, mm)."""

import math

import numpy as np
import pytest

from seamtrack.control.seam_map import Leg, LineObs, PastEnd, SeamMap

DOWN = np.array([0.0, -1.0])


def obs_down(x_mm: float, y_mm: float) -> LineObs:
    """A line running down (-y) at x, crossed by the two stripes 5 mm apart around y."""
    return LineObs(DOWN, np.array([[x_mm, y_mm], [x_mm, y_mm - 5.0]]), 0.0)


def map_at_a_corner(next_leg_x_mm: float) -> SeamMap:
    """Along +x to a corner at (0, 0), the next leg running down, seen at x before the turn."""
    m = SeamMap()
    m.start(LineObs(np.array([1.0, 0.0]), np.array([[-60.0, 0.0], [-55.0, 0.0]]), 0.0), np.array([1.0, 0.0]))
    for x in np.arange(-50.0, 0.0, 5.0):
        m.add([LineObs(np.array([1.0, 0.0]), np.array([[x, 0.0]]), 0.0)])
    for y in np.arange(-20.0, -100.0, -10.0):
        m.add([obs_down(next_leg_x_mm, y)])
    return m


def test_after_a_turn_ended_on_a_line_the_stripes_cross_the_next_leg_restarts_from_it():
    # odometry drifted 20 mm during the turn: the next leg's points seen before it lie off the line seen now
    m = map_at_a_corner(next_leg_x_mm=0.0)
    m.advance(np.array([0.0, 0.0]), DOWN, seen=obs_down(20.0, -5.0))
    later = m.add([obs_down(20.3, -12.0)])
    assert len(later["on_current"]) == 1
    fit = m.current.local_fit(np.array([20.0, -10.0]), 35.0, min_points=3)
    assert fit is not None and fit[0][0] == pytest.approx(20.0, abs=0.5)


def test_after_a_turn_ended_on_odometry_the_next_leg_keeps_what_was_seen_of_it():
    m = map_at_a_corner(next_leg_x_mm=0.0)
    n_seen = len(m.next.points)
    m.advance(np.array([0.0, 0.0]), DOWN)
    assert len(m.current.points) == n_seen


# --- a picture's lines placed in the odom frame --------------------------------------------------


def test_a_line_weighs_the_sum_of_its_crossings_quality():
    import math

    from seamtrack.control.seam_map import line_weight
    from seamtrack.messages.examples import seam_line, straight_line

    both_clean = straight_line(math.radians(90.0), 0.0, quality=1.0)
    both_dim = straight_line(math.radians(90.0), 0.0, quality=0.3)
    one_stripe = seam_line([("b", 70.0, 0.0)], theta=math.radians(90.0))
    assert line_weight(both_clean) == pytest.approx(2.0)
    assert line_weight(both_dim) == pytest.approx(0.6)
    assert line_weight(one_stripe) == pytest.approx(1.0)
    assert line_weight(both_clean) > line_weight(one_stripe) > line_weight(both_dim)


def test_an_ambient_only_line_carries_no_stripe_weight_and_is_marked_so():
    import math
    from dataclasses import replace

    from seamtrack.control.seam_map import observations_of
    from seamtrack.geometry import Pose2
    from seamtrack.messages.examples import measurement, straight_line

    crossed = straight_line(math.radians(90.0), 1.0, quality=0.8)
    # the same kind of line seen only in the ambient image: no crossings, its point where it was traced
    ahead = replace(
        straight_line(math.radians(30.0), -20.0), crossings=(), theta_source="ambient", offset_source="ambient"
    )
    obs = observations_of(measurement(crossed, ahead), Pose2(100.0, 0.0, math.pi / 2), t_s=0.5)
    assert [o.ambient for o in obs] == [False, True]
    assert obs[0].weight == pytest.approx(1.6) and obs[1].weight == 0.0
    assert all(o.t_s == 0.5 for o in obs)
    # placed in the odom frame through the pose: the stripes' crossings 65-70 mm ahead of O (along +y),
    # 1 mm to its left (-x)
    assert obs[0].points[:, 1] == pytest.approx([65.0, 70.0])
    assert obs[0].points[:, 0] == pytest.approx([99.0, 99.0])


# --- where the corner is: the vision's corners and the legs' intersection --------------------------


def test_far_off_vision_corners_give_way_to_the_legs_intersection():
    # the vision located "corners" 200+ mm away (two other lines crossing far off, seen along this leg);
    # the legs' own lines meet at (0, 0): that is the corner, not the far-off median
    m = map_at_a_corner(next_leg_x_mm=0.0)
    m.observe_corners([(np.array([300.0, 200.0]), np.array([1.0, 0.0]), DOWN)] * 3, t_s=1.0)
    c = m.corner()
    assert c is not None
    assert np.hypot(*c[0]) < 5.0  # at the intersection, within the fitted lines' noise
    assert c[2] == pytest.approx(-np.pi / 2, abs=0.05)


def test_vision_corners_that_agree_with_the_legs_intersection_are_used():
    # two pictures placed the corner 2 mm from the intersection: the vision's (the ambient image sees it
    # most precisely) is taken
    m = map_at_a_corner(next_leg_x_mm=0.0)
    m.observe_corners([(np.array([2.0, 0.5]), np.array([1.0, 0.0]), DOWN)] * 2, t_s=1.0)
    c = m.corner()
    assert c is not None and c[0] == pytest.approx([2.0, 0.5])


def test_a_corner_is_sought_only_within_reach_of_where_it_is_asked():
    m = map_at_a_corner(next_leg_x_mm=0.0)
    assert m.corner(near=np.array([0.0, 10.0]), reach_mm=50.0) is not None
    assert m.corner(near=np.array([400.0, 0.0]), reach_mm=50.0) is None


def test_two_nearly_parallel_lines_make_no_corner():
    # the leg along +x, then a line 4 deg off it and 20 mm to its left: the same leg seen again after
    # odometry drifted (beyond the same-line distance, within the same-line angle). They would "meet"
    # 290 mm back: no corner is built from them
    m = SeamMap()
    m.start(LineObs(np.array([1.0, 0.0]), np.array([[-60.0, 0.0], [-55.0, 0.0]]), 0.0), np.array([1.0, 0.0]))
    for x in np.arange(-50.0, 0.0, 5.0):
        m.add([LineObs(np.array([1.0, 0.0]), np.array([[x, 0.0]]), 0.0)])
    d = np.array([np.cos(np.radians(4.0)), np.sin(np.radians(4.0))])
    for x in (10.0, 20.0, 30.0):
        m.add([LineObs(d, np.array([[x, 20.0 + x * d[1] / d[0]]]), 0.0)])
    assert m.next is not None  # the map did take it for another line ...
    assert m.corner() is None  # ... but no corner is made of it


def test_a_vision_corner_whose_next_leg_runs_along_this_one_is_ignored():
    m = map_at_a_corner(next_leg_x_mm=0.0)
    m.next = None
    along = np.array([np.cos(np.radians(3.0)), np.sin(np.radians(3.0))])
    m.observe_corners([(np.array([5.0, 0.0]), np.array([1.0, 0.0]), along)] * 3, t_s=1.0)
    assert m.corner() is None


def test_an_end_the_ambient_image_saw_is_kept_on_the_leg():
    m = SeamMap()
    m.start(LineObs(np.array([1.0, 0.0]), np.array([[0.0, 0.0], [5.0, 0.0]]), 0.0), np.array([1.0, 0.0]))
    m.add([LineObs(np.array([1.0, 0.0]), np.array([[10.0, 0.0], [15.0, 0.0]]), 0.1, end=np.array([30.0, 0.0]))])
    assert m.current.end_seen_near(np.array([25.0, 0.3]), 10.0)
    assert not m.current.end_seen_near(np.array([80.0, 0.0]), 10.0)


def _along_to_corner() -> SeamMap:
    """Along +x up to x = 0, no next leg yet."""
    m = SeamMap()
    m.start(LineObs(np.array([1.0, 0.0]), np.array([[-60.0, 0.0], [-55.0, 0.0]]), 0.0), np.array([1.0, 0.0]))
    for x in np.arange(-50.0, 0.0, 5.0):
        m.add([LineObs(np.array([1.0, 0.0]), np.array([[x, 0.0]]), 0.0)])
    return m


def _line_down_to(y_stop_mm: float) -> LineObs:
    """A line running down (-y) at x = 0 that the stripes cross at y = 40 and 35 mm, and that the
    ambient image shows stopping at y = ``y_stop_mm`` (its near end, towards the current leg at y = 0)."""
    up = -DOWN
    return LineObs(DOWN, np.array([[0.0, 40.0], [0.0, 35.0]]), 0.0, stops=((np.array([0.0, y_stop_mm]), -up),))


def test_a_next_leg_seen_to_stop_short_of_the_current_one_makes_no_corner():
    # a scratch or an ink line crossing the stripes 35-40 mm to the side, which the ambient image shows
    # ending 30 mm before it would meet the seam: the two lines meet at (0, 0) on paper, not on the skin
    m = _along_to_corner()
    m.add([_line_down_to(30.0)])
    m.add([_line_down_to(29.0)])
    assert m.next is not None
    assert m.corner() is None


def test_a_next_leg_seen_to_reach_the_current_one_makes_its_corner():
    # the same line traced down to 5 mm from the seam (a leg's trace stops about that short of its
    # corner: the groove's rounding, the other leg's half width): the corner is where they meet
    m = _along_to_corner()
    m.add([_line_down_to(5.0)])
    m.add([_line_down_to(4.0)])
    c = m.corner()
    assert c is not None and np.hypot(*c[0]) < 1.0


def test_one_picture_that_saw_the_line_stop_short_is_outvoted_by_those_that_saw_it_reach():
    m = _along_to_corner()
    m.add([_line_down_to(30.0)])  # the trace broke off once (speckle)
    m.add([_line_down_to(5.0)])
    m.add([_line_down_to(4.0)])
    assert m.corner() is not None


def test_a_lines_visible_ends_are_placed_in_the_odom_frame_pointing_away_from_it():
    import math
    from dataclasses import replace

    from seamtrack.control.seam_map import observations_of
    from seamtrack.geometry import Pose2
    from seamtrack.messages.examples import measurement, straight_line

    # a line along the robot's heading (theta 90 deg), seen to stop 80 mm ahead of O (its forward end)
    line = replace(straight_line(math.radians(90.0), 0.0), ends=(None, (80.0, 0.0)))
    (obs,) = observations_of(measurement(line), Pose2(100.0, 0.0, math.pi / 2), t_s=0.0)
    ((point, outward),) = obs.stops
    assert point == pytest.approx([100.0, 80.0])  # the robot heads +y in odom
    assert outward == pytest.approx([0.0, 1.0])  # on past the forward end: further ahead


def test_where_the_stripes_saw_the_current_leg_run_on_there_is_no_corner():
    # a scratch meeting the seam at x = 0 (a T): the stripes crossed the seam on to x = 20 in two
    # pictures; the scratch, seen as a next leg, and the vision's corners there make no corner
    m = _along_to_corner()
    m.add([LineObs(np.array([1.0, 0.0]), np.array([[15.0, 0.0], [20.0, 0.0]]), 1.0)])
    m.add([LineObs(np.array([1.0, 0.0]), np.array([[17.0, 0.0], [22.0, 0.0]]), 1.1)])
    m.add([_line_down_to(3.0)])
    m.add([_line_down_to(4.0)])
    m.observe_corners([(np.array([0.5, 0.0]), np.array([1.0, 0.0]), DOWN)] * 2, t_s=1.0)
    assert m.next is not None
    assert m.corner() is None


def test_one_picture_of_the_leg_past_a_corner_does_not_undo_it():
    # a single picture's crossings a little past the corner (the rounding at the vertex, a stray
    # pairing) leave the corner standing
    m = _along_to_corner()
    m.add([LineObs(np.array([1.0, 0.0]), np.array([[15.0, 0.0], [20.0, 0.0]]), 1.0)])
    m.add([_line_down_to(3.0)])
    m.add([_line_down_to(4.0)])
    assert m.corner() is not None


def test_where_the_ambient_image_traced_the_current_leg_on_ahead_there_is_no_corner():
    # a scratch crossing the seam at the stripes (an X): the stripes cannot see past themselves, but
    # the ambient image traced the seam on 18 mm beyond the crossing point in two pictures
    m = _along_to_corner()
    for t in (1.0, 1.1):
        m.add(
            [
                LineObs(
                    np.array([1.0, 0.0]),
                    np.array([[-2.5, 0.0], [2.5, 0.0]]),
                    t,
                    stretch=np.array([[-18.0, 0.0], [18.0, 0.0]]),
                )
            ]
        )
    m.add([_line_down_to(3.0)])
    m.add([_line_down_to(4.0)])
    assert m.corner() is None


def _crossing_line(t: float, reach_back_mm: float) -> LineObs:
    """A line running down (-y) at x = 0, crossed by the stripes at y = 40 and 35 mm, that the
    ambient image shows from y = 60 down to y = -``reach_back_mm`` (past the current leg at y = 0)."""
    return LineObs(
        DOWN, np.array([[0.0, 40.0], [0.0, 35.0]]), t, stretch=np.array([[0.0, 60.0], [0.0, -reach_back_mm]])
    )


def test_a_line_seen_to_run_on_through_the_current_leg_is_no_next_leg():
    # a marker line crossing the seam under the stripes (an X): the ambient image shows it 20 mm
    # on past the seam in two pictures. A corner's next leg starts at the vertex (an L): its
    # trace stops about 5 mm short of it, so the same line shown reaching 4 mm past is a corner
    m = _along_to_corner()
    for t in (1.0, 1.1):
        m.add([_crossing_line(t, 20.0)])
    assert m.next is not None
    assert m.corner() is None
    m = _along_to_corner()
    for t in (1.0, 1.1):
        m.add([_crossing_line(t, 4.0)])
    c = m.corner()
    assert c is not None and np.hypot(*c[0]) < 1.0
    # one picture that showed it run on does not undo the corner (a stray trace)
    m.add([_crossing_line(1.2, 20.0)])
    assert m.corner() is not None


def test_a_line_elsewhere_taken_for_the_next_leg_does_not_undo_a_corner_the_vision_saw():
    # a marker line parallel to the seam 20 mm to its right, seen well behind the corner
    # point, is the map's next leg; a corner the vision located at (0, 0), turning left,
    # is judged by lines through it, not by that one
    m = _along_to_corner()
    for t in (1.0, 1.1):
        m.add([LineObs(np.array([1.0, 0.0]), np.array([[-20.0, -20.0], [-15.0, -20.0]]), t)])
    m.observe_corners([(np.array([0.0, 0.0]), np.array([1.0, 0.0]), np.array([0.0, 1.0]))] * 3, t_s=1.0)
    c = m.corner()
    assert c is not None and np.hypot(*c[0]) < 1.0


# --- a line running back along a leg already followed ---------------------------------------------


def _line_at(t_s: float, x_mm: float, y_mm: float, direction) -> LineObs:
    """A line along ``direction`` crossed by the stripes at (x, y) and 5 mm on, seen at ``t_s``."""
    d = np.asarray(direction, float)
    return LineObs(d, np.array([[x_mm, y_mm], [x_mm, y_mm] + 5.0 * d]), t_s)


def _one_leg_done() -> SeamMap:
    """Along +x from x = 0 to 300 mm, then round a corner there onto a leg running up (+y)."""
    m = SeamMap()
    east = np.array([1.0, 0.0])
    m.start(_line_at(0.0, 0.0, 0.0, east), east)
    for k, x in enumerate(np.arange(6.0, 300.0, 6.0)):
        m.add([_line_at(0.04 * (k + 1), float(x), 0.0, east)])
    m.advance(np.array([300.0, 0.0]), np.array([0.0, 1.0]))
    return m


@pytest.mark.parametrize(
    ("y_mm", "direction", "x_mm", "retraced"),
    [
        # the leg done, seen again the other way (odometry 8 mm and 4 deg adrift since): a retrace
        (8.0, (-math.cos(math.radians(4.0)), math.sin(math.radians(4.0))), 150.0, True),
        (-20.0, (-1.0, 0.0), 150.0, True),
        # a line the other way 40 mm to its side (a U-shaped seam's far leg, odometry's drift apart)
        (40.0, (-1.0, 0.0), 150.0, False),
        # the leg's own way (the run back on its first leg, once round)
        (5.0, (1.0, 0.0), 150.0, False),
        # the other way, but where the leg done was never seen (its line produced)
        (0.0, (-1.0, 0.0), 420.0, False),
        # 25 deg off its reversed: a leg leaving at a corner sharper than any believed (160 deg)
        (0.0, (-math.cos(math.radians(25.0)), math.sin(math.radians(25.0))), 150.0, False),
    ],
)
def test_a_line_running_back_along_a_leg_already_followed_is_told(y_mm, direction, x_mm, retraced):
    m = _one_leg_done()
    d = np.asarray(direction, float)
    line = Leg(d)
    for k in range(2):
        line.add(_line_at(20.0 + 0.04 * k, x_mm + 6.0 * k * d[0], y_mm + 6.0 * k * d[1], d))
    assert m.retraced(line, math.radians(20.0), 30.0) is retraced


def test_a_leg_counts_the_pictures_that_saw_it_not_its_lines():
    # two lines of one picture on the same leg (the vision split one line, or paired two breaks of
    # one frame) are one sighting; a second picture is a second
    m = _one_leg_done()
    up = (0.0, 1.0)
    m.add([_line_at(30.0, -100.0, 50.0, up), _line_at(30.0, -100.0, 58.0, up)])
    assert m.next is not None and len(m.next.directions) == 2 and m.next.pictures == 1
    m.add([_line_at(30.04, -100.0, 64.0, up)])
    assert m.next.pictures == 2


def _leg_seen_to_x0() -> SeamMap:
    """Along +x, the last crossing seen at (0, 0) at t = 1.0 s."""
    m = SeamMap()
    m.start(LineObs(np.array([1.0, 0.0]), np.array([[-60.0, 0.0], [-55.0, 0.0]]), 0.0), np.array([1.0, 0.0]))
    for i, x in enumerate(np.arange(-50.0, 1.0, 5.0)):
        m.add([LineObs(np.array([1.0, 0.0]), np.array([[x, 0.0]]), 0.1 * i)])
    return m


#: the leg judged ended: 8 mm of margin, stripes at most 150 mm/s along it, 5 mm apart
ENDED = PastEnd(margin_mm=8.0, speed_mm_s=150.0, stripes_spread_mm=5.0, frame_period_s=0.04)


def _lone(x_mm: float, t_s: float) -> LineObs:
    return LineObs(None, np.array([[x_mm, 1.0]]), t_s)


def _end_x(m: SeamMap) -> float:
    assert m.current is not None
    last = m.current.last_point()
    assert last is not None
    return float(last[0])


def test_one_pictures_crossing_past_where_the_leg_was_seen_to_end_is_held():
    # a speckle dropout lying on the leg's line 50 mm past its end: the leg's end stays put
    m = _leg_seen_to_x0()
    a = m.add([_lone(50.0, 3.0)], past_end=ENDED)
    assert a["held"] == 1 and a["on_current"] == []
    assert _end_x(m) == pytest.approx(0.0)


def test_a_later_picture_further_on_makes_the_leg_run_on_through_both():
    # the seam running on under the moving stripes: 6 mm on a picture (150 mm/s, 40 ms)
    m = _leg_seen_to_x0()
    m.add([_lone(50.0, 3.0)], past_end=ENDED)
    a = m.add([_lone(56.0, 3.04)], past_end=ENDED)
    assert a["held"] == 0 and len(a["on_current"]) == 1
    assert _end_x(m) == pytest.approx(56.0)
    assert m.current is not None and 3.0 in m.current.seen_at and 3.04 in m.current.seen_at


def test_a_mark_seen_at_one_place_in_two_pictures_is_held():
    # stripe b, then stripe a a picture later, over one mark on the leg's line: one place
    m = _leg_seen_to_x0()
    m.add([_lone(50.0, 3.0)], past_end=ENDED)
    a = m.add([_lone(50.4, 3.04)], past_end=ENDED)
    assert a["held"] == 1 and _end_x(m) == pytest.approx(0.0)


def test_a_later_line_short_of_a_held_one_or_out_of_the_stripes_reach_does_not_let_it_in():
    # a dropout far on, then a crossing short of it: the far one is not on the way to it
    m = _leg_seen_to_x0()
    m.add([_lone(53.0, 3.0)], past_end=ENDED)
    m.add([_lone(10.0, 3.04)], past_end=ENDED)
    assert _end_x(m) == pytest.approx(0.0)
    # a second dropout further on than the stripes can have come since (6 mm + 5 mm)
    m.add([_lone(30.0, 3.08)], past_end=ENDED)
    assert _end_x(m) == pytest.approx(0.0)
    # the seam seen on from the crossing at 10 mm: it and the 10 mm one go in, the far ones stay held
    m.add([_lone(16.0, 3.12)], past_end=ENDED)
    assert _end_x(m) == pytest.approx(16.0)
    assert sorted(round(float(h.tip[0])) for h in m.held) == [30, 53]


def test_two_lines_of_one_picture_past_the_end_are_not_two_pictures_and_their_order_does_not_matter():
    for xs in ((50.0, 56.0), (56.0, 50.0)):
        m = _leg_seen_to_x0()
        a = m.add([_lone(x, 3.0) for x in xs], past_end=ENDED)
        assert a["held"] == 2 and _end_x(m) == pytest.approx(0.0)
    for xs in ((6.0, 13.0), (13.0, 6.0)):  # the end this picture finds, not one its lines move
        m = _leg_seen_to_x0()
        a = m.add([_lone(x, 3.0) for x in xs], past_end=ENDED)
        assert a["held"] == 1 and _end_x(m) == pytest.approx(6.0)


def test_an_ambient_line_past_the_end_is_held_too():
    # the ambient image's line along the leg's line, reaching 60 mm past the end (a mark)
    m = _leg_seen_to_x0()
    ambient = LineObs(np.array([1.0, 0.0]), np.array([[20.0, 0.5], [60.0, 0.5]]), 3.0, ambient=True)
    assert m.add([ambient], past_end=ENDED)["held"] == 1
    assert _end_x(m) == pytest.approx(0.0)


def test_without_the_judgement_lines_are_added_at_once_and_what_was_held_is_dropped():
    m = _leg_seen_to_x0()
    assert m.add([_lone(6.0, 3.0)], past_end=ENDED)["held"] == 0  # within the margin: the leg's own end
    m2 = _leg_seen_to_x0()
    m2.add([_lone(50.0, 3.0)], past_end=ENDED)
    a = m2.add([_lone(60.0, 3.04)])  # the tracker no longer judges the leg ended
    assert a["held"] == 0 and m2.held == []
    assert _end_x(m2) == pytest.approx(60.0)
    assert m2.current is not None and 3.0 not in m2.current.seen_at  # dropped, not added late


def test_a_turn_onto_the_next_leg_and_a_fresh_start_drop_what_was_held():
    m = _leg_seen_to_x0()
    m.add([_lone(50.0, 3.0)], past_end=ENDED)
    m.advance(np.array([0.0, 0.0]), np.array([0.0, 1.0]))
    assert m.held == []
    # the new leg up +y from the corner, seen to end there: a crossing 50 mm up it is held ...
    m.add([LineObs(None, np.array([[1.0, 50.0]]), 3.1)], past_end=ENDED)
    assert len(m.held) == 1
    # ... and dropped when the map starts afresh
    m.start(LineObs(np.array([1.0, 0.0]), np.array([[0.0, 0.0]]), 4.0), np.array([1.0, 0.0]))
    assert m.held == []


def test_two_dropouts_pictures_apart_or_off_each_others_line_are_not_the_seam_run_on():
    # 5 pictures apart (the held one expired after 3), then 1 picture apart but 4 mm apart across
    m = _leg_seen_to_x0()
    m.add([_lone(20.0, 3.0)], past_end=ENDED)
    m.add([_lone(45.0, 3.2)], past_end=ENDED)
    assert _end_x(m) == pytest.approx(0.0)
    m2 = _leg_seen_to_x0()
    m2.add([_lone(20.0, 3.0)], past_end=ENDED)
    m2.add([LineObs(None, np.array([[26.0, 5.0]]), 3.04)], past_end=ENDED)
    assert _end_x(m2) == pytest.approx(0.0)


def test_stripe_a_then_b_at_full_speed_is_the_seam_run_on():
    # one picture's travel at 150 mm/s (6 mm) plus the stripes' 5 mm, a little scatter on top
    m = _leg_seen_to_x0()
    m.add([_lone(20.0, 3.0)], past_end=ENDED)
    m.add([_lone(31.3, 3.04)], past_end=ENDED)
    assert _end_x(m) == pytest.approx(31.3)


def test_ambient_lines_neither_confirm_nor_are_confirmed_but_are_mapped_once_the_seam_runs_past():
    ambient = LineObs(np.array([1.0, 0.0]), np.array([[12.0, 0.5], [24.0, 0.5]]), 3.0, ambient=True)
    m = _leg_seen_to_x0()
    m.add([ambient], past_end=ENDED)
    m.add([_lone(27.0, 3.04)], past_end=ENDED)  # 3 mm past the traced stretch's end: no confirmation
    assert _end_x(m) == pytest.approx(0.0)
    m.add([_lone(33.0, 3.08)], past_end=ENDED)  # the stripes' crossings run on: both mapped, the trace too
    assert _end_x(m) == pytest.approx(33.0)
    assert m.held == []
    assert m.current is not None and 3.0 in m.current.seen_at


def test_where_the_ambient_image_saw_a_held_line_stop_is_kept():
    m = _leg_seen_to_x0()
    stop = np.array([12.0, 0.0])
    m.add(
        [LineObs(np.array([1.0, 0.0]), np.array([[-10.0, 0.0], [12.0, 0.0]]), 3.0, ambient=True, end=stop)],
        past_end=ENDED,
    )
    assert m.held and m.current is not None and m.current.end_seen_near(np.array([0.0, 0.0]), 15.0)


def test_a_line_through_both_stripes_past_the_end_shows_the_seam_by_itself():
    # randomized seed 7: the seam seen again past the end, crossing both stripes at its angle; a lone
    # crossing held a picture before on its way is mapped with it
    m = _leg_seen_to_x0()
    m.add([_lone(20.0, 3.0)], past_end=ENDED)
    both = LineObs(np.array([1.0, 0.0]), np.array([[40.0, 0.3], [45.0, 0.3]]), 3.04)
    a = m.add([both], past_end=ENDED)
    assert a["held"] == 0 and a["on_current"] == [both]
    assert _end_x(m) == pytest.approx(45.0)
    assert m.held == [] and m.current is not None and 3.0 in m.current.seen_at
