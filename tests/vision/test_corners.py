"""Corners of the paper sawtooth: shallow crossings, ambient-only lines, line ends.

The poses put the robot on the leg into a corner (as a tracker holding the
seam would be: within a few mm and degrees of it), with stripe b a given
distance before the corner (negative: past it). Truth comes from the
simulator's world (the legs between its vertices); the vision never sees it.
"""

from __future__ import annotations

import json
import math
from functools import lru_cache

import numpy as np
import pytest

from seamtrack.geometry import Pose2
from seamtrack.vision import measure
from seamtrack.vision.lines import SHALLOW_NO_GAP

B_MM = 70.0


@lru_cache(maxsize=4)
def _world(name: str):
    from seamtrack.sim.world_file import load_world

    return load_world(name)


def corner_pose(k: int, d_mm: float, lateral_mm: float = 1.0, askew_deg: float = 1.0) -> Pose2:
    """Robot on the leg into corner k of paper-sawtooth, stripe b d_mm before it."""
    seam = _world("paper-sawtooth").seams[0]
    s_c, vertex, _ = seam.corners[k]
    t = seam.tangent_at(s_c - 5.0)
    yaw = math.atan2(t[1], t[0]) + math.radians(askew_deg)
    h = np.array([math.cos(yaw), math.sin(yaw)])
    left = np.array([-h[1], h[0]])
    o = np.asarray(vertex) - (B_MM + d_mm) * h - lateral_mm * left
    return Pose2(float(o[0]), float(o[1]), yaw)


def legs_in_base(k: int, pose: Pose2):
    """(incoming, outgoing) legs of corner k as base-frame segments (a, b) in travel order,
    the corner itself, and its turn angle."""
    seam = _world("paper-sawtooth").seams[0]
    cs = seam.corners
    inv = pose.inverse()
    prev_v, v, next_v = (np.asarray(cs[(k + i) % len(cs)][1]) for i in (-1, 0, 1))
    return (inv.apply(prev_v), inv.apply(v)), (inv.apply(v), inv.apply(next_v)), inv.apply(v), cs[k][2]


def undirected_error_deg(theta: float, seg) -> float:
    """Angle between a measured line (theta, DESIGN.md section 2) and a segment (deg)."""
    d = seg[1] - seg[0]
    t = math.atan2(abs(d[0]), d[1] if d[0] >= 0 else -d[1])
    return abs((math.degrees(theta - t) + 90.0) % 180.0 - 90.0)


def distance_to_line(p, seg) -> float:
    a, b = seg
    u = (b - a) / np.linalg.norm(b - a)
    r = np.asarray(p, float) - a
    return float(abs(r[0] * u[1] - r[1] * u[0]))


# --- 1. shallow crossings just past a 100° corner ----------------------------


def test_the_issue_example_past_a_100_degree_corner_is_a_single_seam(head, render_frame):
    pose = Pose2(221.48, 514.49, math.radians(-40.0))
    img, truth, _ = render_frame("paper-sawtooth", pose, "realistic", 0)
    m = measure(img, head)
    assert truth.case == m.case == "single"
    s = m.crossed_seams[0]
    assert {c.stripe for c in s.crossings} == {"a", "b"}
    # the ambient line covers ~40 mm: its direction is good to a few hundredths of a degree
    assert abs(s.theta_deg - truth.seams[0].theta_deg) < 0.5
    for c in s.crossings:
        t = next(t for t in truth.seams[0].crossings if t.stripe == c.stripe)
        assert c.y_mm == pytest.approx(t.y_mm, abs=0.5)


@pytest.mark.parametrize("k, d, seed", [(0, -6.0, 0), (0, -10.0, 1), (1, -6.0, 1), (1, -10.0, 0)])
def test_past_a_100_degree_corner_the_next_legs_crossings_are_found(head, render_frame, k, d, seed):
    pose = corner_pose(k, d, lateral_mm=1.5 - seed, askew_deg=seed - 0.5)
    img, truth, _ = render_frame("paper-sawtooth", pose, "realistic", seed)
    m = measure(img, head)
    shallow = [t for t in truth.seams if min(t.theta_deg, 180.0 - t.theta_deg) < 15.0]
    assert shallow, "the pose should put the stripes across the next leg"
    t = shallow[0]
    s = next(
        s
        for s in m.crossed_seams
        if any(abs(c.y_mm - tc.y_mm) < 1.0 for c in s.crossings for tc in t.crossings if c.stripe == tc.stripe)
    )
    assert len(s.crossings) == len(t.crossings)
    # the dark line is followed over tens of mm, gap centres good to a few hundredths of a mm: 1° is generous
    assert s.theta_source == "ambient" and abs(s.theta_deg - t.theta_deg) < 1.0
    # a shallow crossing's gap is the dark line's; where its stations do not reach the
    # crossing (near the corner's vertex) the gap is withheld, saying why, never read
    # from the stripe's smeared edges (bench_shallow_gap: -0.33 mm at 10 degrees)
    assert any(c.gap_mm is not None for c in s.crossings)
    for c in s.crossings:
        tc = next(tc for tc in t.crossings if tc.stripe == c.stripe)
        # the break is gap / sin(theta) ~ 6x longer than the gap: its edges' errors
        # (~0.02 mm at a normal crossing) grow with it, but the gap across the seam
        # is that length times sin(theta) again; the flush, though, is spread along
        # the rounded edges over millimetres of stripe: 0.25 mm and 0.15 mm
        if c.gap_mm is None:
            assert c.gap_source == SHALLOW_NO_GAP
        else:
            assert c.gap_mm == pytest.approx(tc.gap_mm, abs=0.25)
        assert c.flush_mm == pytest.approx(tc.flush_mm, abs=0.15)
        assert c.quality.score < 1.0  # the shallow crossing says it is less trustworthy


@pytest.mark.parametrize("askew, seed", [(82.0, 0), (-82.0, 1)])
def test_a_seam_8_degrees_from_the_stripes_is_crossed_by_both(head, render_frame, seam_pose, askew, seed):
    pose = seam_pose("straight", 700.0, askew, 0.0)
    img, truth, _ = render_frame("straight", pose, "realistic", seed)
    m = measure(img, head)
    assert truth.case == m.case == "single"
    (t,) = truth.seams
    assert min(t.theta_deg, 180 - t.theta_deg) == pytest.approx(8.0, abs=0.5)
    (s,) = m.crossed_seams
    assert len(s.crossings) == 2
    assert abs(s.theta_deg - t.theta_deg) < 1.0


# --- 2. lines no stripe crosses -------------------------------------------------


@pytest.mark.parametrize("k, d, seed", [(6, 8.0, 0), (6, 12.0, 1), (7, 8.0, 1), (7, 12.0, 2)])
def test_approaching_a_90_degree_corner_the_parallel_next_leg_is_reported(head, render_frame, k, d, seed):
    pose = corner_pose(k, d, lateral_mm=seed - 1.0, askew_deg=0.7 * seed - 0.7)
    img, truth, _ = render_frame("paper-sawtooth", pose, "realistic", seed)
    m = measure(img, head)
    _, leg_out, _, _ = legs_in_base(k, pose)
    # the stripes still cross only the current leg: the case is theirs
    assert truth.case == m.case == "single"
    (line,) = [s for s in m.ambient_only_seams if undirected_error_deg(s.theta, leg_out) < 10.0]
    assert line.crossings == () and line.theta_source == "ambient"
    # a dark line over ~70 mm of image with centres good to ~0.05 mm: direction to a
    # small fraction of a degree (2° asked); position: calibration (~0.1 mm) and the
    # skin height assumed (z from the stripes) leave well under 1 mm
    assert undirected_error_deg(line.theta, leg_out) < 2.0
    assert distance_to_line(line.point, leg_out) < 1.0
    assert min(line.theta_deg, 180.0 - line.theta_deg) < 5.0
    x_true = leg_out[0][0] + (0.0 - leg_out[0][1]) * (leg_out[1][0] - leg_out[0][0]) / (leg_out[1][1] - leg_out[0][1])
    assert line.x_at(0.0) == pytest.approx(x_true, abs=1.0)


def test_past_a_90_degree_corner_an_ambient_line_does_not_make_a_seam_case(head, render_frame):
    pose = corner_pose(6, -10.0)
    img, truth, _ = render_frame("paper-sawtooth", pose, "realistic", 3)
    m = measure(img, head)
    assert truth.case == m.case == "none" and not m
    assert m.seams and all(not s.crossings for s in m.seams)
    assert "ambient" in m.reason
    _, leg_out, _, _ = legs_in_base(6, pose)
    assert any(
        undirected_error_deg(s.theta, leg_out) < 2.0 and distance_to_line(s.point, leg_out) < 1.0 for s in m.seams
    )


def test_ambient_only_lines_come_after_the_crossed_ones(head, render_frame):
    img, _, _ = render_frame("paper-sawtooth", corner_pose(6, 10.0), "realistic", 0)
    m = measure(img, head)
    kinds = [bool(s.crossings) for s in m.seams]
    assert kinds == sorted(kinds, reverse=True) and m.ambient_only_seams and m.crossed_seams


def test_an_ambient_only_lines_geometry_is_consistent(head, render_frame):
    img, _, _ = render_frame("paper-sawtooth", corner_pose(7, 10.0), "realistic", 1)
    (s,) = measure(img, head).ambient_only_seams
    d = s.direction
    assert np.linalg.norm(d) == pytest.approx(1.0) and d[0] >= 0
    x0 = s.x_at(0.0)
    assert s.offset_at(x0) == pytest.approx(0.0, abs=1e-6)
    for e in s.extent:  # the seen stretch's ends lie on the line
        assert abs((np.array(e) - np.array(s.point)) @ np.array([-d[1], d[0]])) < 1e-6


@pytest.mark.parametrize("seed", range(6))
def test_no_ambient_line_on_plain_skin(head, render_frame, seed):
    rng = np.random.default_rng(300 + seed)
    pose = Pose2(float(rng.uniform(-300, 1300)), float(rng.uniform(-60, 60)), float(rng.uniform(-3.1, 3.1)))
    img, _, _ = render_frame("plain", pose, "realistic", seed)
    m = measure(img, head)
    assert m.case == "none" and m.seams == () and m.corners == ()


@pytest.mark.parametrize("s_mm, askew, seed", [(300.0, 5.0, 0), (900.0, -25.0, 1), (1500.0, 38.0, 2)])
def test_an_ordinary_crossing_leaves_no_ambient_only_line(head, render_frame, seam_pose, s_mm, askew, seed):
    img, _, _ = render_frame("straight", seam_pose("straight", s_mm, askew, 10.0 - 10 * seed), "realistic", seed)
    m = measure(img, head)
    assert m.case == "single" and len(m.seams) == 1 and m.ambient_only_seams == () and m.corners == ()


def test_without_ambient_light_no_ambient_only_line(head, render_frame):
    img, _, _ = render_frame("paper-sawtooth", corner_pose(6, 10.0), "realistic", 0)
    m = measure(img, head, use_ambient=False)
    assert m.case == "single" and m.ambient_only_seams == () and m.corners == ()


# --- 3. where a line ends ---------------------------------------------------------


@pytest.mark.parametrize("k, d, seed", [(6, 10.0, 0), (7, 12.0, 1), (0, 10.0, 2), (1, -8.0, 3), (0, -8.0, 4)])
def test_a_corner_in_view_is_located(head, render_frame, k, d, seed):
    pose = corner_pose(k, d)
    img, _, _ = render_frame("paper-sawtooth", pose, "realistic", seed)
    m = measure(img, head)
    _, _, vertex, turn = legs_in_base(k, pose)
    (c,) = m.corners
    # the intersection of two lines each good to ~0.1 mm and a few hundredths of a degree
    assert np.linalg.norm(np.array(c.point) - vertex) < 1.0
    assert math.degrees(c.turn) == pytest.approx(math.degrees(turn), abs=2.0)
    for i in (c.incoming, c.outgoing):
        assert m.seams[i].end_point == c.point
    assert abs(m.seams[c.incoming].theta_deg - 90.0) < abs(m.seams[c.outgoing].theta_deg - 90.0)


def test_a_line_across_the_whole_image_has_no_end(head, render_frame, seam_pose):
    img, _, _ = render_frame("straight", seam_pose("straight", 700.0, 12.0, -5.0), "realistic", 0)
    (s,) = measure(img, head).seams
    assert s.ends == (None, None) and s.end_point is None


def test_json_of_a_corner_frame_is_plain_json(head, render_frame):
    img, _, _ = render_frame("paper-sawtooth", corner_pose(6, 10.0), "realistic", 0)
    out = json.loads(json.dumps(measure(img, head).to_json(), allow_nan=False))
    assert out["corners"][0]["turn_deg"] == pytest.approx(-90.0, abs=2.0)
    assert any(s["crossings"] == [] and s["end_point_mm"] is not None for s in out["seams"])
