"""One campaign run: its parameters -> the run (through :func:`seamtrack.assembly.run`) -> its manifest line.

This is what every engine ships to a worker; it returns plain data (the
line), never the run's records. A run that raises is a line too, with the
error, so that one broken run neither hides the others nor is retried for
ever; a run the mission says was interrupted (Ctrl-C reached it) is not a
result and raises :class:`Interrupted` (the campaign does not record it;
``--resume`` runs it again). A KeyboardInterrupt outside the mission goes on
up, as every one does outside the stop path.
"""

from __future__ import annotations

import math
import os
import socket
import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np

from seamtrack.campaign.spec import run_key

__all__ = ["Interrupted", "execute", "figures_of", "init_worker", "run_spec_of"]

CORNER_RADIUS_MM = 100.0  # a search image "at a corner": O within this of a sharp corner (as bench_tracking)


class Interrupted(Exception):
    """The run was stopped from outside (Ctrl-C, SIGTERM): no result to record."""


def init_worker() -> None:
    """A campaign worker: OpenCV and the BLAS on one thread (the engine puts one worker on each
    core; a threaded BLAS on a busy machine ran a small fit hundreds of times slower)."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import cv2
    from threadpoolctl import threadpool_limits

    cv2.setNumThreads(1)
    threadpool_limits(1)


def run_spec_of(params: dict, base_dir: Path):
    """The RunSpec of a campaign run (nothing recorded but the summary; relative files from base_dir)."""
    from seamtrack.assembly import RunSpec
    from seamtrack.sim.world_file import builtin_worlds

    world = params["world"]
    if world not in builtin_worlds():
        world = str(base_dir / world)
    sensor = params.get("sensor")
    edge = params.get("edge_break")
    return RunSpec(
        world=world,
        controller=params["controller"],
        noise=params.get("noise", "realistic"),
        seed=int(params.get("seed", 1)),
        ambient=bool(params.get("ambient", True)),
        edge_break=None if edge in (None, "world") else edge,
        sensor_path=None if sensor in (None, "default") else str(base_dir / sensor),
        start_offset_mm=params.get("start_offset_mm"),
        start_yaw_deg=params.get("start_yaw_deg"),
        max_speed_mm_s=params.get("max_speed_mm_s"),
        max_accel_mm_s2=params.get("max_accel_mm_s2"),
        max_yaw_accel_deg_s2=params.get("max_yaw_accel_deg_s2"),
        frame_rate_hz=params.get("frame_rate_hz"),
        latency_ms=params.get("latency_ms"),
        frame_timing=bool(params.get("frame_timing", False)),
        clock_skew_ms=float(params.get("clock_skew_ms", 0.0)),
        blur_limit_px=params.get("blur_limit_px"),
        max_time_s=params.get("max_time_s"),
        max_images=params.get("max_images"),
        max_seam_mm=params.get("max_seam_mm"),
        write_folder=False,
        record=False,
        write_log=False,
    )


AT_SPEED = 0.95  # a straight-run image "at speed": the robot truly moving at this share of its top speed or more


def _at_speed(result, world, b_mm: float, speed_mm_s: float) -> dict:
    """The straight-run figures (as the summary judges them: past the approach, O on a straight
    piece) of the images taken at speed (the true speed since the last image at least AT_SPEED of
    ``speed_mm_s``): the speed figures, judged where the speed is reached, not on the run-up."""
    from seamtrack.evaluate import evaluate_pose, following, stats

    recs = [r for r in result.records if r.truth is not None]
    evals = [evaluate_pose(world, r.truth.pose, b_mm) for r in recs]
    past = following(evals)
    pos, ang, speeds, where = [], [], [], []
    legs: dict[tuple[int, int], list[tuple[float, float]]] = {}
    for i in range(1, len(recs)):
        dt = recs[i].t_s - recs[i - 1].t_s
        if dt <= 0:
            continue
        v = float(np.hypot(*(np.asarray(recs[i].truth.pose.xy) - np.asarray(recs[i - 1].truth.pose.xy)))) / dt
        if past[i] and evals[i].straight:
            speeds.append(v)
            if v >= AT_SPEED * speed_mm_s:
                pos.append(evals[i].position_error_mm)
                ang.append(math.degrees(evals[i].angle_error))
                where.append(evals[i].s_mm)
                legs.setdefault((evals[i].seam, evals[i].leg), []).append((pos[-1], abs(ang[-1])))
    return {
        "images": len(pos),
        "straight_images": len(speeds),
        "position_error_mm": stats(pos),
        "angle_error_deg": stats(ang),
        "position_error_p95_mm": float(np.percentile(pos, 95)) if pos else None,
        # where along the seam (O's arc length) the worst position error and the first image at speed were
        "position_error_max_at_mm": where[int(np.argmax(pos))] if pos else None,
        "first_at_mm": where[0] if where else None,
        "speed_mm_s_median": float(np.median(speeds)) if speeds else None,
        # the same, leg by leg (each leg's length: long legs hold the speed longest after a corner's run-up)
        "by_leg": [
            {
                "seam": k,
                "leg": leg,
                "length_mm": float(np.subtract(*world.seams[k].leg_range(leg)[::-1])),
                "images": len(v),
                "position_error_max_mm": max(e for e, _ in v),
                "angle_error_max_deg": max(a for _, a in v),
            }
            for (k, leg), v in sorted(legs.items())
        ],
    }


def swept_seam_mm(result, world, head) -> float | None:
    """How much of the (first) seam the stripes passed over during the run (mm): an open seam's
    whole length but for what lay behind the stripes at their rearmost (the measurable stretch,
    against which coverage is judged); a closed seam's whole length."""
    if world is None or not world.seams:
        return None
    seam = world.seams[0]
    if seam.closed:
        return float(seam.length)
    stripes = np.concatenate(
        [
            np.column_stack([np.full(len(ys), las.x_mm), ys])
            for las in head.lasers
            for ys in [np.arange(-las.half_length_mm, las.half_length_mm + 0.25, 0.5)]
        ]
    )
    lowest = math.inf
    for r in result.records:
        if r.truth is None:
            continue
        pts = r.truth.pose.apply(stripes).astype(np.float32)
        f = world.seam_field(pts[:, 0].copy(), pts[:, 1].copy())
        on = (f.seam == 0) & (np.abs(f.distance) <= 1.0)
        if on.any():
            lowest = min(lowest, float(f.s[on].min()))
    return float(seam.length - lowest) if math.isfinite(lowest) else 0.0


def figures_of(result, world, b_mm: float, *, speed_mm_s: float | None = None, head=None) -> dict:
    """What a campaign wants of a run beyond its summary: per-frame cost, searches at corners, and
    where the run left the robot (the last image's true errors: at the image centre, at O, heading),
    and where it first had O on the seam (evaluate.acquired_at); with ``speed_mm_s`` (the run's top
    speed) the straight-run figures at that speed and, with the ``head``, the seam its stripes swept."""
    from seamtrack.evaluate import acquired_at, evaluate_pose

    frame_ms = [
        r.vision_ms + r.control_ms for r in result.records if math.isfinite(r.vision_ms) and math.isfinite(r.control_ms)
    ]
    corners = [np.asarray(c[1], float) for s in world.seams for c in s.corners] if world is not None else []
    at_corners = 0
    for r in result.records:
        if r.decision.search and r.truth is not None and corners:
            xy = np.asarray(r.truth.pose.xy, float)
            if min(float(np.hypot(*(xy - c))) for c in corners) <= CORNER_RADIUS_MM:
                at_corners += 1
    last = next((r for r in reversed(result.records) if r.truth is not None), None)
    final = (
        evaluate_pose(world, last.truth.pose, b_mm)
        if last is not None and last.truth is not None and world is not None
        else None
    )
    on = final if final is not None and final.seam >= 0 else None  # the last image, when O was on a seam
    poses = [r.truth.pose for r in result.records if r.truth is not None]
    acquired = acquired_at(world, poses, b_mm) if world is not None and poses else None
    extra: dict = {}
    if speed_mm_s is not None and world is not None:
        extra["at_speed"] = _at_speed(result, world, b_mm, speed_mm_s)
        if head is not None:
            extra["swept_seam_mm"] = swept_seam_mm(result, world, head)
    return extra | {
        "frame_ms_p50": float(np.percentile(frame_ms, 50)) if frame_ms else None,
        "frame_ms_p95": float(np.percentile(frame_ms, 95)) if frame_ms else None,
        "searches_at_corners": at_corners,
        "final_position_error_mm": on.position_error_mm if on else None,
        "final_position_error_at_o_mm": on.position_error_at_o_mm if on else None,
        "final_angle_error_deg": abs(math.degrees(on.angle_error)) if on else None,
        # how far along the seam O had come when it was first on it (None: never)
        "acquired_at_mm": acquired,
    }


def execute(params: dict, base_dir: str | Path) -> dict:
    """Run one campaign run; its manifest line (``key``, ``params``, ``summary``, ``figures`` or ``error``)."""
    from seamtrack.assembly import run

    base_dir = Path(base_dir)
    t0 = time.perf_counter()
    line: dict[str, Any] = {"key": run_key(params), "params": params}
    try:
        spec = run_spec_of(params, base_dir)
        t_run = time.perf_counter()
        outcome = run(spec)
        line["run_s"] = round(time.perf_counter() - t_run, 4)  # the run itself, as a bare call would time it
        if outcome.result.ended == "interrupted":
            raise Interrupted(outcome.result.reason)
        line["summary"] = outcome.summary_json()
        line["figures"] = figures_of(
            outcome.result,
            outcome.world,
            outcome.head.image_centre_x_mm,
            speed_mm_s=params.get("max_speed_mm_s"),
            head=outcome.head,
        )
    except Interrupted:
        raise
    except Exception as exc:  # noqa: BLE001 - one broken run must not hide the others
        line["error"] = f"{type(exc).__name__}: {exc}"
        line["traceback"] = traceback.format_exc(limit=6)
    line["wall_s"] = round(time.perf_counter() - t0, 3)
    line["host"] = socket.gethostname()
    return line
