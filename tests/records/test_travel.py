"""Which way each line of a picture is travelled: from the tracker's map where it knows, else the picture."""

from __future__ import annotations

import math

from seamtrack.messages.examples import measurement, seam_line
from seamtrack.records.travel import travel_signs


def _line_through(x0: float, y0: float, heading_deg: float):
    """The line through (x0, y0) heading ``heading_deg`` (base frame), as stripes a (x 65) and
    b (x 70) cross it, its direction from the ambient image."""
    t = math.tan(math.radians(heading_deg))
    d = (math.cos(math.radians(heading_deg)), math.sin(math.radians(heading_deg)))
    theta = math.atan2(d[0], d[1]) if d[0] >= 0 else math.atan2(-d[0], -d[1])
    return seam_line([(s, x, y0 + (x - x0) * t) for s, x in (("a", 65.0), ("b", 70.0))], theta=theta)


# Turning left at a +80 deg corner with 53.5 deg to go (randomized seed 3, picture 428): the leg come
# by now runs at -26.5 deg in the robot's frame, the next leg at +53.5 deg, the vertex X at (63, 20),
# short of both stripes. The leg come by is the line nearest the robot's heading, and its crossings lie
# beyond X: by the picture alone the next leg is the one come by, travelled towards X
OLD = _line_through(63.0, 20.0, -26.5)
NEW = _line_through(63.0, 20.0, 53.5)


def test_turning_at_a_corner_the_picture_alone_takes_the_next_leg_for_the_last():
    assert travel_signs(measurement(OLD, NEW)) == [1, -1]  # the flush of the next leg flipped: wrong


def test_the_maps_legs_say_which_way_each_is_travelled():
    # the map: the leg followed (still the one come by, mid-turn) and the next one, from the corner
    assert travel_signs(measurement(OLD, NEW), [math.radians(-26.5), math.radians(53.5)]) == [1, 1]
    # an acute corner's next leg, seen ahead running back past the stripes (at 130 deg: its
    # direction as the vision gives it, forward-pointing, is against its travel), its corner
    # beyond the stripes: the picture alone says so too; the map says the same
    back = _line_through(90.0, 0.0, 130.0)
    ahead = _line_through(90.0, 0.0, 0.0)
    assert travel_signs(measurement(ahead, back)) == [1, -1]
    assert travel_signs(measurement(ahead, back), [0.0, math.radians(130.0)]) == [1, -1]
    # ... and where the map says the other way, the map is taken: it knows the seam's course
    assert travel_signs(measurement(ahead, back), [0.0, math.radians(-50.0)]) == [1, 1]


def test_a_line_along_no_leg_the_map_knows_is_judged_from_the_picture():
    # a line 46.5 and 80 deg off the known legs (a mark the map never took for a leg): the picture's sign
    mark = _line_through(63.0, 20.0, 53.5)
    by_picture = travel_signs(measurement(OLD, mark))
    assert travel_signs(measurement(OLD, mark), [math.radians(-26.5), math.radians(-80.0)])[1] == by_picture[1]
