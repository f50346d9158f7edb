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
from seamtrack.vision.seam_turns import AT_A_TURN, DISAGREE, meets_another_line, without_gaps_at_turns


def _crossing(y: float, width: float = 1.0) -> Crossing:
    q = CrossingQuality(contrast=1.0, n_left=50, n_right=50, fit_rms_mm=0.01, score=1.0)
    return Crossing("a", 65.0, y, 0.0, width, 0.0, width, q, (500.0, 144.0))


def replace_x(c: Crossing, x: float) -> Crossing:
    return replace(c, x_mm=x)


def _line(point, theta_deg: float, crossings=()) -> SeamLine:
    return SeamLine(math.radians(theta_deg), 0.0, 0.0, point, tuple(crossings), "stripes", "stripes", 70.0)


def test_another_line_through_the_break_is_a_turn_and_one_beside_it_is_not():
    c = _crossing(0.0, width=1.0)
    own = _line((65.0, 0.0), 90.0, [c])  # the seam across the stripes
    # the other leg of a corner, its two crossings 5 mm apart, the first 0.8 mm along the
    # stripe from the crossing's centre: inside its break (0.5 mm either side) and 1.5 mm
    leg = _line((65.0, 0.8), 45.0, [_crossing(0.8), replace_x(_crossing(5.8), 70.0)])
    assert meets_another_line(c, own, [leg])
    # a second seam crossing the same stripe 3 mm away is its own crossing
    far = _line((65.0, 3.0), 45.0, [_crossing(3.0), replace_x(_crossing(8.0), 70.0)])
    assert not meets_another_line(c, own, [far])


def test_a_line_whose_course_only_extended_reaches_the_break_is_no_turn():
    c = _crossing(0.0)
    own = _line((65.0, 0.0), 90.0, [c])
    # seen from x = 75 to 80 mm ahead: its course would meet the crossing 10 mm back, but
    # the seen stretch and 3 mm past it do not come near
    ahead = _line((75.0, 10.0), 45.0, [replace_x(_crossing(10.0), 75.0), replace_x(_crossing(15.0), 80.0)])
    assert not meets_another_line(c, own, [ahead])


def test_the_same_seam_seen_twice_is_no_turn():
    # a false break's line that traced the seam's own dark line runs along it, through
    # the real crossing's break: the same seam, not another leg
    c = _crossing(0.0)
    own = _line((65.0, 0.0), 90.0, [c])
    twin = _line((65.0, 0.1), 92.0, [_crossing(0.1), replace_x(_crossing(0.3), 70.0)])
    assert not meets_another_line(c, own, [twin])


def test_the_break_is_a_stretch_of_stripe_not_a_circle_about_its_centre():
    # a long break (a shallow crossing, 8 mm along the stripe): another line 3 mm off the
    # stripe beside the break's middle (along the stripes, a leg ahead) is not in it,
    # though within half its length of the centre; one meeting the stripe 0.5 mm past
    # the break's end is
    c = _crossing(0.0, width=8.0)
    own = _line((65.0, 0.0), 10.0, [c])
    beside = _line((68.0, 0.0), 0.0, [replace_x(_crossing(-2.0), 68.0), replace_x(_crossing(2.0), 68.0)])
    assert not meets_another_line(c, own, [beside])
    past = _line((65.0, 4.5), 60.0, [_crossing(4.5), replace_x(_crossing(7.4), 70.0)])
    assert meets_another_line(c, own, [past])


@pytest.mark.parametrize("k, seed", [(0, 0), (1, 1), (2, 2), (3, 0)])
def test_a_corner_whose_vertex_lies_on_a_stripe_reads_no_gap_there(head, render_frame, k, seed):
    # the vertex on stripe b, the incoming leg crossing stripe a 5 mm before it: b's break
    # holds the incoming leg's groove, the outgoing one's and the wedge between (0.1-0.4
    # mm off on the reference piece before this rule); a's is one groove's
    pose = corner_pose(k, 0.2 * seed, lateral_mm=0.5 * seed - 0.5, askew_deg=seed - 1.0)
    img, truth, _ = render_frame("paper-sawtooth", pose, "realistic", seed)
    m = measure(img, head, edge_break="R0.1")  # the reference piece's declared break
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


def _ambient_scene(head, *, far_side: str, contrast: float = 0.8):
    """A synthetic ambient image (float32) with paint at 100 DN, the two stripes' rows
    lit, and a groove 1 mm wide (dark by ``contrast``) crossing stripe a at y = 0 along
    the robot's x; on the far side of stripe a (towards stripe b) the groove is
    ``"groove"``, ``"paint"`` (it stopped at the stripe) or ``"floor light"`` (laser light
    on its floor, brighter than the paint). Returns the image, the line and the crossing."""
    from seamtrack.vision.ambient_trace import AmbientLine

    p0 = head.project_base(np.array([65.0, 0.0, 0.0]))
    p1 = head.project_base(np.array([66.0, 0.0, 0.0]))
    d = (p1 - p0) / np.hypot(*(p1 - p0))
    mm_per_px = 1.0 / float(np.hypot(*(p1 - p0)))
    rows = [float(head.project_base(np.array([x, 0.0, 0.0]))[1]) for x in (65.0, 70.0)]
    h, w = head.camera.height, head.camera.width
    vv, uu = np.mgrid[0:h, 0:w].astype(np.float32)
    img = np.full((h, w), 100.0, np.float32)
    along = (uu - p0[0]) * d[0] + (vv - p0[1]) * d[1]
    across = np.abs(-(uu - p0[0]) * d[1] + (vv - p0[1]) * d[0])
    groove = across <= 0.5 / mm_per_px
    towards_b = along * np.sign(rows[1] - rows[0]) * np.sign(d[1]) > 0
    img[groove] = 100.0 * (1.0 - contrast)
    if far_side == "paint":
        img[groove & towards_b] = 100.0
    elif far_side == "floor light":
        img[groove & towards_b] = 180.0
    for r in rows:
        img[int(round(r)) - 3 : int(round(r)) + 4, :] = 800.0
    amb = AmbientLine(
        point=np.array([65.0, 0.0]),
        direction=np.array([1.0, 0.0]),
        points=np.array([[60.0, 0.0], [75.0, 0.0]]),
        rms_mm=0.01,
        length_mm=15.0,
        contrast=contrast,
        width_mm=1.0,
    )
    c = _crossing(0.0)
    c = replace(c, pixel=(float(p0[0]), float(p0[1])))
    line = SeamLine(math.radians(90.0), 0.0, 0.0, (65.0, 0.0), (c,), "ambient", "stripes", 70.0, amb)
    return img, rows, line, c


@pytest.mark.parametrize(
    "far_side, contrast, stops",
    [
        ("groove", 0.8, False),  # the seam runs on past the stripe: a crossing mid-leg
        ("paint", 0.8, True),  # it stops at the stripe: a vertex or the seam's end
        ("floor light", 0.8, False),  # laser light on its floor is groove, not paint
        ("paint", 0.2, False),  # a line this faint cannot be seen to stop
    ],
)
def test_the_dark_line_is_seen_to_stop_at_the_stripe_only_where_paint_follows(head, far_side, contrast, stops):
    from seamtrack.vision.seam_turns import stops_at_the_stripe

    img, rows, line, c = _ambient_scene(head, far_side=far_side, contrast=contrast)
    assert stops_at_the_stripe(img, head, rows, line, c) is stops


def _stripes_line(gap_a: float, gap_b: float, edge_u: float) -> SeamLine:
    q = CrossingQuality(contrast=1.0, n_left=50, n_right=50, fit_rms_mm=0.01, score=1.0, edge_u_mm=(edge_u, edge_u))
    a = Crossing("a", 65.0, 0.0, 0.0, gap_a, 0.0, gap_a, q, (500.0, 144.0))
    b = Crossing("b", 70.0, 0.0, 0.0, gap_b, 0.0, gap_b, q, (500.0, 110.0))
    return SeamLine(math.radians(90.0), 0.0, 0.0, (67.5, 0.0), (a, b), "stripes", "stripes", 70.0)


def test_a_stripes_only_lines_gaps_that_disagree_beyond_their_edges_are_both_withheld(head):
    # edges good to 0.03 mm each: two readings of one gap differ by sqrt(2 * 2) * 0.03 =
    # 0.06 mm (1 sigma) at most a few times in a thousand by more than 3 sigma plus the
    # seam's own change over 5 mm (0.025): 0.08 mm apart agree, 0.5 mm apart do not
    # (a vertex in one break, or a dropout's break paired with a groove's)
    agree = _stripes_line(1.00, 1.08, 0.03)
    assert without_gaps_at_turns(None, head, [], [agree])[0] == agree
    (out,) = without_gaps_at_turns(None, head, [], [_stripes_line(1.00, 1.50, 0.03)])
    assert all(c.gap_mm is None and c.gap_source == DISAGREE for c in out.crossings)
    assert all(math.isfinite(c.flush_mm) for c in out.crossings)
    # a line whose direction the ambient image gave is not judged so: its gaps rest on
    # the dark line too (vision.lines._combined_gap's own disagreement rule)
    traced = replace(_stripes_line(1.00, 1.50, 0.03), theta_source="ambient")
    assert without_gaps_at_turns(None, head, [], [traced])[0] == traced


def test_a_line_almost_along_the_stripe_is_not_judged_and_does_not_fail(head):
    # at 5 degrees to the stripe the line clears the stripe's rows only ~70 px along it,
    # beyond the look's reach: nothing to sample (an empty sample once made cv2.remap
    # raise, ending a randomized run with a fault)
    from seamtrack.vision.seam_turns import stops_at_the_stripe

    img, rows, line, c = _ambient_scene(head, far_side="paint")
    shallow = replace(line, theta=math.radians(5.0))
    assert stops_at_the_stripe(img, head, rows, shallow, c) is False
