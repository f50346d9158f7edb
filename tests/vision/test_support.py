"""Gap and flush from the whole support the image gives: the ambient image's width
near a crossing, both stripes' flush, the ambient image switched on by the light
it holds."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from seamtrack.vision.ambient_trace import AmbientLine, ambient_level, ambient_usable
from seamtrack.vision.crossings import CrossingQuality, StripeCrossing
from seamtrack.vision.edge_break import SHARP, EdgeBreak
from seamtrack.vision.lines import SHALLOW_NO_GAP, _combined_gap, _line_flushes, seam_lines


def _crossing(
    stripe="b",
    y=0.0,
    width=1.0,
    flush=0.0,
    width_sigma=0.05,
    flush_sigma=0.01,
    x=70.0,
    flush_u=math.nan,
    edge_u=(math.nan, math.nan),
    texture_u=math.nan,
):
    q = CrossingQuality(1.0, 100, 100, 0.05, 1.0, flush_u_mm=flush_u, edge_u_mm=edge_u, flush_texture_u_mm=texture_u)
    el, er = np.array([x, y + 0.5 * width, 0.0]), np.array([x, y - 0.5 * width, 0.0])
    return StripeCrossing(
        stripe,
        el,
        er,
        0.5 * (el + er),
        np.zeros(2),
        flush,
        0.0,
        q,
        width_sigma_mm=width_sigma,
        flush_sigma_mm=flush_sigma,
    )


def _line_along_x(widths, y=0.0):
    """An ambient line along +x (perpendicular to the stripes) through (x, y), its
    stations every 0.3 mm from x = 40 to 100 with the given widths."""
    xs = np.arange(40.0, 100.0, 0.3)
    w = np.broadcast_to(np.asarray(widths, float), xs.shape).copy()
    pts = np.column_stack([xs, np.full_like(xs, y)])
    return AmbientLine(
        point=np.array([70.0, y]),
        direction=np.array([1.0, 0.0]),
        points=pts,
        rms_mm=0.01,
        length_mm=float(np.ptp(xs)),
        contrast=0.8,
        width_mm=float(np.median(w)),
        station_widths_mm=w,
    )


def _with_stations(line: AmbientLine, keep: np.ndarray) -> AmbientLine:
    """The line with only its stations where ``keep`` (the others rejected or hidden)."""
    return replace(line, points=line.points[keep], station_widths_mm=line.station_widths_mm[keep])


def test_width_near_takes_only_the_stations_near_the_point():
    xs = np.arange(40.0, 100.0, 0.3)
    line = _line_along_x(np.where(xs < 70.0, 1.0, 1.4))
    w_lo, _, _ = line.width_near([60.0, 0.0], 6.0)
    w_hi, _, _ = line.width_near([85.0, 0.0], 6.0)
    assert w_lo == pytest.approx(1.0) and w_hi == pytest.approx(1.4)


def test_width_near_standard_error_is_that_of_its_reading_at_the_point():
    # over many lines of white station noise (sigma 0.02 mm), the standard error
    # reported agrees with the spread of the reading itself and falls as 1/sqrt(n)
    rng = np.random.default_rng(3)
    meds, ses, ratio = [], [], []
    for _ in range(60):
        line = _line_along_x(1.0 + 0.02 * rng.standard_normal(200))
        med, se_long, n_long = line.width_near([70.0, 0.0], 24.0)
        _, se_short, n_short = line.width_near([70.0, 0.0], 6.0)
        meds.append(med)
        ses.append(se_long)
        ratio.append(se_long / se_short / math.sqrt(n_short / n_long))
    # 60 samples: the spread of the readings is known to ~10 %, the mean of the ratios to a
    # few %; white noise's sample autocorrelation adds a few % to the se (its positive lags)
    assert np.mean(ses) == pytest.approx(np.std(meds), rel=0.25)
    assert np.mean(ratio) == pytest.approx(1.0, abs=0.1)


def test_width_near_counts_correlated_stations_as_fewer():
    # neighbouring stations share the blur and the paint's texture: AR(1) noise with
    # rho 0.6 per station has a mean's variance (1 + rho) / (1 - rho) = 4 times white
    # noise's; the standard error reported must follow the spread (a white-noise
    # formula would be half of it)
    rng = np.random.default_rng(11)
    reads, ses = [], []
    for _ in range(80):
        e = np.empty(200)
        e[0] = rng.standard_normal()
        for i in range(1, 200):
            e[i] = 0.6 * e[i - 1] + math.sqrt(1 - 0.36) * rng.standard_normal()
        line = _line_along_x(1.0 + 0.02 * e)
        w, se, _ = line.width_near([70.0, 0.0], 6.0)
        reads.append(w)
        ses.append(se)
    # 80 lines: the spread known to ~8 %; tau from 40 stations' own residuals is biased
    # low by their short record (a few tens of %): the bound says "not half"
    assert np.mean(ses) == pytest.approx(np.std(reads), rel=0.3)


def test_width_near_reads_a_varying_gap_at_the_point_not_at_its_stations_middle():
    # the gap widens 0.005 mm per mm along the seam; the stations on one side of the
    # point are missing (under a stripe's light): a median of the rest would read
    # the gap ~3 mm away (0.015 mm off), the line fitted to them reads it at the point
    xs = np.arange(40.0, 100.0, 0.3)
    line = _line_along_x(1.0 + 0.005 * (xs - 70.0))
    one_sided = _with_stations(line, (xs < 69.0) | (xs > 74.0))
    w, _, _ = one_sided.width_near([72.0, 0.0], 6.0)
    assert w == pytest.approx(1.0 + 0.005 * 2.0, abs=1e-9)


def test_combined_gap_lies_between_the_two_readings_weighted_by_their_uncertainties():
    d = np.array([1.0, 0.0])  # the seam across the stripes: the gap is the width along the stripe
    rng = np.random.default_rng(5)
    line = _line_along_x(1.1 + 0.01 * rng.standard_normal(200))
    c = _crossing(width=1.0, width_sigma=0.05)
    g, _, _, src = _combined_gap(c, d, line, SHARP)
    assert src == "stripe+ambient"
    w, se, _ = line.width_near(c.point[:2], 6.0)
    expect = (w / se**2 + 1.0 / 0.05**2) / (1 / se**2 + 1 / 0.05**2)
    assert min(1.0, w) <= g <= max(1.0, w)
    assert g == pytest.approx(expect, abs=1e-12)


def test_combined_gap_keeps_the_ambient_reading_when_the_stripe_disagrees_beyond_its_uncertainty():
    line = _line_along_x(1.2)
    c = _crossing(width=0.3, width_sigma=0.02)  # stripe's edges misled by a speckle on a lit floor
    g, _, _, src = _combined_gap(c, np.array([1.0, 0.0]), line, SHARP)
    assert g == pytest.approx(1.2) and src == "ambient"


def test_combined_gap_without_a_dark_line_is_the_stripes_own():
    c = _crossing(width=0.9)
    g, u, phase, src = _combined_gap(c, np.array([1.0, 0.0]), None, SHARP)
    assert g == pytest.approx(0.9) and src == "stripe"
    assert math.isnan(u)  # the stripe's alone: the budget takes its Type A from the edges
    assert math.isnan(phase)  # ... and no dark line's pixel phase


def test_a_crossing_whose_dark_line_stations_nearby_were_rejected_reads_the_lines_trend():
    # a mark touching the groove at the crossing: its stations within 6 mm rejected, and
    # the stripe's edges run on into the mark (the break reads 2.2 mm for a 1.34 mm gap);
    # the line's stations 6-15 mm away still read the gap, and the stripe's is far off it
    xs = np.arange(40.0, 100.0, 0.3)
    line = _with_stations(_line_along_x(1.34), np.abs(xs - 70.0) > 6.5)
    c = _crossing(width=2.2, width_sigma=0.02)
    assert line.width_near(c.point[:2], 6.0) is None
    g, u, _, src = _combined_gap(c, np.array([1.0, 0.0]), line, SHARP)
    assert g == pytest.approx(1.34, abs=1e-6) and src == "ambient" and math.isfinite(u)


def test_on_the_stripes_alone_a_dropout_level_with_a_grooves_break_does_not_take_it(head):
    # a seam at ~52 degrees crosses a at y 4.4 and b at y 8.3, both breaks as dark as a
    # groove makes them; two speckle dropouts (contrast 0.85, 0.82) lie at a -0.2 and
    # b 4.4. Nearest first along the stripes, a 4.4 would pair with the dropout on b
    # (0.0 mm apart) and the seam become two wrong lines; a break as dark as a groove
    # makes it is the likelier partner by a couple of mm of offset
    def with_contrast(c, contrast):
        return replace(c, quality=replace(c.quality, contrast=contrast))

    real = [
        with_contrast(_crossing("a", y=4.4, width=1.8, x=65.0), 1.0),
        with_contrast(_crossing("b", y=8.3, width=1.6), 1.0),
    ]
    drop = [
        with_contrast(_crossing("a", y=-0.2, width=0.5, x=65.0), 0.85),
        with_contrast(_crossing("b", y=4.4, width=0.9), 0.82),
    ]
    crossings = {"a": [real[0], drop[0]], "b": [drop[1], real[1]]}
    lines = seam_lines(None, head, [], crossings, 0.0, 0.147)
    pairs = [sorted(round(c.y_mm, 1) for c in cs) for _, cs in lines if len(cs) == 2]
    assert [4.4, 8.3] in pairs


def test_on_the_stripes_alone_a_corners_two_legs_stay_apart(head):
    # leg 1 across the stripes at y ~ 0, leg 2 at ~60 degrees at y 10 / 7.1 (an acute
    # corner ahead), one break of each dimmed (contrast 0.8); a pairing that put the two
    # darkest breaks together first made a 35 degree line of a 1 and b 2
    def with_contrast(c, contrast):
        return replace(c, quality=replace(c.quality, contrast=contrast))

    a1 = with_contrast(_crossing("a", y=0.0, width=1.2, x=65.0), 1.0)
    b1 = with_contrast(_crossing("b", y=0.3, width=1.2), 0.8)
    a2 = with_contrast(_crossing("a", y=10.0, width=1.4, x=65.0), 0.8)
    b2 = with_contrast(_crossing("b", y=7.1, width=1.4), 1.0)
    lines = seam_lines(None, head, [], {"a": [a1, a2], "b": [b1, b2]}, 0.0, 0.147)
    pairs = sorted(sorted(round(c.y_mm, 1) for c in cs) for _, cs in lines)
    assert pairs == [[0.0, 0.3], [7.1, 10.0]]


def test_a_shallow_crossing_with_no_dark_line_near_it_withholds_its_gap():
    # below 30 degrees the stripe's edges are smeared along the groove and read the gap
    # small by more than their uncertainty says (bench_shallow_gap): with no dark line's
    # stations to read it from instead, no figure is made up
    c = _crossing(width=0.9 / math.sin(math.radians(10.0)))
    d = np.array([math.sin(math.radians(10.0)), math.cos(math.radians(10.0))])
    g, u, phase, src = _combined_gap(c, d, None, SHARP)
    assert g is None and src == SHALLOW_NO_GAP
    assert math.isnan(u) and math.isnan(phase)
    steep = np.array([math.sin(math.radians(31.0)), math.cos(math.radians(31.0))])
    assert _combined_gap(c, steep, None, SHARP)[0] is not None  # at 31 degrees the stripe's own is kept


def test_the_declared_edge_break_shifts_the_combined_gap_by_twice_its_offset():
    rng = np.random.default_rng(7)
    black = replace(_line_along_x(1.1 + 0.01 * rng.standard_normal(200)), contrast=1.0)
    c = _crossing(width=1.05)
    edge = EdgeBreak("round", 0.1)
    d = np.array([1.0, 0.0])

    def shift(line):
        return _combined_gap(c, d, line, SHARP)[0] - _combined_gap(c, d, line, edge)[0]

    # a black floor: both readings move by twice the offset, and so their mean
    assert shift(black) == pytest.approx(2 * edge.optical_offset_mm, abs=1e-12)
    # a floor the hangar's light reaches (the dark line's contrast 0.8): the line's
    # edges lie half way to the floor's level, its reading moves by 2 offset / 0.8;
    # the stripe's (the laser's light does not reach the floor beside the wall) by
    # 2 offset: their weighted mean in between
    lit = replace(black, contrast=0.8)
    assert 2 * edge.optical_offset_mm < shift(lit) < 2 * edge.optical_offset_mm / 0.8
    far = replace(lit, station_widths_mm=lit.station_widths_mm + 0.5)  # the readings disagree: the line's alone
    assert shift(far) == pytest.approx(2 * edge.optical_offset_mm / 0.8, abs=1e-12)


def test_a_line_crossed_by_both_stripes_gets_one_flush_weighted_by_inverse_variance():
    a = _crossing("a", flush=0.10, flush_sigma=0.01)
    b = _crossing("b", flush=0.04, flush_sigma=0.02)
    f, _, _ = _line_flushes([a, b])
    assert f[0] == f[1] == pytest.approx((0.10 / 0.01**2 + 0.04 / 0.02**2) / (1 / 0.01**2 + 1 / 0.02**2))


def test_two_crossings_of_one_stripe_keep_their_own_flush():
    a, b = _crossing("b", flush=0.1), _crossing("b", y=10.0, flush=-0.1)
    f, u, _ = _line_flushes([a, b])
    assert f == [0.1, -0.1] and math.isnan(u)


def test_a_combined_flush_keeps_its_texture_term_where_one_stripe_does_not_know_it():
    # the texture's part combines like the fit's; a stripe with no clean row beside
    # it takes the other's (the same paint under the same light), never nought
    a = _crossing("a", flush=0.10, flush_sigma=0.01, flush_u=0.03, texture_u=0.02)
    b = _crossing("b", flush=0.04, flush_sigma=0.02, flush_u=0.05, texture_u=math.nan)
    _, _, t = _line_flushes([a, b])
    w1, w2 = 1 / 0.01**2, 1 / 0.02**2
    assert t == pytest.approx(math.hypot(w1 * 0.02, w2 * 0.02) / (w1 + w2))
    _, _, none = _line_flushes([_crossing("a", flush_sigma=0.01), _crossing("b", flush_sigma=0.02)])
    assert math.isnan(none)


def test_a_combined_reading_states_the_uncertainty_of_its_weighted_mean():
    # two independent readings x1, x2 with standard uncertainties u1, u2, weighted
    # w1, w2: the mean's is sqrt((w1 u1)^2 + (w2 u2)^2) / (w1 + w2), whatever the weights
    a = _crossing("a", flush=0.10, flush_sigma=0.01, flush_u=0.03)
    b = _crossing("b", flush=0.04, flush_sigma=0.02, flush_u=0.05)
    _, u, _ = _line_flushes([a, b])
    w1, w2 = 1 / 0.01**2, 1 / 0.02**2
    assert u == pytest.approx(math.hypot(w1 * 0.03, w2 * 0.05) / (w1 + w2))
    rng = np.random.default_rng(5)
    line = _line_along_x(1.1 + 0.01 * rng.standard_normal(200))
    c = _crossing(width=1.0, width_sigma=0.05, edge_u=(0.03, 0.04))
    _, ug, _, _ = _combined_gap(c, np.array([1.0, 0.0]), line, SHARP)
    _, se, _ = line.width_near(c.point[:2], 6.0)
    wa, ws = 1 / se**2, 1 / 0.05**2
    assert ug == pytest.approx(math.hypot(wa * se, ws * 0.05) / (wa + ws))
    assert ug < min(se, 0.05)  # two readings together know more than either


def _ambient_frame(level_dn, rng, shape=(480, 640), full_well_e=10000.0, max_dn=1023, read_e=4.0):
    """A frame of skin lit by ambient light only: vignetting (cos^4-like fall-off to
    75 % at the corners) and a 20 % gradient, shot and read noise, 10-bit."""
    h, w = shape
    yy, xx = np.mgrid[0:h, 0:w]
    r2 = ((xx - w / 2) ** 2 + (yy - h / 2) ** 2) / ((w / 2) ** 2 + (h / 2) ** 2)
    mean = level_dn * (1.0 - 0.25 * r2) * (1.0 + 0.2 * (xx / w - 0.5))
    e_per_dn = full_well_e / max_dn
    electrons = rng.poisson(mean * e_per_dn) + read_e * rng.standard_normal(shape)
    return np.clip(np.rint(electrons / e_per_dn), 0, max_dn).astype(np.float32)


@pytest.mark.parametrize("level_dn", [40.0, 80.0, 160.0])
def test_ambient_light_of_40_dn_and_more_is_used(level_dn):
    img = _ambient_frame(level_dn, np.random.default_rng(int(level_dn)))
    assert ambient_usable(img, ambient_level(img))


def test_a_frame_of_read_noise_alone_has_no_ambient_light():
    img = _ambient_frame(0.0, np.random.default_rng(1), read_e=8.0)
    assert not ambient_usable(img, ambient_level(img))


@pytest.mark.parametrize(
    "world,s,off,askew", [("curve", 300, 52, 0), ("curve", 300, -50, -25), ("paper-sawtooth", 500, 52, 0)]
)
def test_the_dark_lines_width_is_read_on_the_skins_scale_across_it(head, render_frame, seam_pose, world, s, off, askew):
    # 50 mm off the image's centre the camera's scale across the line (along the
    # image's rows there) is 1.7 % larger than along it (perspective and the lens's
    # distortion): taken from the stations' spacing along the line, a 1.2 mm gap read
    # 0.014-0.023 mm narrow on these ideal frames. Read across, what is left is the
    # pixels' phase against the edges (at most ~0.0085 mm, vision.edge_sampling) and
    # the declared chamfer's first-order residual (~0.003 mm at this blur)
    from seamtrack.sim.world_file import load_world
    from seamtrack.vision import measure

    declared = EdgeBreak.parse({"curve": "C0.1", "paper-sawtooth": "R0.1"}[world])
    assert load_world(world).seams[0].edge.size_mm == declared.size_mm
    img, truth, _ = render_frame(world, seam_pose(world, s, askew, off), "ideal", 3)
    errors = []
    for sl in measure(img, head).seams:
        for c in sl.crossings:
            w = sl.ambient.width_near(np.array([c.x_mm, c.y_mm]), 6.0)
            offset = declared.optical_offset_on_step_mm(sl.ambient.contrast)
            errors.append(w[0] - 2 * offset - truth.crossing_near(c.stripe, c.y_mm).gap_mm)
    assert len(errors) == 2
    assert max(abs(e) for e in errors) < 0.012


def test_the_fan_search_takes_the_dark_line_not_the_stripe_beside_a_flat_ray():
    # a crossing's fan search on ambient-lit paint (100 DN) with a laser stripe along
    # row 110 (800 DN, +-2 rows) and the seam's dark line (30 DN, 3 px wide) through the
    # crossing at 60 deg from the rows. A ray that runs nearly along the stripe keeps its
    # own samples clear of the stripe's rows but has one side on them: read so, it looked
    # darker (paint against half laser) than the groove against the paint
    from seamtrack.vision.ambient_trace import fan_direction

    img = np.full((256, 1024), 100.0, np.float32)
    img[108:113, :] = 800.0
    seed = np.array([520.0, 110.0])
    vv, uu = np.mgrid[0:256, 0:1024].astype(np.float32)
    a = math.radians(60.0)
    d = np.array([math.cos(a), -math.sin(a)])  # image (du, dv), up the image
    dist = np.abs((uu - seed[0]) * d[1] - (vv - seed[1]) * d[0])
    img[(dist <= 1.5) & ((vv < 108) | (vv > 112))] = 30.0
    found, ratio = fan_direction(img, seed, [110.0], half_width_px=2.0)
    assert found is not None and ratio < 0.5
    assert abs(abs(float(found @ d)) - 1.0) < 1e-2  # within ~8 deg of the line
