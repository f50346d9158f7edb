"""What the campaign machinery costs over the bare runs (JSON).

    PYTHONPATH=src python benchmarks/bench_campaign.py [--runs 50] [--images 12]

The same runs (the straight world, both controllers, seeds 1..runs/2, each
stopped after ``--images`` images) two ways, on one core each:

- ``bare``: one process calls :func:`seamtrack.assembly.run` on each run's
  spec in turn, nothing else (after one warm-up run, not counted);
- ``campaign``: ``run_campaign`` on the local pool with one worker: the spec expanded, each run shipped
  to a worker, its summary and
  figures computed, its line appended and fsynced to the manifest.

``overhead_pct`` = (campaign wall − engine start-up − bare wall) / bare wall
— the target is at most 5 % on at least 50 runs; the engine's start-up (the
pool's processes up and the package imported in them) is reported apart.
``in_campaign_overhead_pct`` measures the same within the campaign's own
pass, immune to the machine's drift between passes: (campaign wall − engine
start-up − the sum of each run's time inside ``assembly.run``, as the worker
timed it) over that sum — what the campaign adds around the runs.
``cpu_overhead_pct`` compares CPU time (this process and its children), which
other work on a shared machine disturbs less than wall time. Timing on a
loaded machine is noisy: ``load_avg_1min`` says what else was running, and
the bare runs are timed before and after the campaign to show the drift.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import tempfile
import time
from pathlib import Path


def _cpu_s() -> float:
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def bare(runs: list[dict], base_dir: Path) -> dict:
    from seamtrack.assembly import run
    from seamtrack.campaign.execute import run_spec_of

    t0, c0 = time.perf_counter(), _cpu_s()
    for p in runs:
        run(run_spec_of(p, base_dir))
    return {"wall_s": time.perf_counter() - t0, "cpu_s": _cpu_s() - c0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--images", type=int, default=12)
    args = ap.parse_args()

    from seamtrack.campaign.engines import LocalPool
    from seamtrack.campaign.execute import init_worker
    from seamtrack.campaign.manifest import read_manifest
    from seamtrack.campaign.runner import run_campaign
    from seamtrack.campaign.spec import parse_spec

    init_worker()  # the bare runs on one OpenCV thread too, as each campaign worker is
    seeds = max(1, args.runs // 2)
    text = (
        f'[campaign]\nname = "bench"\nworlds = ["straight"]\ncontrollers = ["continuous", "stepwise"]\n'
        f"seeds = {{from = 1, to = {seeds}}}\nmax_images = {args.images}\n"
    )
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as d:
        spec = parse_spec(text, base_dir=Path(d))
        runs = spec.runs()
        bare([runs[0]], Path(d))  # warm-up: imports, caches
        before = bare(runs, Path(d))
        t0, c0 = time.perf_counter(), _cpu_s()
        status = run_campaign(spec, Path(d) / "c", lambda: LocalPool(1))
        camp = {"wall_s": time.perf_counter() - t0, "cpu_s": _cpu_s() - c0}
        in_run = sum(ln["run_s"] for ln in read_manifest(Path(d) / "c" / "manifest.jsonl"))
        after = bare(runs, Path(d))
    start = status.engine["start_s"]
    bare_wall = min(before["wall_s"], after["wall_s"])
    bare_cpu = min(before["cpu_s"], after["cpu_s"])
    out = {
        "benchmark": "campaign",
        "machine": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load_avg_1min_at_start": round(load0, 2),
            "load_avg_1min_at_end": round(os.getloadavg()[0], 2),
        },
        "runs": len(runs),
        "images_per_run": args.images,
        "workers": 1,
        "bare": {
            "before_wall_s": round(before["wall_s"], 2),
            "after_wall_s": round(after["wall_s"], 2),
            "before_cpu_s": round(before["cpu_s"], 2),
            "after_cpu_s": round(after["cpu_s"], 2),
        },
        "campaign": {
            "wall_s": round(camp["wall_s"], 2),
            "cpu_s": round(camp["cpu_s"], 2),
            "engine_start_s": start,
            "errors": status.errors,
            "runs_own_wall_s": round(status.run_wall_s, 2),
            "runs_in_assembly_run_s": round(in_run, 2),
        },
        "overhead_pct": round(100.0 * (camp["wall_s"] - start - bare_wall) / bare_wall, 2),
        "in_campaign_overhead_pct": round(100.0 * (camp["wall_s"] - start - in_run) / in_run, 2),
        "cpu_overhead_pct": round(100.0 * (camp["cpu_s"] - bare_cpu) / bare_cpu, 2),
        "target_overhead_pct": 5.0,
        "timing": "wall and CPU on a shared machine: noisy; best of the bare runs before and after",
    }
    out["within_target"] = out["overhead_pct"] <= 5.0
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
