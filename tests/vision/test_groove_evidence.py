"""What makes breaks in the stripes a seam: a groove's evidence, not a coincidence.

A groove takes the laser's light off the panels' rows (wholly where its floor
is deep; onto rows below them where a sealant floor a few tenths of a mm down
is lit), is dark in the hangar's light all along its run, and runs on out of
the frame or turns at a corner. A speckle dropout or a marker line dims the
stripe and leaves it where it was; a marker line is a few tens of mm long.
The frames are rendered (speckle, lit floors) or carry a seeded ink line laid
over their irradiance (:func:`seamtrack.sim.clutter.clutter_frame`).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from seamtrack.geometry import Pose2
from seamtrack.messages.measurement import CrossingQuality, SeamLine
from seamtrack.sim.clutter import Mark, clutter_frame
from seamtrack.sim.noise import PROFILES
from seamtrack.sim.render import Renderer
from seamtrack.sim.world_file import load_world
from seamtrack.vision import measure
from seamtrack.vision.break_light import BreakLight
from seamtrack.vision.crossings import StripeCrossing
from seamtrack.vision.gate import gate_crossing
from seamtrack.vision.lines import is_fragment, shows_a_groove, stops_at_both_ends

# 10-bit camera, the paint's albedo as the benchmark takes it: ambient DN = ambient x 0.55 x 1023
_DN = 0.55 * 1023


def _mm_per_px(head) -> float:
    return float(head.T_base_cam.t[2]) / head.camera.fx


def test_speckle_dropouts_on_the_stripes_alone_pair_into_no_line(head):
    # no ambient light and contrasty speckle (0.9: near fully developed) on seamless
    # skin: each stripe has a few dropouts, and any two on the two stripes make a line
    # the pairing accepts (the stripes are 5 mm apart, the line may lean to 6 deg of
    # them). None is as dark as a groove makes a break, so none pairs into a line.
    prof = replace(PROFILES["realistic"], ambient=0.0, speckle=0.9)
    rng = np.random.default_rng(5)
    pairs = []
    for s in range(12):
        pose = Pose2(float(rng.uniform(-300, 1300)), float(rng.uniform(-60, 60)), float(rng.uniform(-math.pi, math.pi)))
        m = measure(Renderer(load_world("plain"), head, prof, seed=100 + s).render(pose), head)
        pairs += [(s, line.theta_source) for line in m.seams if len(line.crossings) >= 2]
    assert pairs == []


def _stripe_crossing(stripe: str, x: float, contrast: float, light: BreakLight | None = None) -> StripeCrossing:
    p = np.array([x, 10.0, 0.0])
    q = CrossingQuality(contrast, 40, 40, 0.02, 0.8)
    return StripeCrossing(
        stripe, p + [0, 0.4, 0], p - [0, 0.4, 0], p, np.array([500.0, 128.0]), 0.1, 0.0, q, 0.05, 0.02, light=light
    )


def _line(cs, source: str, ends=(None, None)) -> SeamLine:
    theta = None if source == "none" else math.pi / 2
    return SeamLine(theta, 10.0, 10.0, (65.0, 10.0), (), source, "stripes", 67.5, None, ends)


@pytest.mark.parametrize(
    "contrasts, lights, source, fragment",
    [
        # two dim breaks the stripes alone pair (a dropout keeps a tenth or more): no crossing
        ((0.7, 0.8), (None, None), "stripes", True),
        # one of them as dark as only a groove makes it (its light gone): a seam
        ((0.97, 0.75), (None, None), "stripes", False),
        # both holding light 0.3-0.5 mm below the panels: a lit sealant floor, a seam
        ((0.8, 0.85), (BreakLight(0.2, 0.45, 3), BreakLight(0.15, 0.3, 3)), "stripes", False),
        # light at the panels' height in one (the stripe going on through a mark): no crossing
        ((0.8, 0.85), (BreakLight(0.2, 0.45, 3), BreakLight(0.3, 0.02, 3)), "stripes", True),
        # a dim lone break: no crossing, as before
        ((0.8,), (None,), "none", True),
        # a pair whose own dark line the ambient image traced is judged there, not here
        ((0.7, 0.8), (None, None), "ambient", False),
    ],
)
def test_a_line_counts_only_with_a_grooves_evidence(contrasts, lights, source, fragment):
    cs = [_stripe_crossing(n, x, c, lt) for n, x, c, lt in zip("ab", (60.0, 65.0), contrasts, lights, strict=False)]
    assert is_fragment(_line(cs, source), cs) is fragment


@pytest.mark.parametrize("seed", range(8))
def test_a_sealed_groove_with_a_lit_floor_is_not_refused_for_its_light(head, seam_pose, seed):
    # a sealant floor 0.3 mm down returning a quarter of the paint's light, 50 DN of
    # hangar light: the floor's laser light lands ~1 row off the stripe's (3.5 rows per
    # mm of depth), on the rows the gate read the break's darkness on, brighter than
    # the paint. Beside the stripe the groove is dark in the hangar's light, and the
    # light in the break lies below the panels: the gate lets it pass.
    prof = replace(PROFILES["realistic"], floor_reflectance=0.25, groove_depth_mm=0.3, ambient=50.0 / _DN)
    r = Renderer(load_world("straight"), head, prof, seed=200 + seed)
    pose = seam_pose("straight", 300.0 + 40.0 * seed, 8.0 * (seed % 3) - 8.0, 12.0 * (seed % 5) - 24.0)
    m = measure(r.render(pose), head)
    assert not [why for _, why in m.refused if "not dark" in why]


def test_a_break_bright_beside_the_stripe_too_is_refused_even_with_light_below(head, render_frame, seam_pose):
    # the gap painted over, beside the stripe as well as on its rows: no groove there,
    # whatever light the break is said to hold below the panels
    img, truth, _ = render_frame("straight", seam_pose("straight", 700.0, 10.0, 6.0), "realistic", 5)
    m = measure(img, head)
    assert m.case == truth.case == "single"
    line = m.seams[0]
    c = line.crossings[0]
    flat = img.copy()
    u, v = int(round(c.pixel[0])), int(round(c.pixel[1]))
    paint = int(img[v + 8, u - 40 : u + 40].mean())
    flat[v - 12 : v + 13, u - 14 : u + 15] = paint
    assert gate_crossing(c, img, head, theta=line.theta, lit_floor=True) == ""
    assert "not dark" in gate_crossing(c, flat, head, theta=line.theta, lit_floor=True)


def _line_across(head, y_mm: float, angle_deg: float, length_mm: float):
    """Image end points of a straight mark across both stripes at lateral ``y_mm``,
    ``angle_deg`` from the stripes' direction, ``length_mm`` long (on the skin)."""
    x_mid = float(np.mean([las.x_mm for las in head.lasers]))
    a = math.radians(angle_deg)
    d = np.array([math.sin(a), -math.cos(a)])
    p = np.array([x_mid, y_mm])
    px = head.project_base(np.column_stack([np.array([p - 0.5 * length_mm * d, p + 0.5 * length_mm * d]), np.zeros(2)]))
    return (float(px[0, 0]), float(px[0, 1])), (float(px[1, 0]), float(px[1, 1]))


@pytest.mark.parametrize("seed", range(1, 9))
def test_an_ink_line_that_stops_in_view_at_both_ends_is_no_seam(head, seed):
    # a 22 mm marker line (0.5 mm wide, keeping a quarter of the light) across both
    # stripes under bright hangar light (250 DN) and a dimmer laser: on the stripe's
    # rows the ink leaves the laser's light too faint for the gate to call the break
    # bright, and the ambient image traces the ink through both breaks. It stops in
    # view at both ends (the frame is ~37 mm along the robot); a seam's leg runs on
    # out of it or turns at a corner. Read on the stripes' evidence alone, its breaks
    # are dimmed, not emptied: no line.
    prof = replace(PROFILES["realistic"], ambient=250.0 / _DN, laser=1.0, speckle=0.5)
    r = Renderer(load_world("plain"), head, prof, seed=seed)
    pose = Pose2(300.0 + 40.0 * seed, 150.0, 0.2 * seed)
    p0, p1 = _line_across(head, -30.0 + 8.0 * seed, 60.0 + 8.0 * seed, 22.0)
    img = clutter_frame(r, pose, [Mark("ink", p0, p1, 0.5 / _mm_per_px(head), -0.75)])
    m = measure(img, head)
    assert m.case == "none" and not [s for s in m.seams if s.crossings]


def test_a_line_is_seen_to_stop_at_both_ends_only_where_its_dark_line_shows_both():
    ends = ((60.0, 20.0), (70.0, 0.0))
    assert stops_at_both_ends(_line([], "ambient", ends))
    assert not stops_at_both_ends(_line([], "ambient", (None, ends[1])))
    assert not stops_at_both_ends(_line([], "stripes", ends))


def test_breaks_emptied_of_the_stripes_light_show_a_groove_whatever_the_trace():
    # clutter across a seam can cut its dark line short at both ends; breaks as dark as
    # only a groove makes them keep the line
    dark = [_stripe_crossing(n, x, 0.98) for n, x in zip("ab", (60.0, 65.0), strict=True)]
    dim = [_stripe_crossing(n, x, 0.8) for n, x in zip("ab", (60.0, 65.0), strict=True)]
    assert shows_a_groove(dark) and not shows_a_groove(dim)


def _break(y_left: float, y_right: float) -> StripeCrossing:
    q = CrossingQuality(0.99, 40, 40, 0.02, 0.8)
    el, er = np.array([65.0, y_left, 0.0]), np.array([65.0, y_right, 0.0])
    return StripeCrossing("a", el, er, 0.5 * (el + er), np.array([500.0, 128.0]), 0.1, 0.0, q, 0.05, 0.02)


def test_one_break_read_from_both_halves_of_a_split_hole_is_one_crossing():
    # a lit speck in a 0.8 mm gap splits the stripe's hole in two; both halves read the
    # same edges (within the edges' scatter): one crossing, the wider reading kept.
    # Two gaps are a panel apart: their breaks do not overlap and both are kept.
    from seamtrack.vision.crossings import _one_per_break

    same = [_break(10.40, 9.60), _break(10.38, 9.55)]
    assert _one_per_break(same) == [same[1]]
    apart = [_break(10.4, 9.6), _break(-5.0, -5.8)]
    assert _one_per_break(apart) == apart


def _mark_from(head, x_mm: float, y_mm: float, angle_deg: float, length_mm: float):
    """Image end points of a straight mark from (x_mm, y_mm) on the skin, forward
    (+x) at ``angle_deg`` from the stripes' direction, ``length_mm`` long."""
    a = math.radians(angle_deg)
    d = np.array([math.sin(a), -math.cos(a)])
    p = np.array([x_mm, y_mm])
    px = head.project_base(np.column_stack([np.array([p, p + length_mm * d]), np.zeros(2)]))
    return (float(px[0, 0]), float(px[0, 1])), (float(px[1, 0]), float(px[1, 1]))


@pytest.mark.parametrize("angle_deg", [70.0, 75.0, 80.0, 85.0, 90.0])
def test_an_ink_line_that_stops_at_a_stripe_it_leaves_unbroken_is_no_seam(head, angle_deg):
    # a marker line (0.5 mm wide, keeping 15 % of the light: the stripe's break it makes
    # is dimmed, not emptied) drawn from 1.5 mm ahead of the rear stripe, across the
    # forward one and out of view ahead, 70-90 deg to the stripes (more obliquely, the
    # light its break keeps reads at the panel's height: "a mark", the older rule). Its
    # dark line runs up to the rear stripe and leaves it lit and unbroken, and no dark
    # line leaves there. A seam reaching a stripe breaks it, runs on under it or turns
    # at a corner: no line, refused as a mark that stops at a stripe
    from seamtrack.vision.measure import _UNBROKEN_WHY

    k = int(angle_deg // 5) - 10
    prof = replace(PROFILES["realistic"], ambient=200.0 / _DN, speckle=0.5)
    r = Renderer(load_world("plain"), head, prof, seed=k)
    pose = Pose2(300.0 + 40.0 * k, 150.0, 0.2 * k)
    rear = min(las.x_mm for las in head.lasers)
    p0, p1 = _mark_from(head, rear + 1.5, -24.0 + 6.0 * k, angle_deg, 30.0)
    img = clutter_frame(r, pose, [Mark("ink", p0, p1, 0.5 / _mm_per_px(head), -0.85)])
    m = measure(img, head)
    assert m.case == "none" and not [s for s in m.seams if s.crossings]
    assert [why for _, why in m.refused] == [_UNBROKEN_WHY]


def _traced(p0, p1) -> SeamLine:
    """A line the ambient image traced from ``p0`` to ``p1`` (skin x, y, mm)."""
    from seamtrack.vision.ambient_trace import AmbientLine

    a, b = np.asarray(p0, float), np.asarray(p1, float)
    d = (b - a) / np.hypot(*(b - a))
    amb = AmbientLine(
        point=0.5 * (a + b),
        direction=d,
        points=np.array([a, b]),
        rms_mm=0.01,
        length_mm=float(np.hypot(*(b - a))),
        contrast=0.8,
        width_mm=1.0,
    )
    theta = math.atan2(float(d[0]), float(d[1]))
    return SeamLine(theta, 0.0, 0.0, tuple(0.5 * (a + b)), (), "ambient", "ambient", 70.0, amb)


def test_a_lines_end_near_another_lines_end_is_a_corner_not_near_its_middle():
    # two legs of a corner each stop near the vertex (their traces a few mm short of it,
    # a stripe's rows hiding it); a mark beside a seam stops next to its middle
    from seamtrack.vision.lines import ends_at_a_line

    leg = _traced((50.0, -30.0), (67.5, -2.0))
    other = _traced((72.0, 2.0), (95.0, 40.0))  # the other leg, its end 6 mm from this one's
    seam = _traced((40.0, -8.0), (100.0, -8.0))  # a seam running past 6 mm to the side
    end = np.array([67.5, -2.0])
    assert ends_at_a_line(end, leg, [leg, other])
    assert not ends_at_a_line(end, leg, [leg, seam])
    assert not ends_at_a_line(end, leg, [leg])  # the line itself is no other line
