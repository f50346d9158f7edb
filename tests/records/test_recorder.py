"""From image records to rows: legs without a world model, truth kept beside the measurement."""

from __future__ import annotations

import dataclasses

from seamtrack.records.recorder import Recorder
from seamtrack.records.store import RunInfo, Store
from seamtrack.records.tolerances import Tolerances


def test_legs_from_odometry_match_the_true_legs_one_to_one(short_run, tmp_path):
    db, _, run_id, result = short_run
    with Store(db) as st:
        true = [(r["image_idx"], r["line"], r["leg"]) for r in st.readings(run_id)]
    with Store(tmp_path / "hw.db", create=True) as st:
        rid = st.begin_run(
            RunInfo(
                controller="stepwise", simulated=False, software_version="t", tolerances_json=Tolerances().to_json()
            )
        )
        rec = Recorder(st, rid)  # no locate: as on the robot
        for r in result.records:
            rec(dataclasses.replace(r, truth=None))
        rows = st.readings(rid)
    odom = [(r["image_idx"], r["line"], r["leg"]) for r in rows]
    assert [t[:2] for t in true] == [o[:2] for o in odom]
    assert {r["leg_source"] for r in rows} == {"odom"} and {r["s_frame"] for r in rows} == {"odom"}
    pairs = {(t[2], o[2]) for t, o in zip(true, odom, strict=True)}
    assert len({t for t, _ in pairs}) == len(pairs) == len({o for _, o in pairs}) >= 2  # corners were passed


def test_truth_is_stored_beside_the_measurement(short_run):
    db, _, run_id, result = short_run
    with Store(db) as st:
        images = st.images(run_id)
        readings = st.readings(run_id)
    assert len(images) == len(result.records)
    for row, rec in zip(images, result.records, strict=True):
        assert row["true_x_mm"] == rec.truth.pose.x and row["odom_x_mm"] == rec.odometry.pose.x
        assert row["case"] == rec.measurement.case
    # the simulated gaps are measured well: within 0.3 mm of the truth nearly everywhere
    err = [abs(r["gap_mm"] - r["true_gap_mm"]) for r in readings if r["gap_mm"] is not None and r["true_gap_mm"]]
    assert err and sorted(err)[int(0.9 * len(err))] < 0.3
    assert all(r["s_frame"] == "world" for r in readings if r["leg"] is not None)
