"""Finding stations again from the robot's own readings (no truth): legs, corners, the reading taken."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seamtrack.study.stations import locate_station, split_legs, station_point
from seamtrack.vision.fusion import RawReading, fuse_readings


def _ell(rng, *, noise_mm=0.05, dir_noise_rad=0.01, step_mm=3.0, turn_deg=90.0, stray_every=0):
    """Readings along an L: 300 mm east, then 300 mm at ``turn_deg`` left, in frame order, and
    before the corner a few readings of the next leg seen ahead (as a stripe does)."""
    out = []
    turn = math.radians(turn_deg)
    corner = np.array([300.0, 0.0])
    for k, s in enumerate(np.arange(0.0, 300.0, step_mm)):
        p = np.array([s, 0.0]) + rng.normal(0, noise_mm, 2)
        out.append((p, 0.0 + rng.normal(0, dir_noise_rad)))
        if s > 260:  # the next leg in view ahead
            q = corner + (s - 255) * np.array([math.cos(turn), math.sin(turn)])
            out.append((q + rng.normal(0, noise_mm, 2), turn + rng.normal(0, dir_noise_rad)))
        if stray_every and k % stray_every == 0 and k:
            out.append((p, rng.uniform(0.6, 2.5)))  # a stray line: one frame, any direction
    for s in np.arange(50.0, 300.0, step_mm):
        q = corner + s * np.array([math.cos(turn), math.sin(turn)])
        out.append((q + rng.normal(0, noise_mm, 2), turn + rng.normal(0, dir_noise_rad)))
    xy = np.array([p for p, _ in out])
    return xy, [d for _, d in out], corner, turn


def test_two_legs_are_found_and_their_corner_to_a_tenth_of_a_millimetre():
    rng = np.random.default_rng(3)
    xy, dirs, corner, turn = _ell(rng)
    legs = split_legs(xy, dirs)
    assert len(legs) == 2
    found = station_point(legs, 1, 0.0, xy[0])
    assert found is not None
    # the corner from two fitted lines of ~100 points with 0.05 mm scatter: well under 0.1 mm
    assert np.hypot(*(found[0] - corner)) < 0.1
    # travel direction of the second leg
    assert abs(math.atan2(legs[1].direction[1], legs[1].direction[0]) - turn) < math.radians(0.5)


def test_stray_lines_of_one_frame_make_no_corner():
    rng = np.random.default_rng(4)
    xy, dirs, corner, _ = _ell(rng, stray_every=9)
    assert len(split_legs(xy, dirs)) == 2


def test_an_obtuse_corner_of_40_degrees_is_a_corner_too():
    rng = np.random.default_rng(5)
    xy, dirs, corner, _ = _ell(rng, turn_deg=40.0)
    legs = split_legs(xy, dirs)
    assert len(legs) == 2
    found = station_point(legs, 1, 0.0, xy[0])
    assert np.hypot(*(found[0] - corner)) < 0.3  # lines meeting at 40°: the fit's error grows as 1/sin


def test_the_station_takes_the_nearest_fused_reading_of_its_leg_within_the_window():
    rng = np.random.default_rng(6)
    xy, dirs, corner, turn = _ell(rng)
    raw = [
        RawReading(i, "a", float(p[0]), float(p[1]), 1.0 + 0.001 * i, 0.1, float(d))
        for i, (p, d) in enumerate(zip(xy, dirs, strict=True))
    ]
    fused = fuse_readings(raw)
    legs = split_legs(xy, dirs)
    point, k = station_point(legs, 1, 150.0, xy[0])
    want = corner + 150.0 * np.array([math.cos(turn), math.sin(turn)])
    assert np.hypot(*(point - want)) < 0.3
    got = locate_station(point, legs[k].members, raw, fused, 5.0)
    assert got.kind == "fused" and got.distance_mm <= 5.0
    assert got.gap_u_mm is not None  # a fused reading of several raw ones carries its u
    # beyond the run: no reading, said so
    far = locate_station(point + 100.0, legs[k].members, raw, fused, 5.0)
    assert far.kind == "none" and far.gap_mm is None


def test_past_the_start_is_measured_from_where_o_was_placed():
    rng = np.random.default_rng(7)
    xy, dirs, _, _ = _ell(rng)
    legs = split_legs(xy, dirs)
    start = np.array([-65.0, 0.0])  # O, 65 mm behind the first stripe reading
    point, k = station_point(legs, 0, 100.0, start)
    assert k == 0 and abs(point[0] - 35.0) < 0.3 and abs(point[1]) < 0.3


def test_a_zig_zag_whose_alternate_legs_run_the_same_way_is_split_at_every_corner():
    """The reference piece's zig-zag: legs at +40° and -40° in turn, so the leg after next is
    parallel to the one just left; it is a new leg, not the old one still in view."""
    rng = np.random.default_rng(8)
    pts, dirs = [], []
    p = np.zeros(2)
    corners = []
    for k in range(4):
        a = math.radians(40.0 if k % 2 == 0 else -40.0)
        u = np.array([math.cos(a), math.sin(a)])
        for s in np.arange(0.0, 350.0, 3.0):
            pts.append(p + s * u + rng.normal(0, 0.05, 2))
            dirs.append(a + rng.normal(0, 0.01))
        p = p + 350.0 * u
        corners.append(p.copy())
    legs = split_legs(np.array(pts), dirs)
    assert len(legs) == 4
    for k in (1, 2, 3):
        found = station_point(legs, k, 0.0, pts[0])
        assert np.hypot(*(found[0] - corners[k - 1])) < 0.3


def test_a_stations_type_a_u_is_its_budgets_not_the_few_readings_spread():
    # Three or four readings of a stretch scatter by chance: their spread / sqrt(n) is an estimate
    # with two or three degrees of freedom. The readings' budgets state each one's Type A (here 0.01
    # mm), and the mean of n independent frames has 0.01 / sqrt(n): that is what the study's
    # repeatability check is to be held against.
    from seamtrack.uncertainty.budget import Component, combine

    rng = np.random.default_rng(6)
    xy, dirs, _, _ = _ell(rng)
    u = combine([Component("edges", "A", 0.01, "normal", 8.0), Component("calibration", "B", 0.004)])
    raw = [
        RawReading(i, "a", float(p[0]), float(p[1]), 1.0 + 0.0001 * (i % 3), 0.1, float(d), u, u)
        for i, (p, d) in enumerate(zip(xy, dirs, strict=True))
    ]
    fused = fuse_readings(raw)
    legs = split_legs(xy, dirs)
    point, k = station_point(legs, 1, 150.0, xy[0])
    got = locate_station(point, legs[k].members, raw, fused, 5.0)
    assert got.kind == "fused" and got.n >= 2
    assert got.gap_u_mm == pytest.approx(0.01 / math.sqrt(got.n), rel=1e-6)
    assert got.flush_u_mm == pytest.approx(0.01 / math.sqrt(got.n), rel=1e-6)
