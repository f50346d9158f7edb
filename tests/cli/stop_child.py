"""A `seamtrack run` that signals itself at a chosen moment (driven by tests/cli/test_run_signals.py).

    python stop_child.py MOMENT SIGNAL EVENTS.json -- RUN ARGS...

MOMENT is where the signal is sent from: ``setup`` (the records just opened, before the
mission), ``commit`` (inside the database write of image 3), ``logging`` (inside the MCAP
log of image 3), ``serial`` (inside a SIM_STEP exchange on the serial link), ``summary``
(after the mission, while the summary is computed) or ``writing`` (while the run folder is
written). The run is cut at 8 images (a short mission). Every command frame the virtual MCU
receives is noted with its time, and written to EVENTS.json with the signal's time on exit.
"""

import functools
import json
import os
import sys
import time

moment, signum, events_path = sys.argv[1], int(sys.argv[2]), sys.argv[3]
run_args = sys.argv[sys.argv.index("--") + 1 :]
events = {"frames": [], "signal_t": None}


def fire():
    if events["signal_t"] is None:
        events["signal_t"] = time.monotonic()
        os.kill(os.getpid(), signum)
        time.sleep(0.05)  # let the watcher thread act while this thread is "blocked" here


def at_call(owner, name, n=1, pass_index=None):
    real = getattr(owner, name)
    count = {"n": 0}

    @functools.wraps(real)
    def wrapper(*a, **k):
        count["n"] += 1
        if count["n"] == n:
            fire()
        return real(*a, **k)

    setattr(owner, name, wrapper)


import seamtrack.mission as mission  # noqa: E402
from seamtrack.sim import mcu  # noqa: E402

mission.MissionParams = functools.partial(mission.MissionParams, max_images=8)
real_receive = mcu.Firmware.receive


def receive(self, msg):
    events["frames"].append((time.monotonic(), type(msg).__name__))
    return real_receive(self, msg)


mcu.Firmware.receive = receive

if moment == "setup":
    from seamtrack import assembly  # the run assembly opens the records

    real_start = assembly.start_recording
    assembly.start_recording = lambda *a, **k: (real_start(*a, **k), fire())[0]
elif moment == "commit":
    from seamtrack.records.recorder import Recorder

    at_call(Recorder, "__call__", n=3)
elif moment == "logging":
    from seamtrack.records.mcap_log import RunLog

    at_call(RunLog, "_log_image", n=3)
elif moment == "serial":
    from seamtrack.robot.serial_base import SerialBase

    at_call(SerialBase, "_step", n=15)
elif moment == "summary":
    import seamtrack.summary as summary

    at_call(summary, "summarize")
elif moment == "writing":
    import seamtrack.summary as summary

    at_call(summary, "write_run_folder")
else:
    raise SystemExit(f"unknown moment {moment}")

from seamtrack.cli import run  # noqa: E402

sys.argv = ["seamtrack", *run_args]
try:
    run()
finally:
    with open(events_path, "w") as fh:
        json.dump(events, fh)
