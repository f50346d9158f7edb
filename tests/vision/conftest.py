"""Shared helpers for the vision tests: rendered frames with their ground truth.

The tests may use the simulator (that is where ground truth lives); the
vision package itself never does.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest

from seamtrack.geometry import Pose2
from seamtrack.sensor import reference_head


@pytest.fixture(scope="session")
def head():
    return reference_head()


@lru_cache(maxsize=64)
def _world(name):
    from seamtrack.sim.world_file import load_world

    return load_world(name)


def pose_on_seam(world_name: str, s_mm: float, askew_deg: float, offset_mm: float, x_mm: float = 70.0) -> Pose2:
    """A robot pose whose line x = x_mm (base) meets the world's first seam at arc
    length s_mm, the seam offset_mm to the robot's left there, the robot turned
    askew_deg from the seam's direction."""
    seam = _world(world_name).seams[0]
    p = seam.point_at(s_mm)
    t = seam.tangent_at(s_mm)
    yaw = math.atan2(t[1], t[0]) + math.radians(askew_deg)
    h = np.array([math.cos(yaw), math.sin(yaw)])
    left = np.array([-h[1], h[0]])
    o = p - x_mm * h - offset_mm * left
    return Pose2(float(o[0]), float(o[1]), yaw)


@lru_cache(maxsize=64)
def frame(world_name: str, pose: Pose2, noise: str = "realistic", seed: int = 0):
    """(image, truth, renderer) for one pose."""
    from seamtrack.sim.render import Renderer
    from seamtrack.sim.truth import truth_at

    world = _world(world_name)
    r = Renderer(world, reference_head(), noise, seed=seed)
    img = r.render(pose)
    img.setflags(write=False)
    return img, truth_at(world, r.true_head, pose), r


@pytest.fixture(scope="session")
def render_frame():
    return frame


@pytest.fixture(scope="session")
def seam_pose():
    return pose_on_seam
