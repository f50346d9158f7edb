"""The edge-break model of the gap: the physics it rests on, and the gap read wall to wall."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seamtrack.vision import EdgeBreak, measure
from seamtrack.vision.crossings import CrossingQuality, StripeCrossing, gap_across


def _returned_light(kind: str, size: float, e: np.ndarray) -> np.ndarray:
    """Light a matt (Lambertian) edge returns at distance e from the wall (mm),
    relative to the flat panel: the cosine of the surface's tilt; none in the gap.
    A round of radius r is a quarter circle, vertical at the wall and tangent to
    the panel at e = r; a 45° chamfer of leg c is tilted 45° over 0 <= e < c."""
    out = np.where(e < 0, 0.0, 1.0)
    on = (e >= 0) & (e < size)
    if kind == "round":
        sin_tilt = (size - e[on]) / size
        out[on] = np.sqrt(1.0 - sin_tilt**2)
    elif kind == "chamfer":
        out[on] = math.cos(math.radians(45.0))
    return out


@pytest.mark.parametrize("kind,size", [("round", 0.1), ("round", 0.15), ("chamfer", 0.1), ("round", 0.4)])
def test_optical_offset_is_the_light_the_break_does_not_return(kind, size):
    e = np.linspace(0.0, size, 400001)
    f = 1.0 - _returned_light(kind, size, e)
    missing = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(e)))  # the trapezoid rule
    # the quadrature's error at the round's vertical end is ~1e-8 mm
    assert EdgeBreak(kind, size).optical_offset_mm == pytest.approx(missing, abs=1e-6)


def test_a_sharp_edge_has_no_offset():
    assert EdgeBreak().optical_offset_mm == 0.0
    assert EdgeBreak("sharp").kind == "sharp"


@pytest.mark.parametrize("kind,size", [("round", 0.1), ("round", 0.15), ("chamfer", 0.1)])
@pytest.mark.parametrize("psf_px", [0.6, 0.9])
def test_a_blurred_broken_edge_crosses_half_way_at_the_optical_offset(kind, size, psf_px):
    # one row across the edge, 0.147 mm pixels (the reference head): the pixel's
    # footprint (a box) and the optics' Gaussian blur over the returned light;
    # the half-intensity point lies outside the wall by the optical offset, to
    # the first order's residual (the blur is not infinitely wide against the
    # break): under 0.002 mm for breaks up to a pixel's footprint, a tenth of
    # the gap's spread from speckle
    from scipy import ndimage

    dx = 1e-4
    e = np.arange(-1.0, 1.0, dx)
    pixel = 0.147
    seen = ndimage.uniform_filter1d(_returned_light(kind, size, e), int(round(pixel / dx)) | 1)
    seen = ndimage.gaussian_filter1d(seen, psf_px * pixel / dx)
    half = e[np.argmax(seen >= 0.5)]
    assert half == pytest.approx(EdgeBreak(kind, size).optical_offset_mm, abs=0.002)


def test_gap_across_takes_both_edges_offsets_off():
    q = CrossingQuality(1.0, 10, 10, 0.01, 1.0)
    el, er = np.array([70.0, 0.6, 0.0]), np.array([70.0, -0.6, 0.0])
    c = StripeCrossing("b", el, er, 0.5 * (el + er), np.zeros(2), 0.0, 0.0, q)
    d = np.array([1.0, 0.0])
    assert gap_across(c, d) == pytest.approx(1.2, abs=1e-12)
    assert gap_across(c, d, EdgeBreak("round", 0.1)) == pytest.approx(1.2 - 0.2 * (1 - math.pi / 4), abs=1e-12)
    assert gap_across(c, d, EdgeBreak("chamfer", 0.1)) == pytest.approx(1.2 - 0.2 * (1 - math.sqrt(0.5)), abs=1e-12)


def test_a_lit_floor_counts_the_breaks_missing_light_on_the_step_to_it():
    # the edge lies half way from the panel's level to the floor's: with the floor at
    # 20 % of the panel the step is 0.8 of the panel's light and the same missing light
    # moves the edge 1 / 0.8 as far
    e = EdgeBreak("round", 0.1)
    assert e.optical_offset_on_step_mm(1.0) == e.optical_offset_mm
    assert e.optical_offset_on_step_mm(math.nan) == e.optical_offset_mm
    assert e.optical_offset_on_step_mm(0.8) == pytest.approx(e.optical_offset_mm / 0.8, rel=1e-12)
    assert EdgeBreak().optical_offset_on_step_mm(0.5) == 0.0
    with pytest.raises(ValueError):
        e.optical_offset_on_step_mm(0.0)  # no step: no edge to read


@pytest.mark.parametrize(
    "kwargs",
    [
        {"kind": "fillet", "size_mm": 0.1},
        {"kind": "round", "size_mm": -0.1},
        {"kind": "round", "size_mm": 3.0},
        {"kind": "sharp", "size_mm": 0.1},
    ],
)
def test_a_bad_edge_break_is_refused(kwargs):
    with pytest.raises(ValueError):
        EdgeBreak(**kwargs)


@pytest.mark.parametrize(
    "world,edge", [("curved-skin", EdgeBreak("round", 0.15)), ("curve", EdgeBreak("chamfer", 0.1))]
)
def test_thedeclared_edge_break_reads_the_gap_wall_to_wall(head, render_frame, seam_pose, world, edge):
    # ideal frames (no noise, no calibration error): the optical gap is wider
    # than the walls' by 2 x the offset (0.064 mm for R0.15, 0.059 mm for C0.1);
    # declared, the mean error over a dozen crossings is the edge finder's own
    # (spread ~0.016 mm a crossing on ideal frames: ~0.005 mm on the mean of
    # 12) plus what the renderer's broken edges leave of the first-order
    # figure (they widen the gap by ~92 % of it: up to 0.006 mm less), inside
    # 0.015 mm
    errors_raw, errors = [], []
    for i, (s, askew, off) in enumerate(
        [(300, 12, 20), (500, -25, -35), (700, 30, 40), (900, -8, 5), (1100, 20, -50), (1300, -35, 25)]
    ):
        img, truth, _ = render_frame(world, seam_pose(world, s, askew, off), "ideal", i)
        raw, declared = measure(img, head), measure(img, head, edge_break=edge)
        for sr, sd in zip(raw.seams, declared.seams, strict=True):
            for cr, cd in zip(sr.crossings, sd.crossings, strict=True):
                if cr.gap_mm is None:
                    continue
                # the model changes the gap and nothing else: by twice the offset, the dark
                # line's part by twice the offset over its contrast (ideal frames: a black
                # floor, the contrast above 0.95 where only the blur lifts the floor)
                shift = cr.gap_mm - cd.gap_mm
                assert 2 * edge.optical_offset_mm - 1e-12 <= shift <= 2 * edge.optical_offset_mm / 0.95
                assert (cd.y_mm, cd.flush_mm, cd.width_along_mm) == (cr.y_mm, cr.flush_mm, cr.width_along_mm)
                t = truth.crossing_near(cr.stripe, cr.y_mm)
                errors_raw.append(cr.gap_mm - t.gap_mm)
                errors.append(cd.gap_mm - t.gap_mm)
    assert len(errors) >= 10
    assert np.mean(errors_raw) > 0.04  # the undeclared break reads wide
    assert abs(np.mean(errors)) < 0.015


@pytest.mark.parametrize(
    "spec, want",
    [
        ("sharp", EdgeBreak()),
        ("R0.1", EdgeBreak("round", 0.1)),
        ("c0.25", EdgeBreak("chamfer", 0.25)),
        (" R0.15 ", EdgeBreak("round", 0.15)),
    ],
)
def test_edge_break_from_a_drawing_callout(spec, want):
    assert EdgeBreak.parse(spec) == want
    assert EdgeBreak.parse(str(want)) == want  # the callout round-trips


@pytest.mark.parametrize("spec", ["", "R", "Rx", "R-1", "C0", "Q0.1", "R3", "nan", "Rnan"])
def test_edge_break_callout_refused_with_what_is_expected(spec):
    with pytest.raises(ValueError, match="edge break"):
        EdgeBreak.parse(spec)


def test_a_zero_width_finish_is_a_sharp_edge_for_the_run():
    """A world file may declare ``round`` of 0 mm; the run takes it as sharp, whose callout replays."""
    from dataclasses import replace

    from seamtrack.assembly import declared_edge_break
    from seamtrack.sim.world import EdgeProfile
    from seamtrack.sim.world_file import load_world

    world = load_world("straight")
    flat = replace(world, seams=tuple(replace(s, edge=EdgeProfile("round", 0.0)) for s in world.seams))
    assert declared_edge_break(flat) == EdgeBreak()
    assert str(declared_edge_break(world)) in (
        "sharp",
        f"R{world.seams[0].edge.size_mm!r}",
        f"C{world.seams[0].edge.size_mm!r}",
    )
    with pytest.raises(ValueError, match="needs a size"):
        EdgeBreak("round", 0.0)


def test_an_edge_break_callout_carries_its_tolerance_onto_the_gap():
    import math

    from seamtrack.vision import EdgeBreak

    eb = EdgeBreak.parse("R0.1±0.04")
    assert (eb.kind, eb.size_mm, eb.tolerance_mm) == ("round", 0.1, 0.04)
    assert EdgeBreak.parse("C0.2+-0.05").tolerance_mm == 0.05
    # both optical edges move by (1 - pi/4) of the radius's tolerance
    assert eb.gap_tolerance_mm == pytest.approx(2 * (1 - math.pi / 4) * 0.04)
    # undeclared: half the size
    assert EdgeBreak.parse("R0.1").gap_tolerance_mm == pytest.approx(2 * (1 - math.pi / 4) * 0.05)
    assert EdgeBreak().gap_tolerance_mm == 0.0
    with pytest.raises(ValueError, match="tolerance"):
        EdgeBreak.parse("R0.1±x")
