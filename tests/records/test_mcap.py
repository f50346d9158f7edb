"""The run's MCAP log: every channel with its schema and one message per image; replay finds no difference."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("foxglove")
from mcap.reader import make_reader

from seamtrack.records.mcap_log import LOG_SCHEMA, SIM_TOPICS, TOPICS


def _summary(path):
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return summary, metadata


def test_every_channel_has_its_schema_and_one_message_per_image(short_run):
    _, mcap, run_id, result = short_run
    summary, metadata = _summary(mcap)
    n = len(result.records)
    channels = {c.topic: (summary.schemas[c.schema_id].name, c.message_encoding) for c in summary.channels.values()}
    expected = {**TOPICS, **SIM_TOPICS}
    assert {t: s for t, (s, _) in channels.items()} == expected
    for topic, (schema, encoding) in channels.items():
        assert encoding == ("protobuf" if schema.startswith("foxglove.") else "json"), topic
    counts = {summary.channels[cid].topic: k for cid, k in summary.statistics.channel_message_counts.items()}
    assert counts == {**dict.fromkeys(expected, n), "/world/seam": 1}
    assert metadata["seamtrack"]["run_id"] == str(run_id)
    assert metadata["seamtrack"]["log_schema"] == str(LOG_SCHEMA)  # the vocabulary's version
    assert "[camera]" in metadata["seamtrack.sensor"]["toml"]


def test_transforms_chain_world_odom_base_camera_in_metres(short_run):
    from mcap_protobuf.decoder import DecoderFactory

    _, mcap, _, result = short_run
    with open(mcap, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        msgs = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/tf"])]
    assert len(msgs) == len(result.records)
    last = msgs[-1]
    pairs = [(t.parent_frame_id, t.child_frame_id) for t in last.transforms]
    assert pairs == [("world", "odom"), ("odom", "base"), ("base", "camera")]
    odo = result.records[-1].odometry.pose
    ob = last.transforms[1].translation
    assert (ob.x, ob.y) == pytest.approx((odo.x / 1000, odo.y / 1000), abs=1e-9)
    cam = last.transforms[2].translation
    assert cam.z == pytest.approx(0.160)  # the reference head, 160 mm above the skin
    # world->odom composed with odom->base is the true pose (simulation)
    import math

    wo, q = last.transforms[0].translation, last.transforms[0].rotation
    yaw = 2 * math.atan2(q.z, q.w)
    true = result.records[-1].truth.pose
    x = wo.x + math.cos(yaw) * ob.x - math.sin(yaw) * ob.y
    y = wo.y + math.sin(yaw) * ob.x + math.cos(yaw) * ob.y
    assert (x, y) == pytest.approx((true.x / 1000, true.y / 1000), abs=1e-6)


def test_plottable_measurement_matches_the_record(short_run):
    _, mcap, _, result = short_run
    with open(mcap, "rb") as fh:
        msgs = [json.loads(m.data) for _, _, m in make_reader(fh).iter_messages(topics=["/seam/measurement"])]
    by_index = {m["image_idx"]: m for m in msgs}
    for rec in result.records:
        m = by_index[rec.index]
        assert m["case"] == rec.measurement.case
        if rec.measurement.seams and rec.measurement.seams[0].offset_mm is not None:
            # metres in the log (REP-103), to 0.1 µm
            assert m["offset_m"] == pytest.approx(rec.measurement.seams[0].offset_mm / 1000, abs=1e-7)


def test_replay_of_the_log_finds_zero_differences(short_run, tmp_path):
    from seamtrack.records.replay import replay
    from seamtrack.vision.measure import measure

    _, mcap, _, result = short_run
    # the head kept in the log: the one the run measured with (in simulation with the
    # simulated calibration's stated uncertainty, which the readings' U come from)
    res = replay(mcap, measure_fn=measure, load_head=lambda text: _head_of(text, tmp_path))
    assert res["images"] == len(result.records)
    assert (res["identical"], res["different"]) == (len(result.records), 0)


def test_replay_reports_a_changed_vision(short_run, tmp_path):
    from seamtrack.records.replay import replay
    from seamtrack.vision.measure import measure

    _, mcap, _, _ = short_run
    res = replay(
        mcap,
        measure_fn=lambda img, head, **kw: measure(img, head, use_ambient=False, **kw),
        load_head=lambda text: _head_of(text, tmp_path),
        limit=8,
    )
    assert res["different"] > 0 and res["first_differences"]


def _head_of(text, folder):
    from seamtrack.sensor.config import load_sensor_config

    p = folder / "logged-sensor.toml"
    p.write_text(text, encoding="utf-8")
    return load_sensor_config(p)
