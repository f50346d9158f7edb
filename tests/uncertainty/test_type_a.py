"""The vision's Type A uncertainties predict the scatter of repeated readings of one spot.

One pose on a straight seam, rendered with the realistic profile under 24
seeds (each its own speckle, shot and read noise) and no calibration error
(the true head is the calibrated one): the readings' scatter is then the
single-frame noise alone, which the Type A standard uncertainties claim to be.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from seamtrack.geometry import Pose2
from seamtrack.sensor.config import load_sensor_config
from seamtrack.sim.render import Renderer
from seamtrack.sim.world_file import load_world
from seamtrack.vision import measure


@pytest.fixture(scope="module")
def repeated():
    world = load_world("straight")
    head = load_sensor_config(None)
    seam = world.seams[0]
    s = 0.5 * seam.length
    p, t = seam.point_at(s), seam.tangent_at(s)
    yaw = math.atan2(t[1], t[0]) + math.radians(5.0)
    o = np.asarray(p) - 67.5 * np.array([math.cos(yaw), math.sin(yaw)])
    pose = Pose2(float(o[0]), float(o[1]), yaw)
    out = []
    for seed in range(24):
        r = Renderer(world, head, "realistic", seed, true_head=head)
        m = measure(r.render(pose), head, edge_break="R0.1")
        cs = [c for sl in m.seams for c in sl.crossings if c.stripe == "b" and c.gap_u is not None]
        if cs:
            out.append(cs[0])
    return out


def test_the_flush_scatter_is_what_its_type_a_says(repeated):
    assert len(repeated) >= 20
    spread = float(np.std([c.flush_mm for c in repeated], ddof=1))
    u = float(np.median([c.flush_u.part("A") for c in repeated]))
    # a sample std of 20+ readings lies within 0.7-1.3 of the true one at 2 sigma
    assert 0.6 < spread / u < 1.5


def test_the_gap_scatter_is_what_its_type_a_says(repeated):
    spread = float(np.std([c.gap_mm for c in repeated], ddof=1))
    u = float(np.median([c.gap_u.part("A") for c in repeated]))
    assert 0.6 < spread / u < 1.5
