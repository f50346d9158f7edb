"""What recording costs a run: wall time without it, with the database, and with the MCAP log too (JSON).

    PYTHONPATH=src python benchmarks/bench_records.py [--repeats 2] [--continuous-images 600]

Runs the same simulated mission (same seed, so the same images and moves)
three ways and reports each one's wall time (the whole loop: rendering,
vision, control, recording) and the overhead over the bare run:

- ``bare``: no database, no log (``seamtrack run --no-record --no-log``);
- ``db``: every image committed to the SQLite database as it is taken;
- ``db_mcap``: and the MCAP log as ``seamtrack run`` writes it by default
  (every image of the stepwise run; every 5th camera frame of the continuous
  one, everything else for every frame), logged as each frame comes;
- ``db_mcap_every_frame`` (continuous only): the log keeping every camera
  frame (``--log-every 1``), 25 a second.

``overhead_pct`` is on wall time (what the issue's 10 % is about);
``cpu_overhead_pct`` on the process's CPU time (all threads).
The simulator runs many times faster than real time; ``real_time_cpu_pct``
is the extra CPU as a share of the run's simulated (= real) duration: the
load recording puts on the robot's computer in a real run.

for the reference stepwise run (~100 images) and a continuous run (the frame
rate stresses the per-image cost; ``--continuous-images`` caps it). Also the
per-image database commit time and the size of the files. The target is an
overhead of at most 10 % of the run's wall time.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

from seamtrack.assembly import make_controller
from seamtrack.mission import MissionParams, run_mission
from seamtrack.recording import default_log_every, sensor_text_of, start_recording
from seamtrack.robot.config import load_robot_config
from seamtrack.sensor.config import load_sensor_config
from seamtrack.sim.rig import build_sim_rig
from seamtrack.sim.world_file import load_world


def one_run(mode: str, controller: str, max_images: int, tmp: Path) -> dict:
    every = 1 if mode == "db_mcap_every_frame" else default_log_every(controller == "continuous")
    world, head, robot = load_world("paper-sawtooth"), load_sensor_config(None), load_robot_config(None)
    closed = bool(world.seams[0].closed)
    db, mcap = tmp / f"{mode}.db", tmp / f"{mode}.mcap"
    for p in (db, mcap):
        p.unlink(missing_ok=True)
    t0 = time.perf_counter()
    c0 = time.process_time()
    rec = None
    if mode != "bare":
        rec = start_recording(
            db_path=db,
            record=True,
            tolerances_path=None,
            mcap_path=mcap if mode.startswith("db_mcap") else None,
            live=None,
            world=world,
            head=head,
            sensor_text=sensor_text_of(None),
            robot=robot,
            controller=controller,
            noise="realistic",
            seed=1,
            simulated=True,
            log_every=every,
        )
    commit_s: list[float] = []

    def on_image(r):
        if rec is not None:
            t = time.perf_counter()
            rec.on_image(r)
            commit_s.append(time.perf_counter() - t)

    with build_sim_rig(world, head, robot, noise="realistic", seed=1) as rig:
        result = run_mission(
            rig.camera,
            rig.base,
            make_controller(controller, head, closed, robot.limits, odometry=robot.odometry),
            head,
            params=MissionParams(max_images=max_images),
            observer=rig.observer,
            on_image=on_image,
            on_frame=rec.on_frame if rec is not None else None,
        )
    t_loop = time.perf_counter() - t0
    if rec is not None:
        rec.finish(result, None)
    wall = time.perf_counter() - t0
    return {
        "wall_s": wall,
        "cpu_s": time.process_time() - c0,
        "loop_s": t_loop,
        "sim_time_s": result.sim_time_s,
        "images": len(result.records),
        "db_commit_ms_median": statistics.median(commit_s) * 1000 if commit_s else None,
        "db_bytes": db.stat().st_size + sum(p.stat().st_size for p in tmp.glob(f"{mode}.db-*")) if db.exists() else 0,
        "mcap_bytes": mcap.stat().st_size if mcap.exists() else 0,
    }


def bench(controller: str, max_images: int, repeats: int, tmp: Path) -> dict:
    runs: dict[str, list[dict]] = {"bare": [], "db": [], "db_mcap": []}
    if controller == "continuous":
        runs["db_mcap_every_frame"] = []
    one_run("db_mcap", controller, 5, tmp)  # warm-up: imports, caches, first allocations
    for _ in range(repeats):  # interleaved, so drift in the machine's speed hits all alike
        for mode in runs:
            runs[mode].append(one_run(mode, controller, max_images, tmp))
    out = {}
    bare = min(r["wall_s"] for r in runs["bare"])
    bare_cpu = min(r["cpu_s"] for r in runs["bare"])
    for mode, rs in runs.items():
        best = min(rs, key=lambda r: r["wall_s"])
        out[mode] = {
            **{k: (round(v, 4) if isinstance(v, float) else v) for k, v in best.items()},
            "overhead_pct": round(100.0 * (best["wall_s"] - bare) / bare, 2),
            "cpu_overhead_pct": round(100.0 * (min(r["cpu_s"] for r in rs) - bare_cpu) / bare_cpu, 2),
            # a real run lasts its simulated time: the extra CPU as a share of it
            "real_time_cpu_pct": round(100.0 * (min(r["cpu_s"] for r in rs) - bare_cpu) / best["sim_time_s"], 2),
        }
    out["images"] = runs["bare"][0]["images"]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--continuous-images", type=int, default=600)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        res = {
            "machine": {"python": platform.python_version(), "cpus": os.cpu_count(), "platform": platform.platform()},
            "repeats": args.repeats,
            "timing": "best of repeats; overhead relative to the best bare run",
            "stepwise": bench("stepwise", 20000, args.repeats, tmp),
            "continuous": bench("continuous", args.continuous_images, args.repeats, tmp),
            "target_overhead_pct": 10.0,
        }
    # the target is on recording as a run does it by default; every frame of a continuous run is shown beside it
    res["within_target"] = {
        f"{c}.{m}": res[c][m]["overhead_pct"] <= 10.0 for c in ("stepwise", "continuous") for m in ("db", "db_mcap")
    }
    res["load_average_1min"] = os.getloadavg()[0]  # other work on the machine skews wall times
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
