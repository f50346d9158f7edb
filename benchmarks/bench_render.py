"""Render speed: one full-resolution frame on one core, for each built-in world.

Prints JSON. The figure is the median wall time of a frame rendered with the
`realistic` profile at poses along each world's seam (OpenCV held to one
thread; NumPy's element-wise work is single-threaded anyway).

    python benchmarks/bench_render.py [--frames N]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time

import cv2
import numpy as np

from seamtrack.geometry import Pose2
from seamtrack.sensor import reference_head
from seamtrack.sim.render import Motion, Renderer
from seamtrack.sim.world_file import builtin_worlds, load_world


def poses_along(world, n):
    if not world.seams:
        return [world.start] * n
    seam = world.seams[0]
    out = []
    for s in np.linspace(50.0, seam.length - 50.0, n):
        p, t = seam.point_at(s), seam.tangent_at(s)
        yaw = math.atan2(t[1], t[0])
        # O sits 67.5 mm behind the stripes: put the stripes on the seam
        out.append(Pose2(p[0] - 67.5 * t[0], p[1] - 67.5 * t[1], yaw))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=40)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    head = reference_head()
    result = {
        "benchmark": "render",
        "frame": f"{head.camera.width}x{head.camera.height}",
        "noise": "realistic",
        "threads": 1,
        "machine": platform.processor() or platform.machine(),
        "worlds": {},
    }
    worst = 0.0
    for name in builtin_worlds():
        world = load_world(name)
        r = Renderer(world, head, "realistic", seed=1)
        poses = poses_along(world, args.frames)
        r.render(poses[0])  # warm caches (rays, texture)
        times = []
        for i, pose in enumerate(poses):
            t0 = time.perf_counter()
            r.render(pose, motion=Motion(vx=150.0) if i % 2 else None)
            times.append(time.perf_counter() - t0)
        ms = np.array(times) * 1000
        result["worlds"][name] = {
            "median_ms": round(float(np.median(ms)), 2),
            "p95_ms": round(float(np.percentile(ms, 95)), 2),
        }
        worst = max(worst, float(np.median(ms)))
    result["worst_median_ms"] = round(worst, 2)
    result["bound_ms"] = 50.0
    result["within_bound"] = worst <= 50.0
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
