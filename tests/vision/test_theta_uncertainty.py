"""The stated uncertainty of a seam's direction where it rests on two stripes' crossings."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from seamtrack.geometry import Pose2
from seamtrack.vision import measure


def test_a_direction_through_two_crossings_states_an_uncertainty_its_scatter_bears_out(head):
    # stripes alone (the ambient light filtered out): theta is the line through the crossings 5 mm
    # apart, and theta_u (from the edges' uncertainties) should be its actual scatter's size. Each
    # frame its own noise and calibration residuals. Over n = 24 frames the z-scores' standard
    # deviation has a relative standard error of 1 / sqrt(2 n) = 14 %: 0.6-1.6 is well over 3 of it.
    from seamtrack.sim.noise import realize
    from seamtrack.sim.render import Renderer
    from seamtrack.sim.truth import truth_at
    from seamtrack.sim.world_file import load_world

    world = load_world("straight")
    rng = np.random.default_rng(11)
    z = []
    for i in range(24):
        prof = realize("realistic", 500 + i)
        prof = replace(prof, ambient=prof.ambient * 0.02)
        renderer = Renderer(world, head, prof, 500 + i)
        pose = Pose2(300.0 + 1200.0 * rng.random(), rng.uniform(-2.0, 2.0), math.radians(rng.uniform(-3.0, 3.0)))
        truth = truth_at(world, head, pose)
        for line in measure(renderer.render(pose), head).seams:
            if line.theta_source == "stripes" and line.theta is not None:
                assert math.isfinite(line.theta_u) and line.theta_u > 0
                err = (line.theta - truth.seams[0].theta + math.pi / 2) % math.pi - math.pi / 2
                z.append(err / line.theta_u)
    assert len(z) >= 20
    assert 0.6 < float(np.std(z)) < 1.6
    assert abs(float(np.mean(z))) < 3.0 / math.sqrt(len(z))  # no bias beyond chance
