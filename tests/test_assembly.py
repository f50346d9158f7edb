"""The run assembled by the library: determined by its spec, started where it says, ended where it says."""

from __future__ import annotations

import csv
import itertools
import math

import numpy as np
import pytest

from seamtrack.assembly import RunSetupError, RunSpec, run
from seamtrack.evaluate import evaluate_pose
from seamtrack.sim.rig import start_near_seam
from seamtrack.sim.world_file import load_world

TIMING_COLUMNS = ("vision_ms", "control_ms")  # wall-clock figures: the only columns a re-run may change


def _rows(path):
    with path.open(newline="", encoding="utf-8") as fh:
        return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in csv.DictReader(fh)]


def test_the_same_spec_gives_the_same_images_csv(tmp_path):
    spec = {
        "world": "straight",
        "controller": "stepwise",
        "seed": 4,
        "max_images": 4,
        "record": False,
        "write_log": False,
    }
    a = run(RunSpec(**spec, out_dir=tmp_path / "a"))
    b = run(RunSpec(**spec, out_dir=tmp_path / "b"))
    assert _rows(tmp_path / "a" / "images.csv") == _rows(tmp_path / "b" / "images.csv")
    assert len(_rows(tmp_path / "a" / "images.csv")) == 4
    sa, sb = a.summary_json(), b.summary_json()
    sa.pop("wall_time_s"), sb.pop("wall_time_s")
    assert sa == sb


@pytest.mark.parametrize("world_name", ["paper-sawtooth", "straight", "curve"])
@pytest.mark.parametrize("offset_mm, yaw_deg", [(0.0, 0.0), (-60.0, 45.0), (35.0, -20.0)])
def test_a_start_relative_to_the_seam_is_that_far_off_and_askew(world_name, offset_mm, yaw_deg):
    world = load_world(world_name)
    pose = start_near_seam(world, offset_mm, math.radians(yaw_deg))
    e = evaluate_pose(world, pose, 70.0)
    f = world.seam_field(np.array([pose.x], np.float32), np.array([pose.y], np.float32))
    # the seam field is float32: coordinates of ~2000 mm carry ~1e-4 mm; 0.01 mm is ample
    assert float(f.distance[0]) == pytest.approx(offset_mm, abs=0.01)
    # the heading is measured against the leg's direction where O is, the same leg the start was put on
    assert math.degrees(e.angle_error) == pytest.approx(yaw_deg, abs=1e-3)


def test_a_partial_lap_ends_once_that_much_seam_is_done():
    limit = 120.0
    out = run(
        RunSpec(
            world="straight",
            controller="stepwise",
            seed=1,
            max_seam_mm=limit,
            max_time_s=60,
            write_folder=False,
            record=False,
            write_log=False,
        )
    )
    assert out.result.ended == "limit" and out.result.reason.startswith("partial lap")
    s = [r.truth.pose.x for r in out.result.records]  # the straight seam runs along +x from x = 0
    done = s[-1] - s[0]
    # at least the limit; less than the limit plus the last step (a 50 mm sample and the
    # sideways/turn adjustment around it, which moves O along the seam by far less than a step)
    assert limit <= done < limit + 60.0
    assert all(b - a < limit for a, b in itertools.pairwise(s))


def test_a_bad_spec_is_a_one_line_setup_error():
    with pytest.raises(RunSetupError, match="controller"):
        RunSpec(controller="pid")
    with pytest.raises(RunSetupError, match="unknown world"):
        run(RunSpec(world="nowhere", write_folder=False, record=False, write_log=False))
    with pytest.raises(RunSetupError, match="max_seam_mm"):
        RunSpec(camera="folder:x", base="serial:/dev/null", max_seam_mm=10)


def test_seam_progress_counts_along_the_seam_and_back_and_round_a_closed_one():
    from seamtrack.evaluate import SeamProgress, acquired_at
    from seamtrack.geometry import Pose2

    straight = load_world("straight")  # one seam along +x from (0, 0) to (2000, 0)
    p = SeamProgress(straight)
    for x in (100.0, 150.0, 130.0, 400.0):
        p.update(Pose2(x, 20.0, 0.0))
    assert p.mm == pytest.approx(300.0, abs=1e-3)  # +50 -20 +270: back counts back, the offset does not count
    # O 20 mm off is not on the seam; 3 mm off and 2 degrees askew is
    poses = [Pose2(100.0, 20.0, 0.0), Pose2(160.0, 3.0, math.radians(2.0))]
    assert acquired_at(straight, poses, 70.0) == pytest.approx(60.0, abs=1e-3)
    assert acquired_at(straight, poses[:1], 70.0) is None
    loop = load_world("paper-sawtooth")  # closed: passing the start point goes on counting
    seam = loop.seams[0]
    q = SeamProgress(loop)
    for s in (seam.length - 30.0, seam.length - 5.0, 20.0):
        xy = seam.point_at(s)
        q.update(Pose2(float(xy[0]), float(xy[1]), 0.0))
    assert q.mm == pytest.approx(50.0, abs=1e-2)


def test_the_continuous_trackers_clock_ticks_at_the_cameras_frame_rate(monkeypatch):
    # the tracker counts time in pictures (a next leg fades after a second, a turn is braked one frame
    # period ahead): at 60 frames a second its frame period must be the camera's 1/60 s, not 25 Hz's
    import seamtrack.assembly as assembly

    made = []
    real = assembly.make_controller

    def spy(*args, **kwargs):
        ctl = real(*args, **kwargs)
        made.append(ctl)
        return ctl

    monkeypatch.setattr(assembly, "make_controller", spy)
    run(
        RunSpec(
            world="straight",
            controller="continuous",
            seed=1,
            frame_rate_hz=60.0,
            max_images=2,
            write_folder=False,
            record=False,
            write_log=False,
        )
    )
    assert made and made[0].p.frame_period_s == pytest.approx(1.0 / 60.0)


def test_a_clock_skew_without_the_picture_timing_is_refused():
    # the skew is an offset between the picture's clock and the odometry's: nothing without the timing model
    with pytest.raises(RunSetupError, match="clock_skew_ms: needs frame_timing"):
        RunSpec(world="straight", clock_skew_ms=5.0)
    assert RunSpec(world="straight", frame_timing=True, clock_skew_ms=5.0).clock_skew_ms == 5.0
