"""Creating a new results database is safe against many processes doing it at once (issue 11, item 6).

Four processes open the same new file at the same moment (a barrier releases
them together), each creates-or-opens it and adds a run; over 100 fresh files
not one may fail, and each file must end whole: our id and version, the
schema once, integrity ok, all four runs in it.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

from seamtrack.records.store import APPLICATION_ID, SCHEMA_VERSION, Store

_DRIVER = textwrap.dedent("""
    import multiprocessing as mp, sys, traceback
    from pathlib import Path
    from seamtrack.records.store import RunInfo, Store

    def worker(barrier, paths, q):
        fails = []
        for p in paths:
            barrier.wait()
            try:
                with Store(p, create=True) as st:
                    st.begin_run(RunInfo(controller="stepwise", simulated=True, software_version="race",
                                         tolerances_json="{}"))
            except Exception as exc:
                fails.append(f"{p.name}: {type(exc).__name__}: {exc}")
        q.put(fails)

    if __name__ == "__main__":
        root, n_files, n_proc = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
        paths = [root / f"race-{i}.db" for i in range(n_files)]
        ctx = mp.get_context("fork")
        barrier, q = ctx.Barrier(n_proc), ctx.Queue()
        procs = [ctx.Process(target=worker, args=(barrier, paths, q)) for _ in range(n_proc)]
        for p in procs:
            p.start()
        fails = [f for _ in procs for f in q.get(timeout=600)]
        for p in procs:
            p.join()
        print("\\n".join(fails))
""")


def test_a_four_way_creation_race_over_100_new_files_never_fails(tmp_path):
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(Path(__file__).parents[2] / "src"), os.environ.get("PYTHONPATH", "")]),
    }
    out = subprocess.run(
        [sys.executable, "-c", _DRIVER, str(tmp_path), "100", "4"], capture_output=True, text=True, env=env, timeout=600
    )
    assert out.returncode == 0, out.stderr[-2000:]
    failures = [line for line in out.stdout.splitlines() if line.strip()]
    assert failures == [], f"{len(failures)} of 400 opens failed, e.g. {failures[:5]}"
    for i in range(100):
        with Store(tmp_path / f"race-{i}.db") as st:
            c = st.conn
            assert c.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID
            assert st.schema_version == SCHEMA_VERSION
            assert c.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
            assert st.integrity_check() == "ok"
            assert len(st.runs()) == 4
