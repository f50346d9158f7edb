"""Pairing two stripes' breaks into one seam line where no dark line confirms it."""

from __future__ import annotations

import math

import numpy as np

from seamtrack.vision.crossings import CrossingQuality, StripeCrossing
from seamtrack.vision.lines import _breaks_match, _paired

# The reference head's stripes lie 5 mm apart along the robot's x.
_X = {"a": 65.0, "b": 70.0}


def _break(stripe: str, y_mm: float, width_mm: float, edge_u_mm: float = 0.05) -> StripeCrossing:
    """A break on ``stripe`` centred at ``y_mm``, ``width_mm`` long along the stripe,
    each edge located to ``edge_u_mm``."""
    x = _X[stripe]
    left = np.array([x, y_mm + 0.5 * width_mm, 0.0])
    right = np.array([x, y_mm - 0.5 * width_mm, 0.0])
    q = CrossingQuality(1.0, 100, 100, 0.01, 0.5, edge_u_mm=(edge_u_mm, edge_u_mm))
    return StripeCrossing(stripe, left, right, 0.5 * (left + right), np.zeros(2), 0.0, 0.0, q)


def _pairs(a: list[StripeCrossing], b: list[StripeCrossing]) -> list[list[tuple[str, int]]]:
    groups, _ = _paired({"a": a, "b": b}, ["a", "b"], None)
    return [members for members, _ in groups]


def _along(theta_deg: float) -> float:
    """How far along the stripes (mm) a seam at ``theta_deg`` to them moves over their 5 mm."""
    return 5.0 / math.tan(math.radians(theta_deg))


def test_a_groove_crossed_at_a_shallow_angle_pairs():
    # a 1 mm gap at 25 deg to the stripes: each break 1 / sin 25 = 2.37 mm long
    w = 1.0 / math.sin(math.radians(25.0))
    a, b = _break("a", 0.0, w), _break("b", _along(25.0), w + 0.1)
    assert _breaks_match(a, b)
    assert _pairs([a], [b]) == [[("a", 0), ("b", 0)]]


def test_a_groove_and_a_dropout_at_the_pairs_angle_do_not():
    # the groove crossed square (a 1 mm break on each stripe) with its break on b lost, and
    # a speckle dropout 0.4 mm long lying 10.7 mm along b: the pair's 25 deg would need
    # breaks of 2.4 mm for the groove's gap, or a gap of 0.17 mm for the dropout's, and the
    # two breaks' lengths differ by 0.6 mm against edges located to 0.05 mm
    groove, dropout = _break("a", 0.0, 1.0), _break("b", _along(25.0), 0.4)
    assert not _breaks_match(groove, dropout)
    assert _pairs([groove], [dropout]) == []
    # ... while the groove's own break on b, square across, still pairs with it (the rule
    # takes nothing from a true pair: this passes with or without it)
    assert _pairs([groove], [dropout, _break("b", 0.1, 1.05)]) == [[("a", 0), ("b", 1)]]


def test_two_dropouts_too_short_for_a_gap_at_their_angle_do_not_pair():
    # equal lengths, but 0.3 mm at 25 deg is a gap of 0.13 mm: narrower than any groove
    a, b = _break("a", 0.0, 0.3), _break("b", _along(25.0), 0.3)
    assert not _breaks_match(a, b)
    # the same two breaks square across are a 0.3 mm gap, which they may be
    assert _breaks_match(a, _break("b", 0.0, 0.3))


def test_widths_weighed_by_their_edges_uncertainty():
    # 0.5 mm apart in length, square across: the widths' difference has a standard
    # uncertainty of 0.1 mm with edges to 0.05 mm (beyond 4 sigma and the gap's own change),
    # 0.2 mm with edges to 0.1 mm (stripes scattered by full speckle: within)
    assert not _breaks_match(_break("a", 0.0, 1.0), _break("b", 0.0, 1.5))
    assert _breaks_match(_break("a", 0.0, 1.0, 0.1), _break("b", 0.0, 1.5, 0.1))
    # edges of unknown scatter: the widths cannot be weighed, only the gap's least
    assert _breaks_match(_break("a", 0.0, 1.0, math.nan), _break("b", 0.0, 1.5, math.nan))


def test_just_before_a_corner_whose_next_leg_runs_along_the_stripes_the_vertex_pairs_with_it():
    # an 80 deg corner's vertex on stripe a (its break square across the leg come by, 1.3 mm), the
    # next leg crossing stripe b at 12 deg (a 1 mm gap over 4.8 mm of stripe), 23.5 mm along it: the
    # line through the two is the next leg's (the vertex lies on it). Flatter than 15 deg the pair is
    # judged by its breaks' lengths alone, not by their agreement
    w_next = 1.0 / math.sin(math.radians(12.0))
    vertex, nxt = _break("a", 0.0, 1.3), _break("b", -_along(12.0), w_next)
    assert _breaks_match(vertex, nxt)
    assert _pairs([vertex], [nxt]) == [[("a", 0), ("b", 0)]]
    # the same two lengths at 25 deg are no one groove
    assert not _breaks_match(vertex, _break("b", -_along(25.0), w_next))
