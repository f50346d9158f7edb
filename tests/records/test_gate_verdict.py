"""The verdict counts only crossings that passed the vision's gate (issue 11 item 4).

A run whose camera also saw bright reflections on seamless skin: before the
gate, each such frame gave readings with |flush| of millimetres and turned the
run's verdict to FAIL. The frames are recorded through the same Recorder as a
run; the readings (what the verdict judges) hold none of the refused
crossings, which stay in the images' measurement for the log.
"""

from __future__ import annotations

import dataclasses
import json

from seamtrack.records.recorder import Recorder
from seamtrack.records.report import judge
from seamtrack.records.store import RunInfo, Store
from seamtrack.records.tolerances import Tolerances


def test_reflections_add_no_reading_and_do_not_fail_the_run(short_run, tmp_path):
    from seamtrack.sensor import reference_head
    from seamtrack.sim.clutter import fuzz_frame, fuzz_renderer
    from seamtrack.sim.world_file import load_world
    from seamtrack.vision import measure

    _, _, _, result = short_run
    head = reference_head()
    r = fuzz_renderer("reflection-no-laser", 11, load_world("plain"), head)
    template = result.records[0]
    with Store(tmp_path / "clutter.db", create=True) as st:
        rid = st.begin_run(
            RunInfo(
                controller="stepwise", simulated=False, software_version="t", tolerances_json=Tolerances().to_json()
            )
        )
        rec = Recorder(st, rid)
        refused = 0
        for i in range(16):
            m = measure(fuzz_frame("reflection-no-laser", i, r), head)
            refused += len(m.refused)
            rec(dataclasses.replace(template, index=i, measurement=m, truth=None))
        readings = st.readings(rid)
        images = st.images(rid)
        run = st.run(rid)
    assert readings == []
    assert judge(run, readings, Tolerances())["verdict"] != "fail"
    # nothing lost: what the gate refused is in the images' measurements, with why
    logged = [c for row in images for c in json.loads(row["measurement"]).get("refused", [])]
    assert len(logged) == refused  # (issue 13's darkness rules may leave nothing to refuse)
