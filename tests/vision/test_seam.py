"""Seam crossings on one stripe: gap geometry, flush sign, no false seams."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seamtrack.geometry import Pose2
from seamtrack.vision.break_signal import break_block, break_signal
from seamtrack.vision.calib import vision_geometry
from seamtrack.vision.crossings import CrossingQuality, StripeCrossing, find_crossings, gap_across
from seamtrack.vision.profile import make_profile
from seamtrack.vision.stripes import extract_stripe


def _crossings(head, img):
    geo = vision_geometry(head)
    out = {}
    for b in geo.bands:
        prof = make_profile(head, extract_stripe(img, b, max_value=1023, min_peak=40.0, read_noise=1.0))
        out[b.name] = find_crossings(img, prof, b, head, mm_per_px=geo.mm_per_px)
    return out


def _fake(edge_left, edge_right):
    q = CrossingQuality(1.0, 10, 10, 0.01, 1.0)
    el, er = np.array(edge_left, float), np.array(edge_right, float)
    return StripeCrossing("b", el, er, 0.5 * (el + er), np.zeros(2), 0.0, 0.0, q)


@pytest.mark.parametrize("theta_deg", [90.0, 60.0, 130.0])
def test_gap_across_is_the_perpendicular_distance_between_the_edge_lines(theta_deg):
    th = math.radians(theta_deg)
    d = np.array([math.sin(th), math.cos(th)])
    n = np.array([-d[1], d[0]])
    gap = 1.3
    # edges: on two lines gap apart, anywhere along them (the stripe crosses obliquely)
    el = np.r_[np.array([70.0, 2.0]) + 0.5 * gap * n + 0.4 * d, 0.05]
    er = np.r_[np.array([70.0, 2.0]) - 0.5 * gap * n - 0.7 * d, -0.05]
    assert gap_across(_fake(el, er), d) == pytest.approx(gap, abs=1e-12)
    assert gap_across(_fake(el, er), -d) == pytest.approx(gap, abs=1e-12)


def test_flush_is_right_panel_minus_left_panel(head, render_frame, seam_pose):
    pose = seam_pose("straight", 600.0, 8.0, 10.0)
    img, truth, _ = render_frame("straight", pose, "ideal", 0)
    found = _crossings(head, img)
    for stripe, cs in found.items():
        (c,) = cs
        (t,) = [tc for tc in truth.seams[0].crossings if tc.stripe == stripe]
        # ideal frame: 0.05 px centre scatter is 0.013 mm of height per column,
        # averaged over ~40 columns a side; the tolerance leaves room for the texture
        assert c.flush_mm == pytest.approx(t.flush_mm, abs=0.015)


def test_flush_changes_sign_when_the_robot_turns_round(head, render_frame, seam_pose):
    ahead = seam_pose("straight", 225.0, 0.0, 10.0)
    # the same seam point, robot facing the other way: its right panel is now the other one
    back = seam_pose("straight", 225.0, 180.0, -10.0)
    f1 = _crossings(head, render_frame("straight", ahead, "ideal", 0)[0])["b"][0].flush_mm
    f2 = _crossings(head, render_frame("straight", back, "ideal", 0)[0])["b"][0].flush_mm
    assert abs(f1) > 0.1  # the straight world's flush here is ~0.2 mm
    assert f2 == pytest.approx(-f1, abs=0.02)


@pytest.mark.parametrize("seed", range(6))
def test_rivets_are_not_taken_for_seams(head, render_frame, seed):
    rng = np.random.default_rng(seed)
    # poses on the rivet rows of the seamless world, stripes over rivet heads
    pose = Pose2(float(rng.uniform(-300, 1300)), float(rng.uniform(-40, 40)), float(rng.uniform(-0.7, 0.7)))
    img, truth, _ = render_frame("plain", pose, "realistic", seed)
    assert truth.case == "none"
    assert all(len(v) == 0 for v in _crossings(head, img).values())


def test_crossing_lies_on_the_seam_centre_line(head, render_frame, seam_pose):
    pose = seam_pose("curve", 300.0, -25.0, -30.0)
    img, truth, _ = render_frame("curve", pose, "ideal", 0)
    found = _crossings(head, img)
    for stripe, cs in found.items():
        (c,) = cs
        (t,) = [tc for tc in truth.seams[0].crossings if tc.stripe == stripe]
        # the edges' midpoint is on the centre line; ideal centres/edges to ~0.02 mm
        assert c.y_mm == pytest.approx(t.y_mm, abs=0.05)


# --- the edges on the laser's own light -------------------------------------
def _oblique_gap_scene(slope, ambient_shift_px=0.0, width_px=8.0, u0=100.0, v0=30.0, sub=8):
    """A synthetic frame (no simulator): a gap of ``width_px`` crossing a stripe on row
    ``v0`` with image slope ``slope`` (du/dv), ambient 300 DN on the panels and 20 DN in
    the gap, the stripe's light (peak 600 DN, sigma 0.9 rows) only on the panels; the
    ambient image's gap moved by ``ambient_shift_px`` from the laser's (as where the
    ambient edge is a shadow, or lies at another height). Supersampled, then blurred by
    the optics (0.7 px). Returns (image, laser-only irradiance)."""
    from scipy import ndimage

    H, W = 60, 200
    vv, uu = np.mgrid[0 : H * sub, 0 : W * sub]
    v = (vv + 0.5) / sub - 0.5
    u = (uu + 0.5) / sub - 0.5
    centre = u0 + slope * (v - v0)
    amb = np.where(np.abs(u - centre - ambient_shift_px) > width_px / 2, 300.0, 20.0)
    las = np.where(np.abs(u - centre) > width_px / 2, 600.0 * np.exp(-0.5 * ((v - v0) / 0.9) ** 2), 0.0)

    def pixels(x):
        return ndimage.gaussian_filter(x.reshape(H, sub, W, sub).mean(axis=(1, 3)), 0.7)

    amb, las = pixels(amb), pixels(las)
    return np.clip(np.rint(amb + las), 0, 1023).astype(np.uint16), las


def _half_crossings(E, a, b):
    """The edge rule of find_crossings: half way from each side's level to the floor."""
    lev_l, lev_r = np.median(E[a - 10 : a - 1]), np.median(E[b + 2 : b + 12])
    m = a + int(np.argmin(E[a : b + 1]))
    floor = max(E[m], 0.0)
    tl, tr = 0.5 * (lev_l + floor), 0.5 * (lev_r + floor)
    jl = np.flatnonzero(E[:m] >= tl)[-1]
    jr = m + np.flatnonzero(E[m:] >= tr)[0]
    return jl + (E[jl] - tl) / (E[jl] - E[jl + 1]), jr - (E[jr] - tr) / (E[jr] - E[jr - 1])


@pytest.mark.parametrize("slope", [0.0, 0.8, -1.5, 2.5])
@pytest.mark.parametrize("ambient_shift_px", [0.0, 0.5])
def test_edges_are_found_on_the_laser_light_alone(slope, ambient_shift_px):
    img, las = _oblique_gap_scene(slope, ambient_shift_px)
    row = las[30]
    lit = row > 0.25 * row.max()
    i0 = int(np.flatnonzero(lit[:100])[-1])
    i1 = 100 + int(np.flatnonzero(lit[100:])[0])
    s0, s1 = i0 - 12, i1 + 13
    S, _, amb = break_signal(img, np.arange(img.shape[1]), s0, s1, i0, i1, 30.0, 30.0)
    assert amb is not None  # one clear gap in both flanks
    laser = las[28:33, s0:s1].sum(axis=0)
    want = _half_crossings(laser, i0 - s0, i1 - s0)
    got = _half_crossings(S - amb, i0 - s0, i1 - s0)
    # the flanks are read at sub-pixel shifts by linear interpolation, which on
    # a step blurred by 0.7 px errs by up to ~3 % of the ambient near the wall:
    # a few hundredths of a pixel on the edge (the whole image summed instead
    # errs by 0.1-0.5 px here: the ambient's edge smeared over 5 rows, or moved)
    assert got == pytest.approx(want, abs=0.05)


@pytest.mark.parametrize("deep", [-1, 1])
def test_the_lasers_light_in_the_groove_is_no_ambient_light(deep):
    # the sheet's light on the groove's floor, 2 mm down, lies ~8 rows off the stripe
    # on one side (the head's triangulation), its tail in that flank's rows, inside the
    # gap only; taken for ambient light it would be taken out of the sum there and
    # move both edges outward. Over the hole the flank on the other side is used.
    img, las = _oblique_gap_scene(0.0)
    from scipy import ndimage

    floor = np.zeros(img.shape)
    rows = np.arange(img.shape[0])[:, None]
    floor[:, 96:104] = 150.0 * np.exp(-0.5 * ((rows - (30 + deep * 8)) / 1.5) ** 2)  # the gap: u 96-104
    floor = ndimage.gaussian_filter(floor, 0.7)  # the optics' blur, as the scene's
    img = np.clip(img + np.rint(floor), 0, 1023).astype(np.uint16)
    row = las[30]
    lit = row > 0.25 * row.max()
    i0 = int(np.flatnonzero(lit[:100])[-1])
    i1 = 100 + int(np.flatnonzero(lit[100:])[0])
    s0, s1 = i0 - 12, i1 + 13
    cols = np.arange(img.shape[1])
    want = _half_crossings(las[28:33, s0:s1].sum(axis=0), i0 - s0, i1 - s0)

    def edges(side):
        block = break_block(img, cols, s0, s1, i0, i1, 30.0, 30.0, side)
        S, _ = block.summed()
        amb = block.ambient()
        assert amb is not None
        return _half_crossings(S - amb, i0 - s0, i1 - s0)

    got = edges(deep)
    assert got == pytest.approx(want, abs=0.05)
    # both flanks averaged, the floor's light lowers the edges' feet: the break reads
    # wider (~0.2 px here; the test sees the fault it guards against)
    both = edges(0)
    assert both[1] - both[0] > want[1] - want[0] + 0.1


def test_the_stripes_gap_does_not_move_with_the_light_on_the_grooves_floor(head, seam_pose, monkeypatch):
    # noise-free frames of the same poses with a black groove floor and one returning
    # 30 % of the paint's light: the laser's light on the floor, ~8 rows above the
    # stripe on the reference head (its triangulation: StripeBand.depth_rows_per_mm),
    # is not in the ambient the stripe's edges are read without. The stripe's own
    # reading (no ambient image), its mean over 10 crossings: the floor moves it by
    # +0.009 mm with both flanks taken for the ambient; now by -0.002 (the two
    # floors' crossings differ by the speckle-free edges' scatter, ~0.01 mm a
    # crossing, ~0.003 on the mean of ten)
    from dataclasses import replace

    from seamtrack.sim.noise import realize
    from seamtrack.sim.render import Renderer
    from seamtrack.sim.truth import truth_at
    from seamtrack.sim.world_file import load_world
    from seamtrack.vision import crossings as crossings_module
    from seamtrack.vision import measure

    world = load_world("paper-sawtooth")
    poses = [
        seam_pose("paper-sawtooth", s, a, o)
        for s, a, o in [(150, 0.5, 0.3), (250, -0.8, -0.6), (450, 0.3, 0.8), (550, -0.4, 0.1), (620, 0.9, -0.2)]
    ]

    def mean_error(floor):
        errs = []
        for i, pose in enumerate(poses):
            prof = replace(realize("ideal", None), floor_reflectance=floor)
            r = Renderer(world, head, prof, seed=i)
            m = measure(r.render(pose), head, use_ambient=False)
            truth = truth_at(world, r.true_head, pose)
            for sl in m.seams:
                for c in sl.crossings:
                    if c.gap_mm is not None:
                        errs.append(c.gap_mm - truth.crossing_near(c.stripe, c.y_mm).gap_mm)
        assert len(errs) >= 8
        return float(np.mean(errs))

    assert abs(mean_error(0.3) - mean_error(0.0)) < 0.004
    # both flanks averaged (the head's deep side unknown): the floor's light shows
    original = crossings_module._Search.__init__

    def unknown_side(self, *args, **kwargs):
        original(self, *args, **kwargs)
        object.__setattr__(self, "deep", 0)

    monkeypatch.setattr(crossings_module._Search, "__init__", unknown_side)
    assert mean_error(0.3) - mean_error(0.0) > 0.006


def test_the_gap_does_not_move_with_the_ambient_light(head, seam_pose):
    # the same poses with and without the hangar's light (ideal otherwise): the
    # renderer draws the ambient image's gap on the nominal skin, not on the
    # panels at +-flush/2, so an edge taken on laser and ambient together moves
    # with flush x lateral offset (~0.03 mm on the gap here); on the laser alone
    # what is left is the paint texture the flanks see and the stripe does not
    # (~3 % of the ambient): ~0.01 mm
    import dataclasses

    from seamtrack.sim.noise import PROFILES
    from seamtrack.sim.render import Renderer
    from seamtrack.sim.truth import truth_at
    from seamtrack.sim.world_file import load_world

    world = load_world("straight")
    dark = dataclasses.replace(PROFILES["ideal"], ambient=0.0)
    diffs = []
    for s, askew, off in [
        (300, 25, 50),
        (700, -20, -50),
        (1100, 10, 45),
        (1500, -30, -40),
        (500, 35, 30),
        (900, 5, -55),
    ]:
        pose = seam_pose("straight", s, askew, off)
        (ts,) = truth_at(world, head, pose).seams
        d = np.array([math.sin(ts.theta), math.cos(ts.theta)])
        gaps = []
        for noise in ("ideal", dark):
            found = _crossings(head, Renderer(world, head, noise, seed=0).render(pose))
            gaps.append({k: gap_across(v[0], d) for k, v in found.items() if len(v) == 1})
        diffs += [gaps[0][k] - gaps[1][k] for k in gaps[0].keys() & gaps[1].keys()]
    assert len(diffs) >= 10
    assert np.mean(np.abs(diffs)) < 0.015


def test_a_sealed_floor_is_below_both_panels_a_flush_step_below_one():
    # heights along a stripe (mm, one lit point a column, ~0.147 mm): a sealed groove's
    # floor 0.35 mm down across 8 columns (1.2 mm) is no panel; a 0.35 mm flush step,
    # one panel lower, is both panels; two lone points that low (speckle) are panels
    from seamtrack.vision.crossings import _below_panels

    n = 200
    rng = np.random.default_rng(3)
    base = 0.02 * rng.standard_normal(n)
    lit = np.ones(n, bool)
    sealed = base.copy()
    sealed[96:104] -= 0.35
    assert np.array_equal(np.flatnonzero(_below_panels(sealed, lit)), np.arange(96, 104))
    step = base.copy()
    step[100:] -= 0.35
    assert not _below_panels(step, lit).any()
    lone = base.copy()
    lone[[60, 140]] -= 0.35
    lone[[100, 101]] -= 0.35
    assert not _below_panels(lone, lit).any()
