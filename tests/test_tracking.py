"""The continuous tracker inside a mission: rendered images, the vision, the slipping base.

The default suite runs it round a small closed seam with four right-angle
corners (a world file written here); the slow tests hold it to the README's
bounds on the reference piece. The bounds are the README's straight-run
figures for the continuous tracker (position within 1 mm at the image centre
and at O, heading within 0.5°), which hold on every seed of the reference
benchmark; they are set by the stripes' noise and the slip the odometry has
to bridge between pictures, not by this test's world.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from seamtrack.control.continuous import ContinuousController, ContinuousParams
from seamtrack.mission import MissionParams, RunResult, run_mission
from seamtrack.robot.config import load_robot_config
from seamtrack.sensor.config import load_sensor_config
from seamtrack.sim.rig import build_sim_rig
from seamtrack.sim.world_file import load_world
from seamtrack.summary import RunMeta, summarize

HEAD = load_sensor_config(None)
ROBOT = load_robot_config(None)

# README, continuous tracker on straight runs (the bounds the reference benchmark holds)
POS_MAX_MM, POS_RMS_MM = 1.0, 0.3
ANG_MAX_DEG, ANG_RMS_DEG = 0.5, 0.2
COVERAGE_MIN = 0.97
# a search image "at a corner": O within this of a sharp corner (as the tracking benchmark counts them)
CORNER_RADIUS_MM = 100.0

# A 300 x 200 mm rectangle, once round anticlockwise from its bottom edge: four 90° corners; the
# 300 mm legs are long enough for straight-run images (O 100 mm from both ends of a leg).
# Placed 3 mm off the seam and 4° askew, as a robot set down by hand.
SMALL_LOOP = """
name = "small-loop"
description = "A 300 x 200 mm rectangular closed seam: four right-angle corners."

[skin]
kind = "flat"
extent_mm = [-250.0, -250.0, 550.0, 450.0]

[[seam]]
name = "loop"
points_mm = [[0.0, 0.0], [300.0, 0.0], [300.0, 200.0], [0.0, 200.0]]
closed = true
edge = "round"
edge_mm = 0.1
[seam.gap_mm]
mean = 1.0
variation = [[0.2, 300.0, 20.0]]
[seam.flush_mm]
mean = 0.1
variation = [[0.08, 400.0, 0.0]]

[start]
x_mm = 100.0
y_mm = 3.0
yaw_deg = 4.0
"""


def _run(world, seed: int, *, controller=None, max_images: int = 20000) -> RunResult:
    closed = bool(world.seams and world.seams[0].closed)
    ctl = controller or ContinuousController(ContinuousParams.from_head(HEAD, ROBOT.limits, closed_seam=closed))
    with build_sim_rig(world, HEAD, ROBOT, noise="realistic", seed=seed) as rig:
        return run_mission(rig.camera, rig.base, ctl, HEAD, params=MissionParams(max_images=max_images),
                           observer=rig.observer)


def _searches_at_corners(world, result: RunResult) -> int:
    corners = [c[1] for s in world.seams for c in s.corners]
    return sum(1 for r in result.records if r.decision.search and r.truth is not None
               and min(math.dist(r.truth.pose.xy, c) for c in corners) <= CORNER_RADIUS_MM)


def test_continuous_tracker_goes_once_round_a_small_loop_on_the_seam(tmp_path: Path):
    path = tmp_path / "small-loop.toml"
    path.write_text(SMALL_LOOP, encoding="utf-8")
    world = load_world(path)
    # once round is 1 m at 150 mm/s plus four turns of ~2 s: ~16 s, ~400 pictures; the limit stops a runaway
    result = _run(world, seed=1, max_images=1200)
    s = summarize(result, RunMeta(world.name, "continuous", "realistic", 1, HEAD.image_centre_x_mm), world)
    assert result.ended == "finished", result.reason
    assert s["corners"] == {"total": 4, "passed": 4}
    assert s["searches"] == 0  # every corner seen and located before O got there: no blind search
    st = s["straight"]
    assert st["images"] > 20  # the check saw straight runs (about 30: 100 mm of each long leg)
    assert st["position_error_at_o_mm"]["max"] <= POS_MAX_MM  # O on the seam
    assert st["position_error_mm"]["max"] <= POS_MAX_MM
    assert st["angle_error_deg"]["max"] <= ANG_MAX_DEG
    # it went once round: back by the start, having turned through one full turn
    end = result.records[-1].truth.pose
    assert math.dist(end.xy, (100.0, 0.0)) <= 150.0


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_continuous_tracker_holds_the_readme_bounds_on_the_reference_piece(seed: int):
    world = load_world("paper-sawtooth")
    result = _run(world, seed)
    s = summarize(result, RunMeta(world.name, "continuous", "realistic", seed, HEAD.image_centre_x_mm), world)
    assert result.completed, result.reason
    assert s["corners"]["total"] == 9 and s["corners"]["passed"] == 9
    assert _searches_at_corners(world, result) == 0
    st = s["straight"]
    for key in ("position_error_mm", "position_error_at_o_mm"):
        assert st[key]["max"] <= POS_MAX_MM and st[key]["rms"] <= POS_RMS_MM, key
    assert st["angle_error_deg"]["max"] <= ANG_MAX_DEG and st["angle_error_deg"]["rms"] <= ANG_RMS_DEG
    assert s["coverage"]["fraction"] >= COVERAGE_MIN


@pytest.mark.slow
def test_continuous_tracker_takes_at_most_a_third_of_the_stepwise_time_on_the_reference_piece():
    from seamtrack.control.stepwise import StepwiseController, StepwiseParams

    world = load_world("paper-sawtooth")
    cont = _run(world, 1)
    step = _run(world, 1, controller=StepwiseController(StepwiseParams(b_mm=HEAD.image_centre_x_mm)))
    assert cont.completed and step.completed
    assert cont.sim_time_s <= step.sim_time_s / 3.0
