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
    """A campaign worker: OpenCV on one thread (the engine puts one worker on each core)."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import cv2

    cv2.setNumThreads(1)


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
        frame_rate_hz=params.get("frame_rate_hz"),
        max_time_s=params.get("max_time_s"),
        max_images=params.get("max_images"),
        max_seam_mm=params.get("max_seam_mm"),
        write_folder=False,
        record=False,
        write_log=False,
    )


def figures_of(result, world, b_mm: float) -> dict:
    """What a campaign wants of a run beyond its summary: per-frame cost, searches at corners, and
    where the run left the robot (the last image's true errors: at the image centre, at O, heading),
    and where it first had O on the seam (evaluate.acquired_at)."""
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
    return {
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
        line["figures"] = figures_of(outcome.result, outcome.world, outcome.head.image_centre_x_mm)
    except Interrupted:
        raise
    except Exception as exc:  # noqa: BLE001 - one broken run must not hide the others
        line["error"] = f"{type(exc).__name__}: {exc}"
        line["traceback"] = traceback.format_exc(limit=6)
    line["wall_s"] = round(time.perf_counter() - t0, 3)
    line["host"] = socket.gethostname()
    return line
