"""Capture, vision and control on separate processes: does it keep up with the camera, and
how long from exposure to command?

Usage::

    python benchmarks/bench_pipeline.py [--rate HZ] [--workers N] [--frames N] [--world W] [--seed S]
        [--cache DIR]

A continuous run's frames and odometry poses (recorded as ``bench_frame.py``
records them, and shared with it through ``--cache``) are played back by a
*camera* process at ``--rate`` frames a second: at each frame's exposure time
it copies the frame into a slot of a shared-memory ring (as a camera's driver
fills a DMA buffer) and announces it. ``--workers`` *vision* processes take
the frames as they come and measure them; the *control* stage (the main
process) puts the measurements back in frame order and runs the continuous
controller on each, which is when its command would go to the base. A frame
whose slot is still being read when the camera comes round again is
dropped, as a camera drops frames the host does not take in time; the ring
holds ``2 * workers + 2`` frames.

Each process is pinned to its own CPU where the machine has enough of them
(on the robot: capture, vision and control on separate ARM cores), and
OpenCV runs one thread in each.

Prints one JSON object: the rate asked and sustained (commands a second over
the run), frames dropped, and the latency from exposure to command (p50, p95,
max, ms) with its parts: waiting for a vision worker, the vision itself,
passing the measurement on and waiting for earlier frames, and the
controller. Timing on a loaded machine: the figures hold the waits for a CPU.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import sys
import time
from multiprocessing import shared_memory
from pathlib import Path

import numpy as np

from bench_frame import record_run
from seamtrack import assembly
from seamtrack.robot.config import load_robot_config
from seamtrack.sensor import reference_head
from seamtrack.sim.world_file import load_world
from seamtrack.vision import measure


def _pin(k: int) -> None:
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) > 1:
        os.sched_setaffinity(0, {cpus[k % len(cpus)]})


def camera(
    shm_name: str, shape, dtype: str, run: tuple, rate: float, slots: int, busy, todo, ready, n_workers: int
) -> None:
    """Plays the recorded run's frames back at ``rate``, once every vision worker is ready:
    frame k is exposed at t0 + k / rate."""
    _pin(0)
    frames = [img for img, _ in record_run(*run)]
    shm = shared_memory.SharedMemory(name=shm_name)
    ring = np.ndarray((slots, *shape), dtype=dtype, buffer=shm.buf)
    try:
        for _ in range(n_workers):
            ready.acquire()
        t0 = time.perf_counter() + 0.2
        for k in range(len(frames)):
            t_exp = t0 + k / rate
            while (now := time.perf_counter()) < t_exp:
                time.sleep(min(t_exp - now, 0.002))
            slot = k % slots
            if busy[slot]:  # still being read: the host did not take it in time
                todo.put(("dropped", k, t_exp))
                continue
            ring[slot] = frames[k]
            busy[slot] = 1
            todo.put(("frame", k, t_exp, slot))
    finally:
        for _ in range(n_workers):
            todo.put(None)
        del ring
        shm.close()


def vision_worker(index: int, shm_name: str, shape, dtype: str, slots: int, busy, todo, done, edge: str, ready) -> None:
    """Measures the frames as they come; sends each measurement on with its times."""
    _pin(1 + index)
    import cv2

    cv2.setNumThreads(1)
    head = reference_head()
    shm = shared_memory.SharedMemory(name=shm_name)
    ring = np.ndarray((slots, *shape), dtype=dtype, buffer=shm.buf)
    try:
        # start-up (imports, the head's stripe bands) is not the pipeline's steady state
        measure(np.zeros(shape, dtype), head, edge_break=edge)
        ready.release()
        while (job := todo.get()) is not None:
            if job[0] == "dropped":
                done.put(job)
                continue
            _, k, t_exp, slot = job
            t_start = time.perf_counter()
            img = ring[slot].copy()
            busy[slot] = 0
            m = measure(img, head, edge_break=edge)
            done.put(("measured", k, t_exp, t_start, time.perf_counter(), m))
    finally:
        done.put(None)
        del ring
        shm.close()


def percentiles(v) -> dict:
    a = np.asarray(v, float)
    if not len(a):
        return {"p50": None, "p95": None, "max": None}
    return {
        "p50": round(float(np.percentile(a, 50)), 2),
        "p95": round(float(np.percentile(a, 95)), 2),
        "max": round(float(a.max()), 2),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=60.0, help="camera frames a second (default 60)")
    ap.add_argument("--workers", type=int, default=2, help="vision processes (default 2)")
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--world", default="paper-sawtooth")
    ap.add_argument("--noise", default="realistic")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--cache", type=Path, default=Path("/tmp/seamtrack-bench-frame"))
    args = ap.parse_args(argv)
    if not (args.rate > 0 and args.workers >= 1):
        print("bench_pipeline: --rate must be positive and --workers at least 1", file=sys.stderr)
        return 2
    n_cpus = len(os.sched_getaffinity(0))
    run = (args.world, args.noise, args.seed, args.frames, args.cache)
    recorded = record_run(*run)
    poses = [pose for _, pose in recorded]
    shape, dtype, itemsize = recorded[0][0].shape, str(recorded[0][0].dtype), recorded[0][0].itemsize
    del recorded
    head, robot, world = reference_head(), load_robot_config(None), load_world(args.world)
    closed = bool(world.seams and world.seams[0].closed)
    edge = str(assembly.declared_edge_break(world) or "sharp")
    ctl = assembly.make_controller("continuous", head, closed, robot.limits, odometry=robot.odometry)

    ctx = mp.get_context("spawn")
    slots = 2 * args.workers + 2
    shm = shared_memory.SharedMemory(create=True, size=int(np.prod(shape)) * itemsize * slots)
    busy = ctx.Array("b", slots, lock=False)
    todo, done, ready = ctx.Queue(), ctx.Queue(), ctx.Semaphore(0)
    workers = [
        ctx.Process(
            target=vision_worker, args=(i, shm.name, shape, dtype, slots, busy, todo, done, edge, ready), daemon=True
        )
        for i in range(args.workers)
    ]
    cam = ctx.Process(
        target=camera,
        args=(shm.name, shape, dtype, run, args.rate, slots, busy, todo, ready, args.workers),
        daemon=True,
    )
    lat, waits, vis, passing, control, dropped = [], [], [], [], [], 0
    t_cmds = []
    try:
        for w in workers:
            w.start()
        cam.start()
        _pin(1 + args.workers)
        pending: dict[int, tuple] = {}
        nxt, finished = 0, 0
        while finished < args.workers:
            item = done.get()
            if item is None:
                finished += 1
                continue
            pending[item[1]] = item
            while nxt in pending:  # commands go out in frame order
                it = pending.pop(nxt)
                nxt += 1
                if it[0] == "dropped":
                    dropped += 1
                    continue
                _, k, t_exp, t_start, t_vis, m = it
                t_ctl = time.perf_counter()
                ctl.decide(m, poses[k])
                t_cmd = time.perf_counter()
                t_cmds.append(t_cmd)
                lat.append((t_cmd - t_exp) * 1e3)
                waits.append((t_start - t_exp) * 1e3)
                vis.append((t_vis - t_start) * 1e3)
                passing.append((t_ctl - t_vis) * 1e3)
                control.append((t_cmd - t_ctl) * 1e3)
        cam.join()
        for w in workers:
            w.join()
    finally:
        for p in [*workers, cam]:
            if p.is_alive():
                p.terminate()
        shm.close()
        shm.unlink()
    span = t_cmds[-1] - t_cmds[0] if len(t_cmds) > 1 else float("nan")
    out = {
        "rate_hz": args.rate,
        "workers": args.workers,
        "frames": len(poses),
        "commands": len(lat),
        "dropped": dropped,
        "sustained_hz": round((len(t_cmds) - 1) / span, 2) if span > 0 else None,
        "cpus": n_cpus,
        "load_1min": round(os.getloadavg()[0], 1),
        "latency_exposure_to_command_ms": percentiles(lat),
        "parts_ms": {
            "wait_for_worker": percentiles(waits),
            "vision": percentiles(vis),
            "pass_on_and_order": percentiles(passing),
            "control": percentiles(control),
        },
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
