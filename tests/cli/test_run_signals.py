"""Ctrl-C and SIGTERM at many moments of `seamtrack run` (issue 11 items 1, 3, 10, 11): the wheels
are stopped first (STOP at the MCU, no motion command after the signal), then the records are
closed cleanly (the run row ended, the summary written, the log readable), and the exit code
says how the run ended. On the old code a SIGINT inside the log was swallowed (the run drove on,
exit 0) and a SIGTERM killed the process at once (no STOP, the row left open, exit -15)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from seamtrack.records.store import Store

CHILD = Path(__file__).with_name("stop_child.py")
SRC = Path(__file__).parents[2] / "src"
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in [str(SRC), os.environ.get("PYTHONPATH", "")] if p)}

# (moment, signal, during the mission?) — each moment once, the two signals alternated
CASES = [
    ("setup", signal.SIGTERM, True),
    ("commit", signal.SIGINT, True),
    ("logging", signal.SIGINT, True),
    ("logging", signal.SIGTERM, True),
    ("serial", signal.SIGTERM, True),
    ("summary", signal.SIGINT, False),
    ("writing", signal.SIGTERM, False),
]


def _read_log_images(path: Path) -> int:
    from seamtrack.records.replay import read_log

    _, frames = read_log(path)
    return sum(1 for _ in frames)


@pytest.mark.timeout(240)
@pytest.mark.parametrize("moment,signum,in_mission", CASES, ids=[f"{m}-{s.name}" for m, s, _ in CASES])
def test_a_signal_stops_the_wheels_first_then_closes_the_records(tmp_path, moment, signum, in_mission):
    events = tmp_path / "events.json"
    out, db = tmp_path / "run", tmp_path / "runs.db"
    args = [
        "run",
        "--world",
        "straight",
        "--controller",
        "continuous",
        "--link",
        "serial",
        "--log-every",
        "1",
        "--out",
        str(out),
        "--db",
        str(db),
        "--json",
    ]
    p = subprocess.run(
        [sys.executable, str(CHILD), moment, str(int(signum)), str(events), "--", *args],
        capture_output=True,
        text=True,
        env=ENV,
        timeout=230,
    )
    assert "Traceback" not in p.stderr, p.stderr[-3000:]
    ev = json.loads(events.read_text())
    t_sig = ev["signal_t"]
    assert t_sig is not None, "the moment was never reached"
    frames = ev["frames"]
    motion_after = [n for t, n in frames if t > t_sig and n in ("Velocity", "Move")]
    assert not motion_after, f"{len(motion_after)} motion commands reached the MCU after the signal"
    with Store(db) as st:
        (run,) = st.runs()
        assert run["ended"] is not None, "the run row was left open"
    summary = json.loads((out / "summary.json").read_text())
    assert _read_log_images(out / "run.mcap") == summary["images"]  # the log finished, every image in it
    if in_mission:
        assert p.returncode == 128 + signum, (p.returncode, p.stderr[-2000:])
        assert run["ended"] == "interrupted" and summary["ended"] == "interrupted"
        # a STOP reached the MCU after the signal (the emergency stop, then the mission's own)
        assert [n for t, n in frames if t >= t_sig and n == "Stop"]
    else:
        # after the mission: the request is deferred, the records finish; the code is the run's (8 images: limit)
        assert run["ended"] == "limit" and p.returncode == 4, (p.returncode, p.stderr[-2000:])


@pytest.fixture(scope="module")
def robot_frames(tmp_path_factory):
    """A folder camera's frames: the straight world's seam as the robot would see it driving."""
    import math

    import cv2

    from seamtrack.geometry import Pose2
    from seamtrack.sensor.config import load_sensor_config
    from seamtrack.sim.render import Renderer
    from seamtrack.sim.world_file import load_world

    folder = tmp_path_factory.mktemp("frames")
    world = load_world("straight")
    r, s = Renderer(world, load_sensor_config(None), "realistic", 3), world.start
    for i in range(100):  # 4 s at 40 ms a frame: long enough to be signalled mid-run
        d = 6.0 * (i % 10)
        cv2.imwrite(
            str(folder / f"f{i:04d}.png"), r.render(Pose2(s.x + d * math.cos(s.yaw), s.y + d * math.sin(s.yaw), s.yaw))
        )
    return folder


@pytest.mark.timeout(240)
def test_sigterm_on_the_robot_code_path_puts_stop_on_the_wire_before_exit(tmp_path, robot_frames):
    """Folder camera, SerialBase in hardware mode, the MCU on a pty (here, observed at its end)."""
    from seamtrack.robot.config import load_robot_config
    from seamtrack.sim.mcu import VirtualMcu
    from seamtrack.sim.slip_base import SlipPlant

    with VirtualMcu(SlipPlant(load_robot_config(), profile="ideal"), clock="realtime") as mcu:
        seen: list[tuple[float, str]] = []
        mcu.on_receive = lambda t, m: seen.append((t, type(m).__name__))
        child = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "seamtrack",
                "run",
                "--camera",
                f"folder:{robot_frames}",
                "--base",
                f"serial:{mcu.device}",
                "--controller",
                "continuous",
                "--out",
                str(tmp_path / "run"),
                "--db",
                str(tmp_path / "runs.db"),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=ENV,
        )
        try:
            deadline = time.monotonic() + 200
            while sum(n == "Velocity" for _, n in seen) < 5 and time.monotonic() < deadline:
                time.sleep(0.01)  # until the robot is driving
            assert sum(n == "Velocity" for _, n in seen) >= 5, "the run never started driving"
            t_sig = time.monotonic()
            child.send_signal(signal.SIGTERM)
            _, err = child.communicate(timeout=200)
            t_exit = time.monotonic()
        finally:
            if child.poll() is None:
                child.kill()
        time.sleep(0.05)
        stops = [t for t, n in seen if n == "Stop" and t >= t_sig]
        assert stops and stops[0] < t_exit, "no STOP on the wire before the process ended"
        assert not [n for t, n in seen if t > stops[0] and n in ("Velocity", "Move")]
        assert child.returncode == 143, err[-2000:]
        with mcu.locked():
            assert not mcu.firmware.faults  # closed cleanly: no watchdog trip after the ramp
    with Store(tmp_path / "runs.db") as st:
        (run,) = st.runs()
        assert run["ended"] == "interrupted" and "SIGTERM" in (st.run(run["id"]).get("reason") or "")
    assert (tmp_path / "run" / "summary.json").exists()
