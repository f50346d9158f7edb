"""What a kill costs the run's MCAP log: SIGKILL at random moments of recorded runs (JSON).

    PYTHONPATH=src python benchmarks/bench_log_kill.py [--kills 6] [--seed 1]

Each kill starts a recorded simulated run (the same recording path as
`seamtrack run`: database and log) in a child process, which prints each
frame's index and the time (CLOCK_MONOTONIC, shared by the processes) as its
logging returns; the child is killed with SIGKILL at a random moment, 2-12 s
after its first frame. The log is then read as replay reads it (from the
front: every finished chunk) and compared with what was logged:

- ``lost``: frames logged before the kill that the log does not hold;
- ``max_lost_age_s``: how long before the kill the oldest lost frame was
  logged: the seconds of frames the kill cost. The writer finishes its open
  chunk every ``FLUSH_EVERY_S`` (records/mcap_log.py), so this should stay
  under that interval plus the flusher's wake-up delay on a loaded machine;
- ``replayed_is_prefix``: the frames read are 0..k-1, none missing in between.

For the stepwise reference run (every image logged), a continuous run
(every 5th frame's image), and a continuous run logging no images, where a
chunk takes ~20 s to fill and the flusher alone bounds the loss. The simulator runs faster than real time, which
makes this a harder test than the robot: more frames are logged per second.
Timing on this shared 2-core machine is noisy.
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
import time
from pathlib import Path

from seamtrack.records.mcap_log import CHUNK_BYTES, FLUSH_EVERY_S
from seamtrack.records.mcap_read import LogFile

ROOT = Path(__file__).parents[1]

_CHILD = textwrap.dedent("""
    import time
    from pathlib import Path
    from seamtrack import recording
    from seamtrack.assembly import RunSpec, run

    real = recording.Recording.on_frame

    def on_frame(self, rec, frame):
        real(self, rec, frame)
        print(rec.index, time.monotonic(), flush=True)

    recording.Recording.on_frame = on_frame
    tmp = Path({tmp!r})
    # the recording path of `seamtrack run` (database and log); log_every None: its default, else
    # frames logged without their image (chunks fill slowly)
    run(RunSpec(world="paper-sawtooth", controller={controller!r}, noise="realistic", seed=1, max_images=20000,
                write_folder=False, db_path=tmp / "runs.db", mcap_path=tmp / "run.mcap", log_every={log_every!r}))
""")


#: case -> (controller, log every n-th frame's image; None: as `seamtrack run` does). The third
#: logs no image (the first frame's only): a chunk then takes ~20 s to fill, so what bounds the
#: loss is the flusher alone, as on a slow real-time run.
CASES = {
    "stepwise": ("stepwise", None),
    "continuous": ("continuous", None),
    "continuous-no-images": ("continuous", 10**9),
}


def _frames_on_disk(path: Path) -> list[int]:
    topics: dict[int, str] = {}
    out = []
    for r in LogFile(path).records():
        name = type(r).__name__
        if name == "Channel":
            topics[r.id] = r.topic
        elif name == "Message" and topics.get(r.channel_id) == "/robot/command":
            out.append(json.loads(r.data)["image_idx"])
    return out


def one_kill(case: str, delay_s: float, tmp: Path) -> dict:
    controller, log_every = CASES[case]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}
    code = _CHILD.format(tmp=str(tmp), controller=controller, log_every=log_every)
    child = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env
    )
    logged: list[tuple[int, float]] = []
    first = child.stdout.readline().split()
    logged.append((int(first[0]), float(first[1])))
    os.set_blocking(child.stdout.fileno(), False)
    kill_at = logged[0][1] + delay_s
    while time.monotonic() < kill_at and child.poll() is None:
        time.sleep(0.01)
    t_kill = time.monotonic()
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=30)
    os.set_blocking(child.stdout.fileno(), True)
    for line in child.stdout.read().splitlines():
        if line.strip():
            i, t = line.split()
            logged.append((int(i), float(t)))
    on_disk = set(_frames_on_disk(tmp / "run.mcap"))
    lost = [(i, t) for i, t in logged if i not in on_disk]
    return {
        "case": case,
        "kill_after_s": round(delay_s, 3),
        "frames_logged": len(logged),
        "frames_on_disk": len(on_disk),
        "lost": len(lost),
        "max_lost_age_s": round(max((t_kill - t for _, t in lost), default=0.0), 3),
        "replayed_is_prefix": sorted(on_disk) == list(range(len(on_disk))),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kills", type=int, default=6, help="kills per controller")
    ap.add_argument("--seed", type=int, default=1, help="seed of the kill moments")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    runs = []
    for case in CASES:
        for _ in range(args.kills):
            with tempfile.TemporaryDirectory() as d:
                runs.append(one_kill(case, rng.uniform(2.0, 12.0), Path(d)))
    by = {c: [r for r in runs if r["case"] == c] for c in CASES}
    print(
        json.dumps(
            {
                "benchmark": "log_kill",
                "host": platform.node(),
                "python": platform.python_version(),
                "flush_every_s": FLUSH_EVERY_S,
                "chunk_bytes": CHUNK_BYTES,
                "summary": {
                    c: {
                        "kills": len(v),
                        "worst_lost_age_s": max(r["max_lost_age_s"] for r in v),
                        "worst_lost_frames": max(r["lost"] for r in v),
                        "all_prefix": all(r["replayed_is_prefix"] for r in v),
                    }
                    for c, v in by.items()
                },
                "runs": runs,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
