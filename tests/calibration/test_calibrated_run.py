"""A run with a calibrated head (numbers against the driving direction) and no true head given:
the simulated robot is built as that head says, in its body frame, not turned by its creep."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from seamtrack.robot.config import load_robot_config
from seamtrack.sensor import reference_head
from seamtrack.sim.noise import perturb_head, realize
from seamtrack.sim.rig import build_sim_rig
from seamtrack.sim.truth import head_in_drive_frame
from seamtrack.sim.world_file import load_world

SEED = 4


def _same(a, b) -> bool:
    return bool(
        np.allclose(a.T_base_cam.R, b.T_base_cam.R, atol=1e-12)
        and np.allclose(a.T_base_cam.t, b.T_base_cam.t, atol=1e-9)
        and all(math.isclose(p.yaw, q.yaw, abs_tol=1e-12) for p, q in zip(a.lasers, b.lasers, strict=True))
    )


def test_a_driving_frame_head_renders_through_the_body_it_describes():
    calibrated = replace(reference_head(), base_frame="driving")
    with build_sim_rig(load_world("straight"), calibrated, load_robot_config(None), seed=SEED) as rig:
        true = rig.renderer.true_head
        creep = rig.plant.drive_direction
    assert abs(creep) > 1e-5  # this robot's rollers do creep: the test would not see a wrong frame otherwise
    assert true.base_frame == "body"
    # turned into the robot's driving frame, the built head is the calibrated one off by the
    # profile's calibration residuals, as for a head in the body frame
    assert _same(head_in_drive_frame(true, creep), perturb_head(calibrated, realize("realistic", SEED), SEED))


def test_a_body_frame_head_is_rendered_as_before():
    head = reference_head()
    with build_sim_rig(load_world("straight"), head, load_robot_config(None), seed=SEED) as rig:
        true = rig.renderer.true_head
    assert _same(true, perturb_head(head, realize("realistic", SEED), SEED))
