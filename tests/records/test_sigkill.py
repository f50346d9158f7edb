"""A recording run killed with SIGKILL keeps every image up to its last, and the file opens clean."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from seamtrack.records.store import Store

_CHILD = textwrap.dedent("""
    from pathlib import Path
    from seamtrack.assembly import RunSpec, run

    def on_image(rec):              # called once the recording has committed the image
        print(rec.index, flush=True)

    tmp = Path({tmp!r})
    run(RunSpec(world="paper-sawtooth", controller="stepwise", seed=1, max_images=400, write_folder=False,
                db_path=tmp / "runs.db", mcap_path=tmp / "run.mcap"), on_image=on_image)
""")


def test_sigkill_mid_run_keeps_every_image_before_it(tmp_path):
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(Path(__file__).parents[2] / "src"), os.environ.get("PYTHONPATH", "")]),
    }
    code = _CHILD.format(tmp=str(tmp_path))
    child = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    )
    committed = []
    deadline = time.monotonic() + 120
    try:
        while len(committed) < 12 and time.monotonic() < deadline:
            line = child.stdout.readline()
            if not line:
                break
            committed.append(int(line))
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=30)
    assert len(committed) >= 12, child.stderr.read()[-2000:]
    assert child.returncode == -signal.SIGKILL

    with Store(tmp_path / "runs.db") as st:
        assert st.integrity_check() == "ok"
        (run,) = st.runs()
        assert run["state"] == "killed" and run["ended"] is None
        idx = [i["image_idx"] for i in st.images(run["id"])]
        # every image reported committed is there; at most the one in flight at the kill more
        assert idx[: len(committed)] == committed
        assert idx == list(range(len(idx))) and len(idx) - len(committed) <= 1
        readings = st.readings(run["id"])
        assert {r["image_idx"] for r in readings} <= set(idx)
