"""The continuous tracker against the stepwise method, as a campaign (JSON).

Runs examples/tracking.toml and checks the README's bounds on its report.

    PYTHONPATH=src python benchmarks/bench_tracking.py [--out DIR] [--workers N] [--resume] [--spec SPEC]
        [--seeds N] [--quick] [--only SECTION] [--controllers C]

The runs, their engine, the manifest and the report are ``seamtrack campaign``'s
(the same as ``seamtrack campaign examples/tracking.toml --out DIR``); this
wrapper only reads the report's parts and holds them to the bounds of the README's tracking table:

- ``reference`` (paper-sawtooth, ``realistic``, seeds 1..10, both controllers
  with the same limits and time per image): the continuous tracker completes
  every run and passes every corner, straight-run position error at the image
  centre and at O max <= 1 mm and RMS (pooled over all straight-run images)
  <= 0.3 mm, angle error max <= 0.5 deg and RMS <= 0.2 deg, coverage >= 0.97 on
  every run, no blind search within 100 mm of a corner, and a mean simulated
  time at most a third of the stepwise method's;
- ``harsh`` (seeds 1..5): completed, straight-run position error max <= 2 mm;
- ``no_ambient`` (stripes alone, seeds 1..5) and ``worlds`` (straight, curve,
  curved-skin): completed, the reference straight-run bounds;
- ``frame_cost_ms``: vision + controller per frame <= 10 ms at p95 on one
  core — checked on the worst run's own p95 (the campaign keeps each run's
  p95, not every frame; the worst run's p95 is at least the pooled one's
  share of runs, so this is the stricter reading).

About half an hour on two quiet cores (``--workers 2``, the default); it
resumes (``--resume``) from where a stopped one left off.

Reduced runs take a subset of the spec's runs (the same runs, so the same
keys: a reduced run's folder can be resumed into the full one): ``--seeds N``
(the reference part's seeds 1..N, the harsh and no_ambient parts' 1..min(5,
N)), ``--quick`` (``--seeds 2``), ``--only SECTION`` (repeatable: only these
parts), ``--controllers continuous`` (the reference part's controllers). A
reduced run prints the sections it ran, ``partial``, and ``pass: null``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
from pathlib import Path

SPEC = Path(__file__).resolve().parents[1] / "examples" / "tracking.toml"

# the bounds of the README's tracking table: far inside the reference method's published
# 5.81 mm / 3.52°, a third of its time, full coverage
POS_MAX_MM, POS_RMS_MM = 1.0, 0.3
ANG_MAX_DEG, ANG_RMS_DEG = 0.5, 0.2
TIME_RATIO_MAX = 1.0 / 3.0
COVERAGE_MIN = 0.97
HARSH_POS_MAX_MM = 2.0
FRAME_MS_MAX = 10.0


def _le(value, bound) -> bool:
    return value is not None and value <= bound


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


def _section(agg: dict, **bounds) -> dict:
    b = straight_bounds(agg, **bounds)
    return {**agg, "bounds": b, "pass": all(b.values())}


SECTIONS = ("reference", "harsh", "no_ambient", "worlds")


def reduced(spec, *, only=None, controllers=None, seeds=None):
    """The spec with only some of its runs (see the module docstring); the same runs keep their keys."""
    from dataclasses import replace

    parts = []
    for p in spec.parts:
        if only and p.name not in only:
            continue
        dims = dict(p.dimensions)
        if p.name == "reference" and controllers:
            dims["controller"] = tuple(c for c in dims["controller"] if c in controllers)
        if seeds and p.name == "reference":
            dims["seed"] = tuple(range(1, seeds + 1))
        elif seeds and p.name in ("harsh", "no_ambient"):
            dims["seed"] = tuple(range(1, min(5, seeds) + 1))
        parts.append(replace(p, dimensions=dims))
    union: dict = {}
    for p in parts:
        for k, vals in p.dimensions.items():
            union[k] = tuple(dict.fromkeys(union.get(k, ()) + vals))
    return replace(spec, parts=tuple(parts), dimensions=union)


def check(table: dict) -> dict:
    """The README's tracking bounds on a tracking campaign's report table (the sections it has)."""
    parts = table["parts"]
    out: dict = {}
    if "reference" in parts:
        out["reference"] = _reference(parts["reference"]["by_controller"])
    if "harsh" in parts:
        out["harsh"] = _section(
            parts["harsh"]["by_controller"]["continuous"], pos_max=HARSH_POS_MAX_MM, with_rms=False, with_angle=False
        )
    for name in ("no_ambient", "worlds"):
        if name in parts:
            out[name] = _section(parts[name]["by_controller"]["continuous"])
    continuous = [agg for p in parts.values() for c, agg in p["by_controller"].items() if c == "continuous"]
    worst_p95 = max(
        (a["frame_ms_p95"]["max_over_runs"] for a in continuous if a["frame_ms_p95"]["max_over_runs"] is not None),
        default=None,
    )
    step = parts.get("reference", {}).get("by_controller", {}).get("stepwise")
    out["frame_cost_ms"] = {
        "worst_run_p95": worst_p95,
        "bound_ms": FRAME_MS_MAX,
        "bound_on": "the worst run's own p95",
        "stepwise_worst_run_p95": step["frame_ms_p95"]["max_over_runs"] if step else None,
        "pass": _le(worst_p95, FRAME_MS_MAX),
    }
    full = set(parts) == set(SECTIONS) and set(parts["reference"]["by_controller"]) == {"continuous", "stepwise"}
    out["pass"] = all(v["pass"] for v in out.values()) if full else None
    if not full:
        out["partial"] = {
            "sections": list(parts),
            "reference_controllers": list(parts.get("reference", {}).get("by_controller", {})),
        }
    return out


def _reference(ref: dict) -> dict:
    cont, step = ref.get("continuous"), ref.get("stepwise")
    if cont is None:
        return {"stepwise": step, "pass": None}
    ref_bounds = straight_bounds(cont)
    ref_bounds.update(
        {
            "every_corner_passed": cont["corners"]["total"] > 0
            and cont["corners"]["passed"] == cont["corners"]["total"],
            f"coverage_min_ge_{COVERAGE_MIN:g}": cont["coverage_fraction"]["min"] is not None
            and cont["coverage_fraction"]["min"] >= COVERAGE_MIN,
            "no_search_at_corners": cont["runs"] > 0 and cont["searches_at_corners"] == 0 and not cont["errors"],
        }
    )
    if step is not None:
        ref_bounds[f"time_ratio_le_{TIME_RATIO_MAX:.3f}"] = _le(cont.get("sim_time_ratio_to_stepwise"), TIME_RATIO_MAX)
    return {
        "continuous": cont,
        "stepwise": step,
        "time_ratio_continuous_over_stepwise": cont.get("sim_time_ratio_to_stepwise"),
        "time_ratio_per_seed_max": cont.get("sim_time_ratio_to_stepwise_worst_pair"),
        "bounds": ref_bounds,
        "pass": all(ref_bounds.values()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", type=Path, default=SPEC)
    ap.add_argument("--out", type=Path, default=None, help="the campaign's folder (default: a temporary one)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--seeds", type=int, default=None, help="the reference part's seeds 1..N (harsh, no_ambient: ..5)")
    ap.add_argument("--quick", action="store_true", help="--seeds 2")
    ap.add_argument("--only", action="append", choices=SECTIONS, default=None, help="only this part (repeatable)")
    ap.add_argument(
        "--controllers",
        default="continuous,stepwise",
        help="controllers of the reference part, comma-separated (default both)",
    )
    args = ap.parse_args()
    if args.workers < 1:
        ap.error("--workers must be at least 1")
    controllers = tuple(c for c in args.controllers.split(",") if c)
    if not controllers or not set(controllers) <= {"continuous", "stepwise"}:
        ap.error("--controllers takes continuous and/or stepwise")

    from seamtrack.campaign.engines import LocalPool
    from seamtrack.campaign.report import write_report
    from seamtrack.campaign.runner import run_campaign
    from seamtrack.campaign.spec import load_spec

    spec = load_spec(args.spec)
    if args.quick or args.seeds or args.only or controllers != ("continuous", "stepwise"):
        spec = reduced(spec, only=args.only, controllers=controllers, seeds=2 if args.quick else args.seeds)
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        out_dir = args.out or Path(tmp)
        status = run_campaign(spec, out_dir, lambda: LocalPool(args.workers), resume=args.resume)
        table = write_report(spec, out_dir)
    result = {
        "benchmark": "tracking",
        "spec": str(args.spec),
        "campaign": str(out_dir),
        "machine": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "workers": args.workers,
            "load_avg_1min_at_start": round(load0, 2),
            "load_avg_1min_at_end": round(os.getloadavg()[0], 2),
        },
        "wall_s": round(status.wall_s, 1),
        "runs": status.total,
        "ran": status.ran,
        "engine": status.engine,
        **check(table),
    }
    print(json.dumps(result, indent=2, default=float))


if __name__ == "__main__":
    main()
