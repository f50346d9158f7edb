"""Fused readings along the seam in whole runs (issue 13), as JSON.

    PYTHONPATH=src python benchmarks/bench_fused.py [--world paper-sawtooth] [--noise randomized]
        [--seeds 1-3] [--controller continuous] [--out FILE.json]

Each seed is one whole mission in simulation (``assembly.run``, the same as
``seamtrack run --world W --controller C --noise N --seed S``): the continuous
tracker goes once round the reference piece, and the run's summary gives what
this prints per seed — how it ended, the corners passed, the coverage of the
seam, the searches (pictures the tracker spent in a bounded search: stretches
where it saw no crossing of the leg it follows), and the gap and flush errors
against the simulator's truth, single-frame (raw) and fused along the seam
(``summary["fused"]``: one fused reading per ~10 mm of seam). Under
``randomized`` each seed draws its own scene and head (``sim.noise.realize``);
the draw is printed beside the figures so that a failure can be told apart by
what the scene was.

Issue 13's bound, checked on every seed: fused gap p95 <= 0.05 mm, fused
flush p95 <= 0.03 mm, coverage >= 97 %, and the run completed. Each run's
result is appended to ``FILE.runs.jsonl`` as it finishes (``--out``), so a
stopped benchmark keeps the runs it finished; ``--resume`` runs only the seeds
missing there.

A whole loop of the reference piece on ``randomized`` is ~1 400 pictures,
about 4 minutes of wall time on one quiet core.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from dataclasses import asdict
from pathlib import Path

GAP_P95_MM, FLUSH_P95_MM, COVERAGE_MIN = 0.05, 0.03, 0.97

#: the scene properties of a randomized draw worth printing beside a run's figures
SCENE = (
    "ambient",
    "laser",
    "speckle",
    "floor_reflectance",
    "groove_depth_mm",
    "stripe_shape",
    "stripe_width_mm",
    "gloss",
    "ink_lines",
    "scratches",
    "read_noise_e",
)


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def scene_of(noise: str, seed: int) -> dict:
    """The scene and head properties the profile draws for ``seed`` (ambient and laser in
    DN on the nominal paint, as the randomized profile's ranges are given)."""
    from seamtrack.sim.noise import realize

    prof = asdict(realize(noise, seed))
    out = {k: prof[k] for k in SCENE}
    full, albedo = 1023.0, 0.55  # RandomizedProfile.draw: levels set on the worlds' nominal paint
    out["ambient_dn"] = round(prof["ambient"] * full * albedo, 1)
    return out


def one_run(world: str, noise: str, controller: str, seed: int) -> dict:
    """One whole mission and the figures of its summary."""
    from seamtrack.assembly import RunSpec, run

    t0 = time.perf_counter()
    spec = RunSpec(
        world=world,
        controller=controller,
        noise=noise,
        seed=seed,
        write_folder=False,
        record=False,
        write_log=False,
    )
    out = run(spec)
    s = out.summary
    fused = s.get("fused") or {}
    return {
        "world": world,
        "noise": noise,
        "controller": controller,
        "seed": seed,
        "scene": scene_of(noise, seed),
        "ended": s["ended"],
        "reason": s["reason"],
        "completed": s["completed"],
        "corners": s["corners"],
        "coverage": s["coverage"]["fraction"],
        "measured_mm": s["coverage"]["measured_mm"],
        "searches": s["searches"],
        "images": len(out.result.records),
        "sim_time_s": s["sim_time_s"],
        "gap_raw_p95_mm": s["gap_error_mm"]["p95"],
        "flush_raw_p95_mm": s["flush_error_mm"]["p95"],
        "fused_readings": fused.get("fused_readings"),
        "gap_fused_p95_mm": (fused.get("gap_error_mm") or {}).get("p95"),
        "flush_fused_p95_mm": (fused.get("flush_error_mm") or {}).get("p95"),
        "straight": s["straight"],
        "wall_s": round(time.perf_counter() - t0, 1),
    }


def bounds(r: dict) -> dict:
    """Issue 13's fused bound on one run (None figures fail)."""

    def le(v, b) -> bool:
        return v is not None and v <= b

    return {
        "completed": bool(r["completed"]),
        f"gap_fused_p95_le_{GAP_P95_MM:g}mm": le(r["gap_fused_p95_mm"], GAP_P95_MM),
        f"flush_fused_p95_le_{FLUSH_P95_MM:g}mm": le(r["flush_fused_p95_mm"], FLUSH_P95_MM),
        f"coverage_ge_{COVERAGE_MIN:g}": r["coverage"] is not None and r["coverage"] >= COVERAGE_MIN,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="paper-sawtooth")
    ap.add_argument("--noise", default="randomized")
    ap.add_argument("--controller", default="continuous", choices=("continuous", "stepwise"))
    ap.add_argument("--seeds", default="1-3", help="seeds, e.g. 1-3 or 1,4,7")
    ap.add_argument("--out", type=Path, default=None, help="write the JSON here (and FILE.runs.jsonl beside it)")
    ap.add_argument("--resume", action="store_true", help="run only the seeds missing from FILE.runs.jsonl")
    args = ap.parse_args()
    seeds = _seeds(args.seeds)
    runs_path = args.out.with_suffix(".runs.jsonl") if args.out is not None else None
    done: dict[int, dict] = {}
    if runs_path is not None and runs_path.exists():
        if not args.resume:
            ap.error(f"{runs_path} exists: --resume to go on from it, or another --out")
        for line in runs_path.read_text("utf-8").splitlines():
            try:
                r = json.loads(line)
            except ValueError:
                continue  # a line cut off mid-write: that seed runs again
            if (r.get("world"), r.get("noise"), r.get("controller")) == (args.world, args.noise, args.controller):
                done[int(r["seed"])] = r
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    results = []
    for seed in seeds:
        r = done.get(seed)
        if r is None:
            r = one_run(args.world, args.noise, args.controller, seed)
            if runs_path is not None:
                with runs_path.open("a", encoding="utf-8") as f:
                    f.write(json.dumps(r, default=float) + "\n")
                    f.flush()
                    os.fsync(f.fileno())
        r = {**r, "bounds": bounds(r)}
        r["pass"] = all(r["bounds"].values())
        results.append(r)
    out = {
        "benchmark": "fused",
        "world": args.world,
        "noise": args.noise,
        "controller": args.controller,
        "seeds": seeds,
        "machine": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load_avg_1min_at_start": round(load0, 2),
            "load_avg_1min_at_end": round(os.getloadavg()[0], 2),
        },
        "wall_s": round(time.perf_counter() - t0, 1),
        "bounds": {"gap_fused_p95_mm": GAP_P95_MM, "flush_fused_p95_mm": FLUSH_P95_MM, "coverage_min": COVERAGE_MIN},
        "runs": results,
        "passed": sum(r["pass"] for r in results),
        "pass": all(r["pass"] for r in results),
    }
    text = json.dumps(out, indent=2, default=float)
    if args.out is not None:
        args.out.write_text(text + "\n", encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
