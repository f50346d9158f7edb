"""The speed envelope: the continuous tracker at 100…400 mm/s, its table as JSON.

    PYTHONPATH=src nice -n 10 python benchmarks/bench_speed.py [--out campaigns/speed-bench]
        [--spec examples/speed.toml ...] [--workers 1]

Runs each spec (default: examples/speed.toml, speed-reference.toml and speed-limits.toml) as a
campaign (``--resume``: what its manifest in ``OUT/NAME`` already holds is not run again; each is one
command, ``seamtrack campaign SPEC --out DIR``) and prints one row per
world, speed and clock skew, over the spec's seeds:

- ``frame_rate_hz``, ``accel_mm_s2`` / ``yaw_accel_deg_s2`` (the limits used), ``exposure_max_ms`` (the
  blur-bounded exposure at the speed: sim.timing), ``latency_ms`` (the mission's capture-to-command
  time: processing and the link) and ``picture_age_ms`` (how much older the picture is than the
  odometry paired with it: half the longest exposure, the transfer and the skew);
- ``position_error_max_mm`` / ``angle_error_max_deg``: the straight runs' worst true error at the image
  centre and in heading over every seed, judged where the speed is reached: images at 95 % of it
  or more (campaign.execute's ``at_speed``) on the long legs (600 mm or more: the reference piece's
  sides and base, the straight seam's one leg; ``judged_images`` how many); ``all_straight_*`` the
  same over every straight leg (the 350 mm zig-zag edges too);
- ``coverage``: the seam measured over what the stripes swept (the whole loop of a closed seam; an
  open seam's stretch ahead of the stripes' start, plus the 5 mm a reading covers behind itself,
  evaluate.coverage's window), the worst seed;
- ``completed``: every seed finished (a closed loop gone round, an open seam's end seen);
- ``frame_ms_p95``: vision + control per frame, p95, the worst seed — measured inside the campaign's
  one worker on a shared, loaded machine (``load_avg_1min``): noisy, and not the Jetson's;
- ``holds``: within 0.5 mm and 0.35° with 100 % coverage and completed; 100 % is every 0.5 mm step of
  evaluate.coverage's grid covered (``unmeasured_mm``: the measurable length left, at most the grid's
  step at each end of an open stretch, which falls between grid points).

A speed whose frame rate for a reading every 5 mm the mission cannot run (its frame period shorter
than the capture-to-command latency) is a row too, ``refused`` with the mission's own reason.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
from collections import defaultdict
from pathlib import Path

READING_EVERY_MM = 5.0  # the frame rate a speed needs: a reading every 5 mm of travel
COVERAGE_WINDOW_MM = 5.0  # evaluate.coverage: a reading covers this much either side
COVERAGE_GRID_MM = 0.5  # evaluate.coverage's grid step: 100 % is every step covered
BOUNDS = {"position_error_max_mm": 0.5, "angle_error_max_deg": 0.35}
# the speed is judged on the long legs, where it is held longest after a corner's run-up: the reference
# piece's 700 mm sides and 1600 mm base (its 350 mm zig-zag edges are reported apart), a straight seam's one leg
LONG_LEG_MM = 600.0


def _long_legs(at: dict) -> tuple[float | None, float | None, int, str]:
    """(position max, angle max, images, what was judged) over the long legs' images at speed."""
    legs = at.get("by_leg")
    if legs is None:  # a line from before the per-leg figures: every straight image at speed
        return at["position_error_mm"]["max"], at["angle_error_deg"]["max"], at["images"], "every straight leg"
    long = [g for g in legs if g["length_mm"] >= LONG_LEG_MM]
    return (
        max((g["position_error_max_mm"] for g in long), default=None),
        max((g["angle_error_max_deg"] for g in long), default=None),
        sum(g["images"] for g in long),
        f"legs of {LONG_LEG_MM:g} mm or more",
    )


def _worst(values, pick=max):
    vals = [v for v in values if v is not None]
    return pick(vals) if vals else None


def _coverage(line: dict) -> tuple[float | None, float | None, bool]:
    """(measured / measurable, the measurable mm left unmeasured, whether that is every grid step)."""
    cov = line["summary"].get("coverage") or {}
    swept = line["figures"].get("swept_seam_mm")
    if cov.get("measured_mm") is None or swept is None:
        return None, None, False
    seam = float(cov["seam_mm"])
    reach = min(seam, swept + COVERAGE_WINDOW_MM)
    missed = reach - float(cov["measured_mm"])
    # the grid's 0.5 mm steps: an open stretch's two ends each fall between grid points
    return float(cov["measured_mm"]) / reach, missed, missed <= (1 if reach >= seam else 2) * COVERAGE_GRID_MM


def rows_of(lines: list[dict]) -> list[dict]:
    """The table's rows from a speed campaign's manifest lines (one row per world, speed and skew)."""
    from seamtrack.mission import MissionParams
    from seamtrack.sensor.config import load_sensor_config
    from seamtrack.sim.timing import blur_bounded_exposure_s, mm_per_px_along_track

    head = load_sensor_config(None)
    mm_px = mm_per_px_along_track(head)
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for ln in lines:  # one row for the seeds of each setting
        groups[(ln.get("spec", ""), *sorted((k, str(v)) for k, v in ln["params"].items() if k != "seed"))].append(ln)
    rows = []
    for key, group in sorted(groups.items()):
        p = group[0]["params"]
        world, speed, rate, skew = p["world"], p["max_speed_mm_s"], p["frame_rate_hz"], p.get("clock_skew_ms", 0.0)
        ok = [g for g in group if "error" not in g]
        blur = p.get("blur_limit_px")
        exposure = blur_bounded_exposure_s(speed, mm_px, blur) if blur else 8.0 * head.camera.exposure_s
        latency_ms = p.get("latency_ms", MissionParams().latency_s * 1000.0)
        age_ms = (0.5 * exposure * 1000.0 + 2.0 + skew) if p.get("frame_timing") else 0.0
        long = [_long_legs(g["figures"]["at_speed"]) for g in ok]
        pos = _worst(x[0] for x in long)
        ang = _worst(x[1] for x in long)
        covs = [_coverage(g) for g in ok]
        cov = _worst([c[0] for c in covs], min)
        missed = _worst([c[1] for c in covs])
        completed = bool(ok) and len(ok) == len(group) and all(g["summary"]["completed"] for g in ok)
        full = bool(covs) and all(c[2] for c in covs)
        holds = (
            completed
            and full
            and pos is not None
            and ang is not None
            and pos <= BOUNDS["position_error_max_mm"]
            and ang <= BOUNDS["angle_error_max_deg"]
        )
        rows.append(
            {
                "spec": key[0],
                "world": world,
                "speed_mm_s": speed,
                "frame_rate_hz": rate,
                "reading_every_mm": round(speed / rate, 2),
                "accel_mm_s2": p.get("max_accel_mm_s2"),
                "yaw_accel_deg_s2": p.get("max_yaw_accel_deg_s2"),
                "exposure_max_ms": round(exposure * 1000.0, 3),
                "frame_timing": bool(p.get("frame_timing")),
                "blur_limit_px": blur,
                "clock_skew_ms": skew,
                "latency_ms": latency_ms,
                "picture_age_ms": round(age_ms, 3),
                "seeds": sorted(g["params"]["seed"] for g in group),
                "position_error_max_mm": pos,
                "angle_error_max_deg": ang,
                "judged_on": sorted({x[3] for x in long}),
                "judged_images": sum(x[2] for x in long),
                "all_straight_position_error_max_mm": _worst(
                    g["figures"]["at_speed"]["position_error_mm"]["max"] for g in ok
                ),
                "all_straight_angle_error_max_deg": _worst(
                    g["figures"]["at_speed"]["angle_error_deg"]["max"] for g in ok
                ),
                "at_speed_images": sum(g["figures"]["at_speed"]["images"] for g in ok),
                "straight_images": sum(g["figures"]["at_speed"]["straight_images"] for g in ok),
                "straight_speed_median_mm_s": _worst([g["figures"]["at_speed"]["speed_mm_s_median"] for g in ok], min),
                "coverage": cov,
                "unmeasured_mm": missed,
                "completed": completed,
                "ended": sorted({g["summary"]["ended"] if "summary" in g else "error" for g in group}),
                "frame_ms_p95": _worst(g["figures"]["frame_ms_p95"] for g in ok),
                "frame_ms_p50": _worst(g["figures"]["frame_ms_p50"] for g in ok),
                "errors": [g["error"] for g in group if "error" in g],
                "holds": holds,
            }
        )
    return rows


def creep_lag(lines: list[dict]) -> list[dict]:
    """What a proportional tracker lags behind the base's systematic creep, per seed and speed.

    A Mecanum base told to drive straight creeps sideways by ``c_fwd`` of its travel and turns by
    ``h_fwd`` a millimetre (its rollers' play and wear: sim.slip_base, drawn once per seed). A
    lateral loop of gain k_lateral (1/s) holds a disturbance of c_fwd v (mm/s) at an error of
    c_fwd v / k_lateral, and the heading loop a drift of h_fwd v (rad/s) at h_fwd v / k_heading:
    both grow with the speed. The tracker's gains are control.continuous's, the slip the seed's.
    """
    from seamtrack.control.continuous import ContinuousParams
    from seamtrack.robot.config import load_robot_config
    from seamtrack.sim.slip_base import SlipPlant

    p = ContinuousParams()
    robot = load_robot_config()
    out = []
    for seed, speed in sorted({(ln["params"]["seed"], ln["params"]["max_speed_mm_s"]) for ln in lines}):
        slip = SlipPlant(robot, profile="realistic", seed=seed).systematic
        out.append(
            {
                "seed": seed,
                "speed_mm_s": speed,
                "creep_fwd": round(float(slip["c_fwd"]), 6),
                "heading_drift_deg_per_m": round(math.degrees(float(slip["h_fwd"])) * 1000.0, 4),
                "lateral_lag_at_o_mm": round(abs(float(slip["c_fwd"])) * speed / p.k_lateral, 4),
                "heading_lag_deg": round(math.degrees(abs(float(slip["h_fwd"])) * speed / p.k_heading), 4),
            }
        )
    return out


def refused_rows(lines: list[dict]) -> list[dict]:
    """The speeds whose frame rate for a reading every 5 mm the mission refuses, with its reason."""
    from seamtrack.mission import MissionParams

    out = []
    for world, speed in sorted({(ln["params"]["world"], ln["params"]["max_speed_mm_s"]) for ln in lines}):
        need = speed / READING_EVERY_MM
        lat = MissionParams().latency_s
        try:
            MissionParams(frame_period_s=1.0 / need, image_time_s=1.0 / need)
        except ValueError as exc:
            out.append(
                {
                    "world": world,
                    "speed_mm_s": speed,
                    "frame_rate_hz": need,
                    "refused": f"{1000.0 / need:.1f} ms frame period < {lat * 1000:.0f} ms capture-to-command "
                    f"latency of the serial loop ({exc})",
                }
            )
    return out


ENVELOPE_SPECS = ("speed", "speed-reference")  # the speed ladders (speed-limits changes one factor at 400 mm/s)


def fastest(rows: list[dict]) -> dict:
    """Per world and skew of the speed ladders: the fastest speed that holds, every slower one holding too."""
    out: dict = {}
    rows = [r for r in rows if r["spec"] in ENVELOPE_SPECS]
    for world in sorted({r["world"] for r in rows}):
        for skew in sorted({r["clock_skew_ms"] for r in rows if r["world"] == world}):
            best = None
            mine = [r for r in rows if r["world"] == world and r["clock_skew_ms"] == skew]
            for r in sorted(mine, key=lambda r: r["speed_mm_s"]):
                if not r["holds"]:
                    break
                best = r["speed_mm_s"]
            out[f"{world}, skew {skew:g} ms"] = best
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", action="append", help="campaign specs (default: the two speed specs)")
    ap.add_argument("--out", default="campaigns/speed-bench", help="campaign folders go under here (OUT/NAME)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--table-only", action="store_true", help="run nothing: the table of what the manifests hold")
    args = ap.parse_args()

    from seamtrack.campaign.engines import LocalPool
    from seamtrack.campaign.manifest import read_manifest
    from seamtrack.campaign.runner import run_campaign
    from seamtrack.campaign.spec import load_spec, run_key

    root = Path(__file__).resolve().parent.parent
    specs = args.spec or [str(root / f"examples/{name}.toml") for name in (*ENVELOPE_SPECS, "speed-limits")]
    loads, lines, commands, total = [os.getloadavg()[0]], [], [], 0
    t0 = time.perf_counter()
    for path in specs:
        spec = load_spec(path)
        out = Path(args.out) / spec.name
        if not args.table_only:
            run_campaign(spec, out, lambda: LocalPool(args.workers), resume=True)
        want = {run_key(p) for p in spec.runs()}
        total += len(want)
        lines += [ln | {"spec": spec.name} for ln in read_manifest(out / "manifest.jsonl") if ln["key"] in want]
        shown = os.path.relpath(path, root) if Path(path).resolve().is_relative_to(root) else path
        commands.append(f"seamtrack campaign {shown} --workers {args.workers} --out {out}")
        loads.append(os.getloadavg()[0])
    rows = rows_of(lines)
    print(
        json.dumps(
            {
                "benchmark": "speed",
                "commands": commands,
                "runs": len(lines),
                "runs_in_specs": total,
                "wall_s": round(time.perf_counter() - t0, 1),
                "load_avg_1min": [round(x, 2) for x in loads],
                "machine": f"{platform.machine()}, {os.cpu_count()} cores (shared; frame_ms figures are noisy)",
                "bounds": {**BOUNDS, "coverage": 1.0, "judged": "straight runs where the speed is reached"},
                "table": rows,
                "refused": refused_rows(lines),
                "creep_lag": creep_lag([ln for ln in lines if ln["params"].get("noise") == "realistic"]),
                "fastest_holding_mm_s": fastest(rows),
            },
            indent=1,
            default=lambda x: None if isinstance(x, float) and not math.isfinite(x) else x,
        )
    )


if __name__ == "__main__":
    main()
