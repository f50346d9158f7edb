"""The pixels' phase against an edge: the model (vision.edge_sampling) and what
rendered frames at sub-pixel offsets show."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seamtrack.geometry import Pose2
from seamtrack.sensor import reference_head
from seamtrack.sim.render import Renderer
from seamtrack.sim.truth import truth_at
from seamtrack.sim.world_file import load_world
from seamtrack.vision import EdgeBreak, measure
from seamtrack.vision.edge_sampling import blur_from_step, crossing_phase_u_px, phase_rms_px


def test_a_sharper_edge_is_more_sensitive_to_the_phase():
    # linear interpolation between samples is exact on a straight ramp: the more the
    # blur makes the edge one, the smaller the error; a sharp edge's reaches ~0.05 px RMS
    rms = [phase_rms_px(s) for s in (0.2, 0.4, 0.6, 0.9, 1.5)]
    assert all(a > b for a, b in zip(rms, rms[1:], strict=False))
    assert 0.03 < rms[0] < 0.08 and rms[-1] < 0.01


def test_the_blur_is_read_back_from_the_edges_step():
    # a blurred edge's step between the samples beside the crossing falls with the blur:
    # the table inverts itself wherever it is monotonic
    from seamtrack.vision.edge_sampling import _SIGMAS_PX, _table

    steps, _ = _table()
    assert np.all(np.diff(steps) < 0)
    for s, q in zip(_SIGMAS_PX, steps, strict=True):
        assert blur_from_step(q) == pytest.approx(s, rel=1e-6)
    assert math.isnan(crossing_phase_u_px(math.nan))


def test_the_dark_lines_width_varies_with_the_pixels_phase_as_the_model_says():
    # noise-free frames of one straight seam held along the pixel grid, the robot moved
    # sideways by fractions of a pixel: every station shares the phase, so the ambient
    # gap's error follows it; its RMS over one pixel of offsets is the model's u for
    # the edges the image shows. The two edges' phases are locked here (one gap
    # width), the model takes them independent: the RMS lies between 0 and sqrt(2)
    # times the model's per-width u, so the bound is a factor 1.6 either way.
    head = reference_head()
    world = load_world("straight")
    edge = EdgeBreak("round", 0.1)
    seam = world.seams[0]
    s0 = 700.0
    p, h = seam.point_at(s0), seam.tangent_at(s0)
    left = np.array([-h[1], h[0]])
    yaw = math.atan2(h[1], h[0])
    errors, model = [], []
    for off in np.arange(8) * 0.147 / 8:  # one pixel on the skin in eight steps
        o = p - head.image_centre_x_mm * h - off * left
        pose = Pose2(float(o[0]), float(o[1]), yaw)
        r = Renderer(world, head, "ideal", seed=1, true_head=head)
        m = measure(r.render(pose), head, edge_break=edge)
        truth = {tc.stripe: tc.gap_mm for ts in truth_at(world, head, pose).seams for tc in ts.crossings}
        cs = [c for line in m.seams for c in line.crossings if c.stripe == "a" and c.gap_mm is not None]
        assert cs and math.isfinite(cs[0].quality.gap_phase_u_mm)
        errors.append(cs[0].gap_mm - truth["a"])
        model.append(cs[0].quality.gap_phase_u_mm)
    e = np.asarray(errors)
    rms = float(np.sqrt(np.mean((e - e.mean()) ** 2)))
    assert np.ptp(e) > 0.005  # the phase shows: the test would see a model of zero
    assert rms / float(np.mean(model)) == pytest.approx(1.0, rel=0.6)
