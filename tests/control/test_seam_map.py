"""The seam map on constructed observations (odom frame, mm)."""

import numpy as np
import pytest

from seamtrack.control.seam_map import LineObs, SeamMap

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
    ahead = replace(straight_line(math.radians(30.0), -20.0), crossings=(), theta_source="ambient",
                    offset_source="ambient")
    obs = observations_of(measurement(crossed, ahead), Pose2(100.0, 0.0, math.pi / 2), t_s=0.5)
    assert [o.ambient for o in obs] == [False, True]
    assert obs[0].weight == pytest.approx(1.6) and obs[1].weight == 0.0
    assert all(o.t_s == 0.5 for o in obs)
    # placed in the odom frame through the pose: the stripes' crossings 65-70 mm ahead of O (along +y),
    # 1 mm to its left (-x)
    assert obs[0].points[:, 1] == pytest.approx([65.0, 70.0])
    assert obs[0].points[:, 0] == pytest.approx([99.0, 99.0])
