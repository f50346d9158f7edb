"""A lone crossing's gap read across the direction the robot's map expects (SeamHint)."""

from __future__ import annotations

import math

import numpy as np

from seamtrack.messages import SeamHint
from seamtrack.vision import measure
from seamtrack.vision.calib import vision_geometry
from seamtrack.vision.lines import MAP_DIRECTION_GAP, NO_DIRECTION_NO_GAP
from seamtrack.vision.seam_turns import DISAGREE

EDGE = "R0.1"  # the built-in worlds' declared edge break


def _without_stripe(img: np.ndarray, head, name: str) -> np.ndarray:
    """The frame with stripe ``name`` put out over its whole band (its laser off): the
    other stripe's crossing of the seam then stands alone, with no direction of its own."""
    out = img.copy()
    band = next(b for b in vision_geometry(head, -2.5, 2.5).bands if b.laser.name == name)
    rows = band.row0[None, :] + np.arange(band.rows)[:, None]
    dark = np.median(img[rows.clip(0, img.shape[0] - 1)[:, :1], 0])  # a background level
    out[rows.clip(0, img.shape[0] - 1), band.columns[None, :]] = np.asarray(dark, dtype=img.dtype)
    return out


def _lone(m):
    (line,) = [s for s in m.seams if s.crossings]
    (c,) = line.crossings
    return line, c


def test_a_lone_crossing_reads_its_gap_across_the_maps_direction(head, render_frame, seam_pose):
    pose = seam_pose("straight", 300.0, 8.0, 0.0)
    img, truth, _ = render_frame("straight", pose)
    (ts,) = truth.seams
    lone_img = _without_stripe(img, head, "b")
    line, c = _lone(measure(lone_img, head, use_ambient=False, edge_break=EDGE))
    assert line.theta is None and c.gap_mm is None and c.gap_source == NO_DIRECTION_NO_GAP
    # the map's line through the seam's crossing of stripe a, at the seam's true direction
    hint = SeamHint((c.x_mm, c.y_mm + 0.3), ts.theta, math.radians(0.2))
    m = measure(lone_img, head, use_ambient=False, edge_break=EDGE, seam_hint=hint)
    line, c = _lone(m)
    assert c.gap_source == MAP_DIRECTION_GAP and c.gap_mm is not None
    assert line.theta is None  # no direction made up: the picture showed none
    assert line.gap_theta == hint.theta and m.seam_hint == hint
    (tc,) = [t for t in ts.crossings if t.stripe == "a"]
    # within its expanded uncertainty of the truth, as a line's own direction would read it
    assert c.gap_u is not None and abs(c.gap_mm - tc.gap_mm) <= c.gap_u.U_mm
    names = {comp.name for comp in c.gap_u.components}
    assert "map_direction" in names
    # the same crossing with both stripes' direction: the same edges, the same gap within
    # what the direction's difference (8 deg askew, the stripes' own a few tenths) moves it
    full = measure(img, head, use_ambient=False, edge_break=EDGE)
    (both,) = [s for s in full.seams if s.crossings]
    (ca,) = [x for x in both.crossings if x.stripe == "a"]
    assert ca.gap_mm is not None and abs(ca.gap_mm - c.gap_mm) < 0.02


def test_a_hint_elsewhere_reads_no_gap_and_changes_nothing_else(head, render_frame, seam_pose):
    pose = seam_pose("straight", 300.0, 8.0, 0.0)
    img, truth, _ = render_frame("straight", pose)
    lone_img = _without_stripe(img, head, "b")
    plain = measure(lone_img, head, use_ambient=False, edge_break=EDGE)
    _, c = _lone(plain)
    # the map expects the seam 3 mm to the side: this break is not its crossing
    off = SeamHint((c.x_mm, c.y_mm + 3.0), truth.seams[0].theta, math.radians(0.2))
    m = measure(lone_img, head, use_ambient=False, edge_break=EDGE, seam_hint=off)
    _, c2 = _lone(m)
    assert c2.gap_mm is None and c2.gap_source == NO_DIRECTION_NO_GAP
    assert m.case == plain.case and m.seams == plain.seams
    # and a frame whose lines have their own directions reads as it did without the hint
    full = measure(img, head, use_ambient=False, edge_break=EDGE)
    hinted = measure(img, head, use_ambient=False, edge_break=EDGE, seam_hint=off)
    assert hinted.seams == full.seams and hinted.case == full.case


def test_the_maps_direction_uncertainty_counts_where_the_seam_crosses_askew(head, render_frame, seam_pose):
    pose = seam_pose("straight", 300.0, 8.0, 0.0)
    img, truth, _ = render_frame("straight", pose)
    lone_img = _without_stripe(img, head, "b")
    _, c = _lone(measure(lone_img, head, use_ambient=False, edge_break=EDGE))
    th = truth.seams[0].theta

    def map_part(theta_u: float) -> float:
        m = measure(
            lone_img, head, use_ambient=False, edge_break=EDGE, seam_hint=SeamHint((c.x_mm, c.y_mm), th, theta_u)
        )
        _, ch = _lone(m)
        assert ch.gap_u is not None
        (comp,) = [x for x in ch.gap_u.components if x.name == "map_direction"]
        return comp.u_mm

    # the stated part is the gap's own change as the direction it is read across turns, times
    # that direction's uncertainty (about the break's length times cos(theta) per radian; the
    # edges' heights on the inclined sheet move them along x as well)
    u = math.radians(1.0)
    assert map_part(2 * u) > map_part(u) > 0

    def gap_at(theta: float) -> float:
        m = measure(lone_img, head, use_ambient=False, edge_break=EDGE, seam_hint=SeamHint((c.x_mm, c.y_mm), theta, u))
        _, ch = _lone(m)
        assert ch.gap_mm is not None
        return ch.gap_mm

    slope = (gap_at(th + 1e-3) - gap_at(th - 1e-3)) / 2e-3
    assert math.isclose(abs(slope) * u, map_part(u), rel_tol=0.02)


def test_at_a_corners_vertex_on_one_stripe_neither_lone_crossing_reads_a_gap(head, render_frame, seam_pose):
    # stripe b 0.2 mm short of the reference piece's 100 deg vertex, the stripes alone: its break holds
    # both legs' grooves and the wedge between them (2-3 mm long, against stripe a's 1 mm), the pairing
    # refuses the two, and both stand alone on the line the map expects (the leg followed). Read across
    # the map's direction, b's would be a gap of 2-3 mm with a U of a tenth of that
    pose = seam_pose("paper-sawtooth", 699.8, 0.0, 0.0, x_mm=70.0)
    img, truth, _ = render_frame("paper-sawtooth", pose, seed=1)
    (ts,) = truth.seams
    (ta,) = [t for t in ts.crossings if t.stripe == "a"]
    hint = SeamHint((65.0, ta.y_mm), ts.theta, math.radians(0.3))
    m = measure(img, head, use_ambient=False, edge_break=EDGE, seam_hint=hint)
    crossings = [x for line in m.seams for x in line.crossings]
    assert {x.stripe for x in crossings} == {"a", "b"}
    assert all(x.gap_mm is None and x.gap_source == DISAGREE for x in crossings)
    assert all(line.gap_theta is None for line in m.seams)


def test_a_stripes_only_lines_own_direction_counts_in_its_gaps_u(head, render_frame, seam_pose):
    # both stripes cross the seam, no ambient image: the line's direction rests on the two break
    # centres (SeamLine.theta_u), and each gap read across it carries that direction's part, Type A
    pose = seam_pose("straight", 300.0, 8.0, 0.0)
    img, _, _ = render_frame("straight", pose)
    m = measure(img, head, use_ambient=False, edge_break=EDGE)
    (line,) = [s for s in m.seams if s.crossings]
    assert line.theta_source == "stripes" and line.theta_u > 0
    for c in line.crossings:
        assert c.gap_u is not None
        (comp,) = [x for x in c.gap_u.components if x.name == "stripes_direction"]
        assert comp.kind == "A"
        assert math.isclose(comp.u_mm, c.quality.gap_per_rad_mm * line.theta_u, rel_tol=1e-12)
