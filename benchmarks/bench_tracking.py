"""The continuous tracker against the stepwise reference method, printed as one JSON object.

    python benchmarks/bench_tracking.py [--seeds N] [--quick] [--workers N] [--only SECTION] [--controllers C]

Sections:

- ``reference``: paper-sawtooth, ``realistic``, seeds 1..N (default 10), both
  controllers with the same speed and acceleration limits (the robot config's,
  enforced by the same base) and the same time per image (``MissionParams()``:
  ``image_time_s`` = ``frame_period_s``). Per controller, aggregated over the
  seeds: runs completed, corners passed/total, straight-run true position
  error at the image centre (x = b) and at O and true angle error (max over
  seeds; RMS pooled over all straight-run images of all seeds,
  sqrt(sum(n * rms^2) / sum(n))), mean simulated time, gap/flush coverage
  (min and mean), blind-search images (all, and those taken with O within
  100 mm of a corner — the complement of the straight-run definition). Then
  the ratio of mean simulated times (continuous / stepwise) and the pass/fail
  of every bound the project holds its own tracker to on this comparison
  (the README's table: far better than the reference method, in a third of its time).
- ``harsh``: continuous, ``harsh`` profile, seeds 1..5: completed, straight-run
  position error max <= 2 mm.
- ``no_ambient``: continuous, stripes alone (ambient light filtered out),
  seeds 1..5: completed (bounded searches allowed), the reference straight-run
  bounds.
- ``worlds``: continuous on straight, curve and curved-skin, seed 1: completed,
  the reference straight-run bounds.
- ``frame_cost_ms``: vision + controller time per frame (the mission's
  ``vision_ms + control_ms``) over every continuous run's records, median, p95
  and max; the bound (<= 10 ms a frame on one core) is checked on p95. The
  workers run with OpenCV limited to one thread, two workers on the machine's
  two cores; ``load_avg_1min`` shows what else was running.

``--quick``: seeds 1-2 everywhere (worlds still seed 1), for trying it out.
``--only reference --controllers continuous --seeds 3 --workers 1`` is a
reduced run (what changes only the continuous tracker needs on a busy
machine): it prints the sections it ran, ``partial``, and ``pass: null``.
Two worker processes (``ProcessPoolExecutor(max_workers=2)``); each job
returns its run's summary (without the long ``cases`` list). With OpenCV on
one thread a continuous run on paper-sawtooth takes about 2.5 min of wall
time in a worker (the simulated camera's rendering is most of it), so
``--quick`` (11 runs) takes about 12 min and the full benchmark (33 runs)
about half an hour on this 2-core machine.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict

import json

import numpy as np

REF_WORLD = "paper-sawtooth"
OTHER_WORLDS = ("straight", "curve", "curved-skin")
SECTIONS = ("reference", "harsh", "no_ambient", "worlds")
CORNER_RADIUS_MM = 100.0  # a search image "at a corner": O within this of a sharp corner

# the bounds the continuous tracker is held to (README): straight-run errors well inside the
# reference method's published 5.81 mm / 3.52°, a third of the stepwise method's time, full coverage
POS_MAX_MM, POS_RMS_MM = 1.0, 0.3
ANG_MAX_DEG, ANG_RMS_DEG = 0.5, 0.2
TIME_RATIO_MAX = 1.0 / 3.0
COVERAGE_MIN = 0.97
HARSH_POS_MAX_MM = 2.0
FRAME_MS_MAX = 10.0


def _init_worker() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import cv2

    cv2.setNumThreads(1)


def run_job(job: dict) -> dict:
    """One mission in simulation; its summary without ``cases``, plus search and per-frame figures."""
    t0 = time.perf_counter()
    try:
        from seamtrack.cli.run_cmd import _controller
        from seamtrack.mission import MissionParams, run_mission
        from seamtrack.robot.config import load_robot_config
        from seamtrack.sensor.config import load_sensor_config
        from seamtrack.sim.rig import build_sim_rig
        from seamtrack.sim.world_file import load_world
        from seamtrack.summary import RunMeta, summarize

        world = load_world(job["world"])
        head = load_sensor_config(None)
        robot = load_robot_config(None)
        closed = bool(world.seams and world.seams[0].closed)
        with build_sim_rig(world, head, robot, noise=job["noise"], seed=job["seed"], link="direct",
                           ambient=job["ambient"]) as rig:
            ctl = _controller(job["controller"], head, closed, robot.limits)
            result = run_mission(rig.camera, rig.base, ctl, head, params=MissionParams(), observer=rig.observer)
        summary = summarize(result, RunMeta(world.name, job["controller"], job["noise"], job["seed"],
                                            head.image_centre_x_mm), world)
        summary.pop("cases", None)
        corners = [np.asarray(c[1], float) for s in world.seams for c in s.corners]
        at_corners = 0
        for r in result.records:
            if r.decision.search and r.truth is not None and corners:
                xy = np.asarray(r.truth.pose.xy, float)
                if min(float(np.hypot(*(xy - c))) for c in corners) <= CORNER_RADIUS_MM:
                    at_corners += 1
        summary["searches_at_corners"] = at_corners
        summary["frame_ms"] = [r.vision_ms + r.control_ms for r in result.records
                               if math.isfinite(r.vision_ms) and math.isfinite(r.control_ms)]
        summary["job"] = job
        summary["job_wall_s"] = time.perf_counter() - t0
        return summary
    except Exception as exc:  # noqa: BLE001 - one broken run must not hide the others
        return {"job": job, "error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc(limit=5),
                "job_wall_s": time.perf_counter() - t0}


# --- aggregation ---------------------------------------------------------------------------------

def _ok(runs: list[dict]) -> list[dict]:
    return [r for r in runs if "error" not in r]


def _pooled(runs: list[dict], key: str) -> dict:
    """Max over runs and RMS pooled over all straight-run images: sqrt(sum(n rms^2) / sum(n))."""
    maxes, num, den = [], 0.0, 0
    for r in _ok(runs):
        st = r["straight"]
        n, s = st.get("images") or 0, st[key]
        if n and s["rms"] is not None:
            maxes.append(s["max"])
            num += n * s["rms"] ** 2
            den += n
    return {"max": max(maxes) if maxes else None, "rms": math.sqrt(num / den) if den else None, "images": den}


def _le(value, bound) -> bool:
    return value is not None and value <= bound


def aggregate(runs: list[dict]) -> dict:
    ok = _ok(runs)
    times = [r["sim_time_s"] for r in ok]
    cov = [r["coverage"]["fraction"] for r in ok if r.get("coverage")]
    corners = [r["corners"] for r in ok if r.get("corners")]
    return {
        "runs": len(runs),
        "errors": [{"seed": r["job"]["seed"], "error": r["error"]} for r in runs if "error" in r],
        "completed": sum(1 for r in ok if r["completed"]),
        "lost": sum(1 for r in ok if r["lost"]),
        "not_completed": [{"seed": r["seed"], "ended": r["ended"], "reason": r["reason"]} for r in ok if not r["completed"]],
        "corners": {"passed": sum(c["passed"] for c in corners), "total": sum(c["total"] for c in corners)},
        "straight": {
            "position_error_mm": _pooled(ok, "position_error_mm"),
            "position_error_at_o_mm": _pooled(ok, "position_error_at_o_mm"),
            "angle_error_deg": _pooled(ok, "angle_error_deg"),
        },
        "sim_time_s": {"mean": float(np.mean(times)) if times else None,
                       "min": min(times) if times else None, "max": max(times) if times else None},
        "coverage_fraction": {"min": min(cov) if cov else None, "mean": float(np.mean(cov)) if cov else None},
        "searches": sum(r["searches"] for r in ok),
        "searches_at_corners": sum(r["searches_at_corners"] for r in ok),
        "images": sum(r["images"] for r in ok),
        "per_seed": [{
            "seed": r["seed"], "completed": r["completed"], "ended": r["ended"], "images": r["images"],
            "sim_time_s": round(r["sim_time_s"], 2), "corners": r.get("corners"),
            "coverage": None if not r.get("coverage") else round(r["coverage"]["fraction"], 4),
            "searches": r["searches"], "searches_at_corners": r["searches_at_corners"],
            "straight_images": r["straight"]["images"],
            "position_error_mm": r["straight"]["position_error_mm"],
            "position_error_at_o_mm": r["straight"]["position_error_at_o_mm"],
            "angle_error_deg": r["straight"]["angle_error_deg"],
            "wall_s": round(r["job_wall_s"], 1),
        } for r in ok],
    }


def straight_bounds(agg: dict, pos_max=POS_MAX_MM, with_rms=True, with_angle=True) -> dict:
    st = agg["straight"]
    out = {
        "completed_all": agg["completed"] == agg["runs"] and agg["runs"] > 0,
        f"position_error_max_le_{pos_max:g}mm": _le(st["position_error_mm"]["max"], pos_max),
        f"position_error_at_o_max_le_{pos_max:g}mm": _le(st["position_error_at_o_mm"]["max"], pos_max),
    }
    if with_rms:
        out[f"position_error_rms_le_{POS_RMS_MM:g}mm"] = _le(st["position_error_mm"]["rms"], POS_RMS_MM)
        out[f"position_error_at_o_rms_le_{POS_RMS_MM:g}mm"] = _le(st["position_error_at_o_mm"]["rms"], POS_RMS_MM)
    if with_angle:
        out[f"angle_error_max_le_{ANG_MAX_DEG:g}deg"] = _le(st["angle_error_deg"]["max"], ANG_MAX_DEG)
        out[f"angle_error_rms_le_{ANG_RMS_DEG:g}deg"] = _le(st["angle_error_deg"]["rms"], ANG_RMS_DEG)
    return out


def _section(runs: list[dict], **bounds) -> dict:
    agg = aggregate(runs)
    agg["bounds"] = straight_bounds(agg, **bounds)
    agg["pass"] = all(agg["bounds"].values())
    return agg


def main() -> None:
    ap = argparse.ArgumentParser(description="The continuous tracker vs the stepwise method (JSON).")
    ap.add_argument("--seeds", type=int, default=10, help="seeds 1..N on the reference test piece (default 10)")
    ap.add_argument("--quick", action="store_true", help="seeds 1-2 only, for trying it")
    ap.add_argument("--workers", type=int, default=2, help="worker processes (default 2, the machine's cores)")
    ap.add_argument("--only", action="append", choices=SECTIONS, default=None,
                    help="run only this section (repeatable); the output then says partial: true")
    ap.add_argument("--controllers", default="continuous,stepwise",
                    help="controllers of the reference section, comma-separated (default both)")
    args = ap.parse_args()
    if args.workers < 1:
        ap.error("--workers must be at least 1")
    sections = tuple(args.only) if args.only else SECTIONS
    ref_controllers = tuple(c for c in args.controllers.split(",") if c)
    if not set(ref_controllers) <= {"continuous", "stepwise"} or not ref_controllers:
        ap.error("--controllers takes continuous and/or stepwise")
    n_ref = 2 if args.quick else args.seeds
    n_side = min(5, n_ref)

    def job(controller, world=REF_WORLD, noise="realistic", seed=1, ambient=True, section="reference"):
        return {"section": section, "controller": controller, "world": world, "noise": noise, "seed": seed,
                "ambient": ambient}

    jobs = []
    if "reference" in sections:
        jobs += [job(c, seed=s) for s in range(1, n_ref + 1) for c in ref_controllers]
    if "harsh" in sections:
        jobs += [job("continuous", noise="harsh", seed=s, section="harsh") for s in range(1, n_side + 1)]
    if "no_ambient" in sections:
        jobs += [job("continuous", seed=s, ambient=False, section="no_ambient") for s in range(1, n_side + 1)]
    if "worlds" in sections:
        jobs += [job("continuous", world=w, seed=1, section="worlds") for w in OTHER_WORLDS]

    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers, initializer=_init_worker) as pool:
        results = list(pool.map(run_job, jobs))
    wall = time.perf_counter() - t0

    def pick(section, controller=None, world=None):
        return [r for r in results if r["job"]["section"] == section
                and (controller is None or r["job"]["controller"] == controller)
                and (world is None or r["job"]["world"] == world)]

    frames = [ms for r in _ok(results) if r["job"]["controller"] == "continuous" for ms in r["frame_ms"]]
    step_frames = [ms for r in _ok(pick("reference", "stepwise")) for ms in r["frame_ms"]]
    for r in results:
        r.pop("frame_ms", None)

    cont, step = aggregate(pick("reference", "continuous")), aggregate(pick("reference", "stepwise"))
    t_c, t_s = cont["sim_time_s"]["mean"], step["sim_time_s"]["mean"]
    ratio = t_c / t_s if t_c is not None and t_s else None
    by_seed_s = {p["seed"]: p["sim_time_s"] for p in step["per_seed"]}
    seed_ratios = [p["sim_time_s"] / by_seed_s[p["seed"]] for p in cont["per_seed"] if by_seed_s.get(p["seed"])]
    ref_bounds = straight_bounds(cont)
    ref_bounds.update({
        "every_corner_passed": cont["corners"]["total"] > 0 and cont["corners"]["passed"] == cont["corners"]["total"],
        f"time_ratio_le_{TIME_RATIO_MAX:.3f}": _le(ratio, TIME_RATIO_MAX),
        f"coverage_min_ge_{COVERAGE_MIN:g}": cont["coverage_fraction"]["min"] is not None
        and cont["coverage_fraction"]["min"] >= COVERAGE_MIN,
        "no_search_at_corners": cont["runs"] > 0 and cont["searches_at_corners"] == 0 and not cont["errors"],
    })

    def pct(v, q):
        return float(np.percentile(v, q)) if v else None

    frame_cost = {"frames": len(frames), "median": pct(frames, 50), "p95": pct(frames, 95),
                  "max": max(frames) if frames else None, "bound_ms": FRAME_MS_MAX, "bound_on": "p95",
                  "stepwise_median": pct(step_frames, 50), "stepwise_p95": pct(step_frames, 95)}
    frame_cost["pass"] = _le(frame_cost["p95"], FRAME_MS_MAX)

    from seamtrack.mission import MissionParams
    from seamtrack.robot.config import load_robot_config

    limits = load_robot_config(None).limits
    out = {
        "benchmark": "tracking",
        "quick": args.quick,
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(), "workers": args.workers,
                    "load_avg_1min_at_start": round(load0, 2), "load_avg_1min_at_end": round(os.getloadavg()[0], 2)},
        "wall_s": round(wall, 1),
        "same_for_both": {"mission_params": asdict(MissionParams()),
                          "limits": {k: getattr(limits, k) for k in ("max_speed_mm_s", "max_accel_mm_s2",
                                                                     "max_yaw_rate", "max_yaw_accel")}},
        "reference": {
            "world": REF_WORLD, "noise": "realistic", "seeds": list(range(1, n_ref + 1)),
            "continuous": cont, "stepwise": step,
            "time_ratio_continuous_over_stepwise": ratio,
            "time_ratio_per_seed_max": max(seed_ratios) if seed_ratios else None,
            "bounds": ref_bounds, "pass": all(ref_bounds.values()),
        },
        "harsh": {"seeds": list(range(1, n_side + 1)),
                  **_section(pick("harsh"), pos_max=HARSH_POS_MAX_MM, with_rms=False, with_angle=False)},
        "no_ambient": {"seeds": list(range(1, n_side + 1)), **_section(pick("no_ambient"))},
        "worlds": {w: _section(pick("worlds", world=w)) for w in OTHER_WORLDS},
        "frame_cost_ms": frame_cost,
    }
    if sections != SECTIONS or ref_controllers != ("continuous", "stepwise"):
        # a reduced run: only what was run is reported, and it says so (its pass is no verdict)
        for name in SECTIONS:
            if name not in sections:
                out.pop(name)
        out["partial"] = {"sections": list(sections), "reference_controllers": list(ref_controllers)}
        out["pass"] = None
    else:
        out["pass"] = bool(out["reference"]["pass"] and out["harsh"]["pass"] and out["no_ambient"]["pass"]
                           and all(v["pass"] for v in out["worlds"].values()) and frame_cost["pass"])
    print(json.dumps(out, indent=2, default=float))


if __name__ == "__main__":
    main()
