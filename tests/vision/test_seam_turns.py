"""Crossings where the seam turns or stops at the stripe withhold their gap."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from tests.vision.test_corners import corner_pose

from seamtrack.messages.measurement import Crossing, SeamLine
from seamtrack.vision import measure
from seamtrack.vision.crossings import CrossingQuality
from seamtrack.vision.lines import SHALLOW_NO_GAP
from seamtrack.vision.seam_turns import AT_A_TURN, meets_another_line


def _crossing(y: float, width: float = 1.0) -> Crossing:
    q = CrossingQuality(contrast=1.0, n_left=50, n_right=50, fit_rms_mm=0.01, score=1.0)
    return Crossing("a", 65.0, y, 0.0, width, 0.0, width, q, (500.0, 144.0))


def replace_x(c: Crossing, x: float) -> Crossing:
    return replace(c, x_mm=x)


def _line(point, theta_deg: float, crossings=()) -> SeamLine:
    return SeamLine(math.radians(theta_deg), 0.0, 0.0, point, tuple(crossings), "stripes", "stripes", 70.0)


def test_another_line_through_the_break_is_a_turn_and_one_beside_it_is_not():
    c = _crossing(0.0, width=1.0)
    # the other leg of a corner, its two crossings 5 mm apart, the first at the vertex
    # 0.8 mm along the stripe from the crossing: within the break's half length and 1.5 mm
    leg = _line((65.0, 0.8), 45.0, [_crossing(0.8), replace_x(_crossing(5.8), 70.0)])
    assert meets_another_line(c, [leg])
    # a second seam crossing the same stripe 4 mm away is its own crossing
    far = _line((65.0, 4.0), 45.0, [_crossing(4.0), replace_x(_crossing(9.0), 70.0)])
    assert not meets_another_line(c, [far])


def test_a_line_whose_course_only_extended_reaches_the_break_is_no_turn():
    c = _crossing(0.0)
    # seen from x = 75 to 80 mm ahead: its course would meet the crossing 10 mm back, but
    # the seen stretch and 3 mm past it do not come near
    ahead = _line((75.0, 10.0), 45.0, [replace_x(_crossing(10.0), 75.0), replace_x(_crossing(15.0), 80.0)])
    assert not meets_another_line(c, [ahead])


@pytest.mark.parametrize("k, seed", [(0, 0), (1, 1), (2, 2), (3, 0)])
def test_a_corner_whose_vertex_lies_on_a_stripe_reads_no_gap_there(head, render_frame, k, seed):
    # the vertex on stripe b, the incoming leg crossing stripe a 5 mm before it: b's break
    # holds the incoming leg's groove, the outgoing one's and the wedge between (0.1-0.4
    # mm off on the reference piece before this rule); a's is one groove's
    pose = corner_pose(k, 0.2 * seed, lateral_mm=0.5 * seed - 0.5, askew_deg=seed - 1.0)
    img, truth, _ = render_frame("paper-sawtooth", pose, "realistic", seed)
    m = measure(img, head)
    vertex = pose.inverse().apply(np.asarray(_corners()[k][1]))
    cs = [c for s in m.seams for c in s.crossings]
    at = [c for c in cs if abs(c.x_mm - vertex[0]) < 1.0 and abs(c.y_mm - vertex[1]) < 0.5 * c.width_along_mm + 1.5]
    assert len(at) == 1, "the pose should put one crossing at the vertex"
    assert at[0].gap_mm is None and at[0].gap_source == AT_A_TURN
    assert math.isfinite(at[0].flush_mm)  # the panels either side are still the seam's two
    before = [c for c in cs if abs(c.x_mm - (vertex[0] - 5.0)) < 1.0]
    assert before and all(c.gap_mm is not None for c in before)


@pytest.mark.parametrize("noise", ["realistic", "harsh", "randomized"])
def test_a_straight_seam_keeps_every_gap(head, render_frame, seam_pose, noise):
    # no turn on a straight leg, whatever the light: dim ambient, a lit groove floor, speckle
    kept = 0
    for seed in range(4):
        pose = seam_pose("straight", 200.0 + 37.0 * seed, askew_deg=8.0 * seed - 12.0, offset_mm=3.0 * seed - 4.0)
        img, truth, _ = render_frame("straight", pose, noise, seed)
        m = measure(img, head)
        for s in m.seams:
            for c in s.crossings:
                assert c.gap_source not in (AT_A_TURN, SHALLOW_NO_GAP)
                kept += c.gap_mm is not None
    assert kept >= 6  # four frames, two stripes each: most crossings read


def _corners():
    from seamtrack.sim.world_file import load_world

    return load_world("paper-sawtooth").seams[0].corners
