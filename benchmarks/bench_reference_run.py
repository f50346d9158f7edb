"""Wall time of the reference run (the project holds it to at most 60 s on the reference machine), as JSON.

    python benchmarks/bench_reference_run.py [--repeat N]

The reference run is ``seamtrack run`` with no options (stepwise controller,
paper-sawtooth, realistic noise, seed 1). It is timed as a user runs it: the
CLI in a fresh interpreter (``python -m seamtrack run --json --out DIR``), so
the figure includes start-up and imports, writing the run's folder (summary,
CSV, pictures), the results database (``./seamtrack.db``; the subprocess runs
in a scratch folder so it lands there, and ``$SEAMTRACK_DB`` is unset) and the
MCAP log, which are all on by default. A second measurement adds
``--no-record --no-log`` to show what recording costs.

The wall time is the subprocess's, start to exit; ``cpu_s`` is its user +
system CPU time (children included), which shows whether other load on the
machine stretched the wall time. ``load_avg_1min`` is read before each run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BOUND_S = 60.0
SRC = Path(__file__).resolve().parents[1] / "src"


def _env() -> dict:
    env = dict(os.environ)
    env.pop("SEAMTRACK_DB", None)
    env["PYTHONPATH"] = str(SRC) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def time_run(extra: list[str]) -> dict:
    """One `seamtrack run` in a fresh scratch folder: wall time, CPU time and what it reported."""
    with tempfile.TemporaryDirectory(prefix="seamtrack-ref-") as tmp:
        out = Path(tmp) / "run"
        cmd = [sys.executable, "-m", "seamtrack", "run", "--json", "--out", str(out), *extra]
        load = os.getloadavg()[0]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, cwd=tmp, env=_env(), capture_output=True, text=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        row = {
            "args": cmd[3:],
            "exit_code": proc.returncode,
            "wall_s": round(wall, 2),
            "cpu_s": round(cpu, 2),
            "load_avg_1min": round(load, 2),
        }
        if proc.returncode != 0:
            row["stderr"] = proc.stderr.strip().splitlines()[-5:]
            return row
        s = json.loads(proc.stdout.strip().splitlines()[-1])
        row.update(
            {
                "completed": s["completed"],
                "images": s["images"],
                "sim_time_s": round(s["sim_time_s"], 2),
                "mission_wall_s": round(s["wall_time_s"], 2),
                "corners": s.get("corners"),
                "recorded_db": (Path(tmp) / "seamtrack.db").exists(),
                "wrote_mcap": (out / "run.mcap").exists(),
            }
        )
        return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--repeat", type=int, default=1, help="runs of each kind (the slowest is reported against the bound)"
    )
    args = ap.parse_args()
    default = [time_run([]) for _ in range(args.repeat)]
    bare = [time_run(["--no-record", "--no-log"]) for _ in range(args.repeat)]
    ok = all(r["exit_code"] == 0 for r in default + bare)
    worst = max(r["wall_s"] for r in default)
    print(
        json.dumps(
            {
                "benchmark": "reference_run",
                "machine": {
                    "python": platform.python_version(),
                    "cpus": os.cpu_count(),
                    "platform": platform.platform(),
                },
                "bound_wall_s": BOUND_S,
                "default": default,
                "no_record_no_log": bare,
                "wall_s": worst,
                "wall_s_no_record_no_log": max(r["wall_s"] for r in bare),
                "pass": ok and worst <= BOUND_S and all(r.get("completed") for r in default),
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
