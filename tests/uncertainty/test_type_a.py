"""The vision's Type A uncertainties predict the scatter of repeated readings of one spot.

One pose on a straight seam, rendered with the realistic profile under 24
seeds (each its own speckle, shot and read noise) and no calibration error
(the true head is the calibrated one): the readings' scatter is then the
single-frame noise alone, which the Type A standard uncertainties claim to be.

The gap is checked on the stripes alone (``use_ambient=False``: its Type A is
the two edges' localisation, all of which changes from frame to frame). With
the ambient image the vision combines the stripe's gap with the dark line's
width over 12 mm of seam; that reading's Type A is the stations' scatter over
the 12 mm, which holds the gap's real variation along the seam and the paint's
texture as well as the frame's noise. Repeated frames of one spot share that
structure, so their scatter is smaller than its u (it is an uncertainty of the
gap *at the crossing*, which the 12 mm median stands for); it is held to never
understate the scatter.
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
    out: dict[bool, list] = {True: [], False: []}
    for seed in range(24):
        r = Renderer(world, head, "realistic", seed, true_head=head)
        image = r.render(pose)
        for use_ambient in (True, False):
            m = measure(image, head, edge_break="R0.1", use_ambient=use_ambient)
            cs = [c for sl in m.seams for c in sl.crossings if c.stripe == "b" and c.gap_u is not None]
            if cs:
                out[use_ambient].append(cs[0])
    return out


def _scatter_over_type_a(readings, quantity: str) -> float:
    """The sample std of the readings of ``quantity`` over the median of their Type A u."""
    assert len(readings) >= 20
    spread = float(np.std([getattr(c, f"{quantity}_mm") for c in readings], ddof=1))
    u = float(np.median([getattr(c, f"{quantity}_u").part("A") for c in readings]))
    return spread / u


# a sample std of 20+ readings lies within 0.7-1.3 of the true one at 2 sigma
def test_the_flush_scatter_is_what_its_type_a_says(repeated):
    assert 0.6 < _scatter_over_type_a(repeated[True], "flush") < 1.5


def test_the_gap_scatter_is_what_its_type_a_says(repeated):
    assert 0.6 < _scatter_over_type_a(repeated[False], "gap") < 1.5


def test_the_combined_gap_never_understates_the_scatter(repeated):
    assert _scatter_over_type_a(repeated[True], "gap") < 1.5
