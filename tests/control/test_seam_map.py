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

