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
        return run_mission(
            rig.camera, rig.base, ctl, HEAD, params=MissionParams(max_images=max_images), observer=rig.observer
        )


def _searches_at_corners(world, result: RunResult) -> int:
    corners = [c[1] for s in world.seams for c in s.corners]
    return sum(
        1
        for r in result.records
        if r.decision.search
        and r.truth is not None
        and min(math.dist(r.truth.pose.xy, c) for c in corners) <= CORNER_RADIUS_MM
    )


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


# A 400 mm straight open seam, for its two ends: where the run starts and where it stops.
SHORT_OPEN = """
name = "short-open"
description = "A 400 mm straight open seam on a flat skin."

[skin]
kind = "flat"
extent_mm = [-300.0, -300.0, 700.0, 300.0]

[[seam]]
name = "s1"
points_mm = [[0.0, 0.0], [400.0, 0.0]]
edge = "round"
edge_mm = 0.1
[seam.gap_mm]
mean = 1.0
[seam.flush_mm]
mean = 0.1

[start]
x_mm = 60.0
y_mm = 2.0
yaw_deg = 3.0
"""


def _short_open(tmp_path: Path):
    path = tmp_path / "short-open.toml"
    path.write_text(SHORT_OPEN, encoding="utf-8")
    return load_world(path)


def test_at_an_open_seams_end_the_run_stops_within_two_seconds(tmp_path: Path):
    # the camera sees the seam stop ahead (the ambient image), then the stripes pass its end and cross
    # nothing: the seam has ended, and the run stops — no search round an end it has seen. Two seconds
    # from the stripes passing the end: the robot's braking from full speed (0.5 s at 300 mm/s^2) and a
    # few pictures to be sure, with a wide margin; the bounded search it replaces took over 13 s
    world = _short_open(tmp_path)
    result = _run(world, seed=1, max_images=250)
    assert result.ended == "finished", result.reason
    assert not any(r.decision.search for r in result.records)
    head_x = min(l.x_mm for l in HEAD.lasers)
    passed = next(r.t_s for r in result.records if r.truth.pose.x + head_x * math.cos(r.truth.pose.yaw) > 400.0)
    assert result.records[-1].t_s - passed <= 2.0
    s = summarize(result, RunMeta(world.name, "continuous", "realistic", 1, HEAD.image_centre_x_mm), world)
    # measured to its end: the seam from where the stripes first met it (O at the start, 60 mm in, plus
    # the stripes' 65-70 mm) to its end, 270 mm, less a reading's 5 mm reach at each end
    assert s["coverage"]["measured_mm"] >= 400.0 - 60.0 - 70.0 - 10.0


def test_started_off_the_seam_and_heading_away_it_finds_the_seam_and_follows_it(tmp_path: Path):
    # 40 mm to the seam's left, heading 30 deg further left: the stripes (65-70 mm ahead, 70 mm to each
    # side) miss the seam; the search turns back towards it, and the tracker lines up and follows it
    from seamtrack.evaluate import acquired_at
    from seamtrack.geometry import Pose2

    world = _short_open(tmp_path)
    closed = False
    ctl = ContinuousController(ContinuousParams.from_head(HEAD, ROBOT.limits, closed_seam=closed))
    start = Pose2(100.0, 40.0, math.radians(30.0))
    with build_sim_rig(world, HEAD, ROBOT, noise="realistic", seed=1, start=start) as rig:
        result = run_mission(
            rig.camera, rig.base, ctl, HEAD, params=MissionParams(max_images=400), observer=rig.observer
        )
    assert result.records[0].measurement.case == "none"  # it did start with nothing in sight
    assert result.ended == "finished", result.reason
    poses = [r.truth.pose for r in result.records]
    at = acquired_at(world, poses, HEAD.image_centre_x_mm)
    assert at is not None and at < 120.0  # on the seam (5 mm, 5 deg) within 120 mm of where it started
