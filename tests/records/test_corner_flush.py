"""Readings at corners: flush stored relative to the seam's direction of travel, placed on their own leg.

On the reference piece, before its acute corners, the stripes cross the next
leg running back towards the robot: the vision reads that leg's flush as the
robot sees it (its right panel minus its left), which has the panels' sides
swapped. Stored, a flush must be the seam's own (right of its direction of
travel minus left), so that it does not flip sign over the stretch.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from seamtrack.geometry import Pose2
from seamtrack.recording import _locate_fn
from seamtrack.records.recorder import Recorder
from seamtrack.records.store import RunInfo, Store
from seamtrack.records.tolerances import Tolerances
from seamtrack.sensor.config import load_sensor_config
from seamtrack.sim.render import Renderer
from seamtrack.sim.truth import truth_at
from seamtrack.sim.world_file import load_world
from seamtrack.vision import measure


@pytest.fixture(scope="module")
def corner_records(short_run):
    """Step records of frames before the reference piece's acute corners, where the stripes
    cross the next leg running back towards the robot (world, records)."""
    _, _, _, result = short_run
    world = load_world("paper-sawtooth")
    seam = world.seams[0]
    head = load_sensor_config(None)
    renderer = Renderer(world, head, "realistic", 3)
    # the corners that turn by more than 90 deg (acute): the next leg runs back past the stripes
    acute = [(s, p) for s, p, turn in seam.corners if abs(turn) > math.radians(100)]
    assert acute, "the reference piece has acute corners"
    template = result.records[0]
    records = []
    for s_corner, _ in acute:
        for before in (85.0, 95.0, 105.0):
            s = s_corner - before
            p, t = seam.point_at(s), seam.tangent_at(s)
            pose = Pose2(float(p[0]), float(p[1]), math.atan2(t[1], t[0]))
            m = measure(renderer.render(pose), head, edge_break="R0.1")
            truth = truth_at(world, renderer.true_head, pose, b_mm=head.image_centre_x_mm)
            odometry = dataclasses.replace(template.odometry, pose=pose)
            records.append(
                dataclasses.replace(template, index=len(records), measurement=m, truth=truth, odometry=odometry)
            )
    return world, records


@pytest.fixture(scope="module")
def corner_rows(corner_records, tmp_path_factory):
    world, records = corner_records
    db = tmp_path_factory.mktemp("corner") / "c.db"
    with Store(db, create=True) as st:
        rid = st.begin_run(
            RunInfo(controller="stepwise", simulated=True, software_version="t", tolerances_json=Tolerances().to_json())
        )
        rec = Recorder(st, rid, locate=_locate_fn(world), leg_of=lambda s, k: int(world.seams[k].leg_index(s)))
        for r in records:
            rec(r)
        rows = st.readings(rid)
    return world, rows


def test_flush_at_an_acute_corner_has_the_seams_sign(corner_rows):
    world, rows = corner_rows
    seam = world.seams[0]
    # readings of the next leg (the one running back): s beyond the corner
    judged = [r for r in rows if r["true_flush_mm"] is not None and abs(seam.flush(r["s_mm"])) > 0.05]
    assert len(judged) >= 6
    # the stored truth is the seam's own flush at the reading's place (to the flush's
    # variation over the crossing's position error, a few hundredths of a mm at most)
    for r in judged:
        assert r["true_flush_mm"] == pytest.approx(float(seam.flush(r["s_mm"])), abs=0.01)
    # and the measurement has that sign wherever it is clear of its own noise (|flush| > U)
    clear = [r for r in judged if abs(r["true_flush_mm"]) > (r["flush_U95_mm"] or 0.0)]
    assert clear
    assert all(np.sign(r["flush_mm"]) == np.sign(r["true_flush_mm"]) for r in clear)


def test_readings_at_a_corner_lie_on_their_own_leg(corner_rows):
    world, rows = corner_rows
    seam = world.seams[0]
    for r in rows:
        if r["leg"] is None:
            continue
        assert int(seam.leg_index(r["s_mm"])) == r["leg"]
        # its world point lies on the seam at its arc length (to the crossing's error)
        p = seam.point_at(r["s_mm"])
        assert math.dist(p, (r["world_x_mm"], r["world_y_mm"])) < 1.0


def test_the_summarys_raw_readings_and_their_truth_have_the_seams_sign_too(corner_records):
    # summary.json's raw and fused sections and fused.csv are made of summary.raw_readings: the
    # same flush as the store's, relative to travel, and paired with truth of the same sign
    from types import SimpleNamespace

    from seamtrack.summary import raw_readings, raw_truths

    world, records = corner_records
    seam = world.seams[0]
    result = SimpleNamespace(records=records)
    raw, truths = raw_readings(result), raw_truths(result, world)
    assert len(raw) == len(truths)
    judged = [(r, t) for r, t in zip(raw, truths, strict=True) if t is not None and abs(seam.flush(t[0])) > 0.05]
    assert len(judged) >= 6
    for _, t in judged:
        assert t[2] == pytest.approx(float(seam.flush(t[0])), abs=0.01)
    clear = [(r, t) for r, t in judged if abs(t[2]) > (r.flush_u.U_mm if r.flush_u is not None else 0.0)]
    assert clear
    assert all(np.sign(r.flush_mm) == np.sign(t[2]) for r, t in clear)
