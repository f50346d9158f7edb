"""Which way the robot travels each seam line of a picture: the sign a flush is stored with.

The vision gives flush as the robot sees it, its right panel minus its left
(DESIGN.md section 2), and a line's direction pointing forward (x >= 0). A
leg the robot will travel, or has travelled, the other way (the next leg of
an acute corner, seen by the stripes running back towards the robot; the
last one, seen behind after the turn) then has the panels' sides swapped: its
flush read that way has the wrong sign. A seam's flush is stored relative to
its own direction of travel (right of travel minus left), so it does not flip
over the few centimetres where the stripes cross the other leg of a corner.

The direction of travel comes first from the tracker's own map, where the
controller keeps one: the directions of travel of the legs it knows near the
stripes (``Decision.travel_headings``: the leg followed, the next one at a
corner located, the one just left), each line of the picture travelled the way
of the known leg it runs along (within 20°). Turning at a corner the stripes
cross both legs near the vertex, the leg left on either side of it, and only
the map knows which leg is which. Otherwise, and for a line no known leg runs
along, from the picture: the line followed (the one nearest the robot's
heading) is travelled forward; another line meets it at the corner X, and the
robot leaves X along the next leg (travel from X towards that line's
crossings) where the followed line's crossings lie before X, or came along the
last leg to X (travel from its crossings towards X) where they lie beyond it.
No truth either way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["travel_signs"]

# Lines within this angle of each other are one seam line (no corner between them).
_SAME_LINE_RAD = math.radians(20.0)


def _direction(line: Any) -> np.ndarray | None:
    if line.theta is None:
        return None
    return np.array([math.sin(line.theta), math.cos(line.theta)])


def _read_across(line: Any) -> np.ndarray | None:
    """The direction a line's flush and gap were read across: its own, or the map's for a
    lone crossing (``SeamLine.gap_theta``); None where neither is known."""
    d = _direction(line)
    if d is None and line.gap_theta is not None:
        d = np.array([math.sin(line.gap_theta), math.cos(line.gap_theta)])
    return d


def _crossing_centre(line: Any) -> np.ndarray | None:
    if not line.crossings:
        return None
    centre: np.ndarray = np.array([[c.x_mm, c.y_mm] for c in line.crossings], float).mean(axis=0)
    return centre


def travel_signs(measurement: Any, travel_headings: Sequence[float] = ()) -> list[int]:
    """Per seam line of ``measurement``: +1 where the robot travels it forward (its flush
    as the vision reads it is right-of-travel minus left), -1 where it travels it the
    other way (the flush's sign is to be turned). ``travel_headings``: the directions of
    travel (rad, the picture's base frame) of the legs the tracker's map knows near the
    stripes; a line running along one of them (within 20°) is travelled its way, the
    others as the picture's geometry says (module notes)."""
    out = _from_the_picture(measurement)
    known = [np.array([math.cos(h), math.sin(h)]) for h in travel_headings]
    if not known:
        return out
    for k, line in enumerate(measurement.seams):
        d = _read_across(line)
        if d is None or not line.crossings:
            continue
        t = max(known, key=lambda t: abs(float(t @ d)))
        if abs(float(t @ d)) >= math.cos(_SAME_LINE_RAD):
            out[k] = 1 if float(t @ d) >= 0 else -1
    return out


def _from_the_picture(measurement: Any) -> list[int]:
    """:func:`travel_signs` from the picture's own geometry (the module notes' second way)."""
    seams = measurement.seams
    out = [1] * len(seams)
    crossed = [k for k, s in enumerate(seams) if s.crossings and s.theta is not None]
    if len(crossed) < 2:
        return out
    # the followed line: nearest the robot's heading (theta nearest 90 deg)
    f = min(crossed, key=lambda k: abs(seams[k].theta - math.pi / 2))
    df, pf = _direction(seams[f]), _crossing_centre(seams[f])
    if df is None or pf is None:
        return out
    for k in crossed:
        if k == f:
            continue
        dl, pl = _direction(seams[k]), _crossing_centre(seams[k])
        if dl is None or pl is None:
            continue
        cross = df[0] * dl[1] - df[1] * dl[0]
        if abs(cross) < math.sin(_SAME_LINE_RAD):
            continue
        # X = pf + a df = pl + b dl
        a = ((pl[0] - pf[0]) * dl[1] - (pl[1] - pf[1]) * dl[0]) / cross
        x = pf + a * df
        away = pl - x  # from the corner towards the other line's crossings
        if float(np.hypot(*away)) < 1e-6:
            continue
        travel = away if a > 0 else -away  # X ahead of the followed line's crossings: the next leg
        # the vision's direction points forward: travelled against it, the sides are swapped
        out[k] = 1 if float(travel @ dl) >= 0 else -1
    return out
