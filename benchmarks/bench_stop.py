"""Signal to STOP on the wire: the worst time over many signals at random moments of runs, as JSON.

    PYTHONPATH=src python benchmarks/bench_stop.py [--signals 1000] [--frames 12] [--seed 1]

The robot's code path, as ``seamtrack run --camera folder:DIR --base serial:DEVICE``
runs on the robot: a worker process runs the CLI's ``run`` command again and again
(in-process, so that 1 000 runs do not cost 1 000 interpreter starts), with a folder
camera of rendered frames and a SerialBase in hardware mode on a pseudo-terminal;
the virtual MCU (real-time clock, as hardware) runs in *this* process and observes
every frame it receives. For each run this process sends one SIGINT or SIGTERM
(half each, at random) to the worker at a random moment, and measures, at the MCU:

- for a signal while the wheels may be turning (after the run's first motion
  command, before its STOP): the time from ``os.kill`` to the arrival of the
  first STOP frame after it (``latency_ms``: median, p95, p99, max) — both ends
  on this machine's one monotonic clock;
- for every signal: that no VELOCITY or MOVE reached the MCU after the STOP with a seq newer than the
  STOP's, i.e. one the MCU would execute
  (``motion_executable_after_stop``, must be 0; one written just before the signal
  and read by the MCU after the STOP is older and refused as stale:
  ``late_motion_refused_as_stale``), and, from the worker, that the run's row
  was ended, its summary written, and the exit code the one documented
  (docs/stopping.md).

Moments: 80 % uniform over the time the base is open (from the worker's word that
it opened, over the open time of warm-up runs), 20 % uniform over a whole run from
its start (set-up, mission, closing, the post-mission writing), so that every phase
is hit. A draw that falls after the run has ended sends nothing and is drawn again:
the count is of signals sent.
Timing on a loaded machine is noisy; the bound aimed at is 50 ms (the MCU's watchdog,
250 ms, is the backstop).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import signal
import subprocess
import sys
import tempfile
import textwrap
import threading
import time
from pathlib import Path

from seamtrack.robot.config import load_robot_config
from seamtrack.sim.mcu import VirtualMcu
from seamtrack.sim.slip_base import SlipPlant

BOUND_MS = 50.0

# The worker: runs `seamtrack run` in a loop on "go" lines; reports phase times (monotonic,
# the same clock as ours) and what the run left behind, one JSON line per run.
_WORKER = textwrap.dedent(r"""
    import json, sys, time, signal
    from pathlib import Path
    from seamtrack.stopping import StopSwitch, install_stop_signals
    from seamtrack.cli import main
    import seamtrack.mission as mission
    from seamtrack.robot import serial_base
    from seamtrack.records.store import Store

    install_stop_signals(StopSwitch())  # a signal that lands between runs is harmless
    phases = {}
    real_init, real_close, real_run = serial_base.SerialBase.__init__, serial_base.SerialBase.close, mission.run_mission
    real_estop = serial_base.SerialBase.emergency_stop

    def estop(self):
        t = time.monotonic()
        real_estop(self)
        phases.setdefault("estop_written", []).append((t, time.monotonic()))

    def init(self, *a, **k):
        real_init(self, *a, **k)
        phases["base_open"] = time.monotonic()
        print(json.dumps({"base_open": phases["base_open"]}), flush=True)

    def close(self):
        phases.setdefault("base_closing", time.monotonic())
        real_close(self)
        phases["base_closed"] = time.monotonic()

    def run(*a, **k):
        phases["mission_start"] = time.monotonic()
        try:
            return real_run(*a, **k)
        finally:
            phases["mission_end"] = time.monotonic()

    serial_base.SerialBase.__init__, serial_base.SerialBase.close, mission.run_mission = init, close, run
    serial_base.SerialBase.emergency_stop = estop
    device, frames, work = sys.argv[1], sys.argv[2], Path(sys.argv[3])
    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        k = int(line)
        phases.clear()
        out, db = work / f"run{k}", work / "runs.db"
        phases["start"] = time.monotonic()
        print(json.dumps({"started": k, "t": phases["start"]}), flush=True)
        code = main.main(["run", "--camera", f"folder:{frames}", "--base", f"serial:{device}",
                          "--controller", "continuous", "--out", str(out), "--db", str(db), "--json"],
                         standalone_mode=False)
        phases["done"] = time.monotonic()
        with Store(db) as st:
            row = st.runs()[0]
        summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else None
        print(json.dumps({"run": k, "code": code or 0, "phases": phases, "ended": row["ended"],
                          "reason": row.get("reason"),
                          "summary": summary is not None, "log": (out / "run.mcap").exists()}), flush=True)
""")


def render_frames(folder: Path, n: int, seed: int) -> None:
    """n realistic frames along the straight world's seam, 6 mm apart (the camera's view as the robot drives)."""
    import math

    import cv2

    from seamtrack.geometry import Pose2
    from seamtrack.sensor.config import load_sensor_config
    from seamtrack.sim.render import Renderer
    from seamtrack.sim.world_file import load_world

    world = load_world("straight")
    r = Renderer(world, load_sensor_config(None), "realistic", seed)
    s = world.start
    folder.mkdir(parents=True, exist_ok=True)
    for i in range(n):
        d = 6.0 * i
        pose = Pose2(s.x + d * math.cos(s.yaw), s.y + d * math.sin(s.yaw), s.yaw)
        cv2.imwrite(str(folder / f"frame{i:04d}.png"), r.render(pose))


def _pct(values, q):
    s = sorted(values)
    return s[min(len(s) - 1, round(q * (len(s) - 1)))] if s else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--signals", type=int, default=1000, help="signals to send, one per run")
    ap.add_argument("--frames", type=int, default=12, help="frames in the folder camera (a run's length, 40 ms each)")
    ap.add_argument("--warmup", type=int, default=3, help="runs without a signal, to time the phases")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = random.Random(args.seed)
    cfg = load_robot_config()
    t_bench = time.monotonic()
    with (
        tempfile.TemporaryDirectory(prefix="bench_stop.") as tmp,
        VirtualMcu(SlipPlant(cfg, profile="ideal"), clock="realtime") as mcu,
    ):
        work = Path(tmp)
        render_frames(work / "frames", args.frames, args.seed)
        seen: list[tuple[float, str, int]] = []
        lock = threading.Lock()

        def tap(t, m):
            with lock:
                seen.append((t, type(m).__name__, m.seq))

        mcu.on_receive = tap
        env = {
            **os.environ,
            "PYTHONPATH": os.pathsep.join(
                p for p in [str(Path(__file__).parents[1] / "src"), os.environ.get("PYTHONPATH", "")] if p
            ),
        }
        worker = subprocess.Popen(
            [sys.executable, "-c", _WORKER, mcu.device, str(work / "frames"), str(work)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            env=env,
            bufsize=1,
        )
        lines: list[dict] = []
        got = threading.Condition()

        def reader():
            for line in worker.stdout:
                if line.startswith("{"):
                    with got:
                        lines.append(json.loads(line))
                        got.notify_all()
            with got:
                lines.append({"eof": True})
                got.notify_all()

        threading.Thread(target=reader, daemon=True).start()

        def next_line(key, timeout=120.0):
            end = time.monotonic() + timeout
            with got:
                while True:
                    for i, d in enumerate(lines):
                        if key in d or "eof" in d:
                            return lines.pop(i)
                    left = end - time.monotonic()
                    if left <= 0:
                        raise TimeoutError(f"the worker did not report {key!r}")
                    got.wait(left)

        next_line("ready")
        k = 0

        def run_once(delay: tuple[str, float] | None, signum: int):
            nonlocal k
            k += 1
            with lock:
                seen.clear()
            worker.stdin.write(f"{k}\n")
            worker.stdin.flush()
            started = next_line("started")
            t_sig = None
            if delay is not None:
                since, dt = delay
                if since == "base_open":
                    opened = next_line("base_open")
                    target = opened["base_open"] + dt
                else:
                    target = started["t"] + dt
                with got:
                    while time.monotonic() < target and not any("run" in d for d in lines):
                        got.wait(max(0.0, min(0.002, target - time.monotonic())))
                    finished_first = any("run" in d for d in lines)
                if not finished_first:
                    t_sig = time.monotonic()
                    os.kill(worker.pid, signum)
            done = next_line("run")
            time.sleep(0.02)  # the last frames of the run reach the MCU's thread
            with lock:
                frames = list(seen)
            return done, t_sig, frames

        def warm_once():
            out = run_once(None, 0)[0]
            next_line("base_open", timeout=1.0)  # consumed: nobody waited for it
            return out

        ph = [warm_once()["phases"] for _ in range(args.warmup)]
        open_s = sorted(p["base_closed"] - p["base_open"] for p in ph)[len(ph) // 2]
        whole = sorted(p["done"] - p["start"] for p in ph)[len(ph) // 2]

        latencies, results, to_call, to_mcu = [], [], [], []
        ended_counts: dict[str, int] = {}
        other_reasons: list[str] = []
        counts = {"moving": 0, "idle": 0, "not_sent": 0}
        problems: list[dict] = []
        while len(results) < args.signals:
            signum = rng.choice([signal.SIGINT, signal.SIGTERM])
            delay = (
                ("base_open", rng.uniform(0.0, open_s)) if rng.random() < 0.8 else ("start", rng.uniform(0.0, whole))
            )
            done, t_sig, frames = run_once(delay, signum)
            with got:  # a base_open line the draw did not wait for
                lines[:] = [d for d in lines if "base_open" not in d]
            p = done["phases"]
            if t_sig is None:
                counts["not_sent"] += 1
                continue
            motion = [t for t, n, _ in frames if n in ("Velocity", "Move")]
            stops = [(t, q) for t, n, q in frames if n == "Stop"]
            moving = bool(motion) and motion[0] < t_sig and not any(motion[-1] < s < t_sig for s, _ in stops)
            first_stop = next(((s, q) for s, q in stops if s >= t_sig), None)
            # A motion command that reaches the MCU after the STOP is executed only if its seq is
            # newer than the STOP's (docs/protocol.md section 5): an older one is refused as stale.
            after = [
                t
                for t, n, q in frames
                if n in ("Velocity", "Move")
                and first_stop is not None
                and t > first_stop[0]
                and 0 < (q - first_stop[1]) % 65536 < 32768
            ]
            if first_stop is None:
                after = [t for t in motion if t > t_sig]
            refused_late = sum(
                1
                for t, n, q in frames
                if n in ("Velocity", "Move")
                and first_stop is not None
                and t > first_stop[0]
                and not 0 < (q - first_stop[1]) % 65536 < 32768
            )
            counts["late_motion_refused_as_stale"] = counts.get("late_motion_refused_as_stale", 0) + refused_late
            phase = (
                "set-up"
                if t_sig < p.get("mission_start", 1e18)
                else "mission"
                if t_sig < p.get("mission_end", 1e18)
                else "closing"
                if t_sig < p.get("base_closed", 1e18)
                else "writing"
            )
            rec = {
                "signal": signal.Signals(signum).name,
                "phase": phase,
                "moving": moving,
                "code": done["code"],
                "ended": done["ended"],
                "summary": done["summary"],
            }
            ended_counts[done["ended"] or "open"] = ended_counts.get(done["ended"] or "open", 0) + 1
            if done["ended"] not in ("interrupted", None) and len(other_reasons) < 5:
                other_reasons.append(f"{phase}: {done['ended']}: {done.get('reason')}")
            if moving:
                counts["moving"] += 1
                rec["latency_ms"] = (first_stop[0] - t_sig) * 1000.0 if first_stop else None
                if first_stop:
                    latencies.append(rec["latency_ms"])
                    # where the time went: signal -> the worker's watcher calls emergency_stop, and
                    # the frame written -> read by the MCU's thread (here, on the same loaded machine)
                    calls = [c for c in p.get("estop_written", []) if c[0] >= t_sig]
                    if calls:
                        to_call.append((calls[0][0] - t_sig) * 1000.0)
                        to_mcu.append((first_stop[0] - calls[0][1]) * 1000.0)
            else:
                counts["idle"] += 1
            expected_code = (128 + signum) if done["ended"] == "interrupted" else None
            bad = (
                after
                or (moving and rec.get("latency_ms") is None)
                or done["ended"] is None
                or not done["summary"]
                or (expected_code is not None and done["code"] != expected_code)
            )
            if bad:
                problems.append({**rec, "motion_after_signal": len(after), "phases": p, "t_sig": t_sig})
            results.append(rec)
        worker.stdin.close()
        worker.wait(timeout=60)

    by_phase: dict[str, int] = {}
    for r in results:
        by_phase[r["phase"]] = by_phase.get(r["phase"], 0) + 1
    report = {
        "benchmark": "bench_stop",
        "what": "time from a SIGINT/SIGTERM to the first STOP frame at the MCU, robot code path "
        "(folder camera, SerialBase hardware mode on a pty, virtual MCU real-time clock)",
        "signals_sent": len(results),
        "runs": k,
        "signals_not_sent_run_already_over": counts["not_sent"],
        "signals_while_moving": counts["moving"],
        "signals_while_idle": counts["idle"],
        "by_phase": by_phase,
        "latency_ms": {
            "median": _pct(latencies, 0.5),
            "p95": _pct(latencies, 0.95),
            "p99": _pct(latencies, 0.99),
            "max": max(latencies) if latencies else None,
        },
        "latency_split_ms": {
            "signal_to_emergency_stop_call": {
                "median": _pct(to_call, 0.5),
                "p95": _pct(to_call, 0.95),
                "max": max(to_call) if to_call else None,
            },
            "frame_written_to_read_by_mcu": {
                "median": _pct(to_mcu, 0.5),
                "p95": _pct(to_mcu, 0.95),
                "max": max(to_mcu) if to_mcu else None,
            },
        },
        "runs_ended": ended_counts,
        "other_endings": other_reasons,
        "bound_ms": BOUND_MS,
        "within_bound": bool(latencies) and max(latencies) <= BOUND_MS,
        "over_bound": sum(v > BOUND_MS for v in latencies),
        "motion_executable_after_stop": sum(p.get("motion_after_signal", 0) for p in problems),
        "late_motion_refused_as_stale": counts.get("late_motion_refused_as_stale", 0),
        "runs_with_a_problem": len(problems),
        "problems": problems[:10],
        "exit_codes": sorted({r["code"] for r in results}),
        "frames_per_run": args.frames,
        "seed": args.seed,
        "wall_s": round(time.monotonic() - t_bench, 1),
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(), "load_1min": os.getloadavg()[0]},
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
