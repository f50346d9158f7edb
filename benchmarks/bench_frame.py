"""Vision + control time per frame, on one core, on the frames a tracking run sees.

Usage::

    python benchmarks/bench_frame.py [--world W] [--noise P] [--seed S] [--frames N] [--repeat R]
        [--cache DIR] [--profile]

A continuous run (the simulator: ``--world``, ``--noise``, ``--seed``) is
driven for ``--frames`` images and its frames and odometry poses are kept
(in ``--cache``, reused by later calls with the same settings). They are then
replayed ``--repeat`` times through ``vision.measure`` and a fresh continuous
controller, the process pinned to one CPU and OpenCV to one thread, as the
robot's per-frame budget is counted (DESIGN.md: a Jetson-class board runs
several ARM cores, each 2-3x slower than one here). Each frame's time is the
least over the repeats (what the code costs, with the machine's other load
taken out as far as it can be); the first repeat's figures are given too.

Prints one JSON object: per frame, vision, control and their sum (p50, p95,
max, ms) in wall time and in the thread's CPU time (``*_cpu``: on a loaded
machine the wall time holds the waits for a core, the CPU time far less), the
vision's stages (stripes, profiles, crossings, lines; wall), and with
``--profile`` the functions that take the most CPU time (cProfile, cumulative).
"""

from __future__ import annotations

import argparse
import cProfile
import functools
import json
import os
import pstats
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from seamtrack import assembly
from seamtrack.geometry import Pose2
from seamtrack.mission import MissionParams, run_mission
from seamtrack.robot.config import load_robot_config
from seamtrack.sensor import reference_head
from seamtrack.sim.rig import build_sim_rig
from seamtrack.sim.world_file import load_world
from seamtrack.vision import measure


def record_run(world_name: str, noise: str, seed: int, n: int, cache: Path) -> list[tuple[np.ndarray, Pose2]]:
    """The first ``n`` frames of a continuous run and the odometry pose each was measured with."""
    tag = cache / f"{world_name}-{noise}-s{seed}-n{n}"
    index = tag / "poses.json"
    if index.exists():
        poses = json.loads(index.read_text())
        return [(cv2.imread(str(tag / f"{k:05d}.png"), cv2.IMREAD_UNCHANGED), Pose2(*p)) for k, p in enumerate(poses)]
    head, robot, world = reference_head(), load_robot_config(None), load_world(world_name)
    rig = build_sim_rig(world, head, robot, noise=noise, seed=seed)
    closed = bool(world.seams and world.seams[0].closed)
    ctl = assembly.make_controller("continuous", head, closed, robot.limits, odometry=robot.odometry)
    frames: list[tuple[np.ndarray, Pose2]] = []
    edge = assembly.declared_edge_break(world)
    try:
        run_mission(
            rig.camera,
            rig.base,
            ctl,
            head,
            params=MissionParams(max_images=n),
            measure_fn=functools.partial(measure, edge_break=edge) if edge else measure,
            on_frame=lambda rec, frame: frames.append((frame.image.copy(), rec.odometry.pose)),
        )
    finally:
        rig.close()
    tag.mkdir(parents=True, exist_ok=True)
    for k, (img, _) in enumerate(frames):
        cv2.imwrite(str(tag / f"{k:05d}.png"), img)
    index.write_text(json.dumps([[p.x, p.y, p.yaw] for _, p in frames]))
    return frames


def replay(frames, head, edge, closed: bool, limits) -> dict[str, np.ndarray]:
    """One pass of vision + a fresh controller over the frames: each frame's times (ms)."""
    ctl = assembly.make_controller("continuous", head, closed, limits)
    keys = ("vision", "control", "vision_cpu", "control_cpu", "stripes", "profiles", "crossings", "lines")
    out = {k: np.empty(len(frames)) for k in keys}
    cpu = time.thread_time
    for k, (img, pose) in enumerate(frames):
        c0, t0 = cpu(), time.perf_counter()
        m = measure(img, head, edge_break=edge)
        c1, t1 = cpu(), time.perf_counter()
        ctl.decide(m, pose)
        c2, t2 = cpu(), time.perf_counter()
        out["vision"][k], out["control"][k] = (t1 - t0) * 1e3, (t2 - t1) * 1e3
        out["vision_cpu"][k], out["control_cpu"][k] = (c1 - c0) * 1e3, (c2 - c1) * 1e3
        for stage in ("stripes", "profiles", "crossings", "lines"):
            out[stage][k] = getattr(m.timing, stage) * 1e3
    out["total"] = out["vision"] + out["control"]
    out["total_cpu"] = out["vision_cpu"] + out["control_cpu"]
    return out


def figures(t: dict[str, np.ndarray]) -> dict:
    return {
        k: {
            "p50": round(float(np.percentile(v, 50)), 3),
            "p95": round(float(np.percentile(v, 95)), 3),
            "max": round(float(v.max()), 3),
        }
        for k, v in t.items()
    }


def cpu_profile(fn, *args, frames_run: int, top: int) -> list[dict]:
    """The ``top`` functions by cumulative CPU time (cProfile on the thread's clock) of
    ``fn(*args)``, a pass over ``frames_run`` frames: ms a frame, own and cumulative,
    and calls a frame."""
    prof = cProfile.Profile(time.thread_time)
    prof.runcall(fn, *args)
    rows = sorted(pstats.Stats(prof).stats.items(), key=lambda kv: -kv[1][3])[:top]  # type: ignore[attr-defined]
    per = 1e3 / frames_run
    return [
        {
            "function": f"{Path(f[0]).name}:{f[1]}:{f[2]}",
            "own": round(v[2] * per, 3),
            "cumulative": round(v[3] * per, 3),
            "calls_per_frame": round(v[1] / frames_run, 1),
        }
        for f, v in rows
    ]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="paper-sawtooth")
    ap.add_argument("--noise", default="realistic")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cache", type=Path, default=Path("/tmp/seamtrack-bench-frame"))
    ap.add_argument("--profile", action="store_true", help="also list the functions that take the most time")
    args = ap.parse_args(argv)
    frames = record_run(args.world, args.noise, args.seed, args.frames, args.cache)
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    cv2.setNumThreads(1)
    head, robot, world = reference_head(), load_robot_config(None), load_world(args.world)
    closed = bool(world.seams and world.seams[0].closed)
    edge = assembly.declared_edge_break(world) or "sharp"
    passes = [replay(frames, head, edge, closed, robot.limits) for _ in range(args.repeat)]
    least = {k: np.min([p[k] for p in passes], axis=0) for k in passes[0]}
    out = {
        "frames": len(frames),
        "world": args.world,
        "noise": args.noise,
        "seed": args.seed,
        "repeat": args.repeat,
        "cpu": sorted(os.sched_getaffinity(0)),
        "ms_least_over_repeats": figures(least),
        "ms_first_repeat": figures(passes[0]),
    }
    if args.profile:
        out["profile_ms_per_frame"] = cpu_profile(
            replay, frames, head, edge, closed, robot.limits, frames_run=len(frames), top=40
        )
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
