"""`--live`: the run's channels served on Foxglove's WebSocket, on localhost."""

from __future__ import annotations

import asyncio
import json
import struct

import pytest

pytest.importorskip("foxglove")
websockets = pytest.importorskip("websockets")

from seamtrack.records.mcap_log import SIM_TOPICS, TOPICS, RunLog  # noqa: E402


def test_live_server_advertises_every_channel_and_streams_measurements():
    from seamtrack.control.stepwise import StepwiseController, StepwiseParams
    from seamtrack.mission import MissionParams, run_mission
    from seamtrack.recording import sensor_text_of
    from seamtrack.robot.config import load_robot_config
    from seamtrack.sensor.config import load_sensor_config
    from seamtrack.sim.rig import build_sim_rig
    from seamtrack.sim.world_file import load_world

    world, head, robot = load_world("straight"), load_sensor_config(None), load_robot_config(None)
    log = RunLog(
        None,
        head=head,
        sensor_toml=sensor_text_of(None),
        meta={},
        live=("127.0.0.1", 0),
        world_seams=[[[0.0, 0.0], [2000.0, 0.0]]],
    )
    port = log.port
    got: dict = {}

    async def client(run):
        async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"]) as ws:
            channels = {}
            while set(channels) != set(TOPICS) | set(SIM_TOPICS):
                msg = json.loads(await asyncio.wait_for(ws.recv(), 10))
                if msg["op"] == "advertise":
                    channels.update({c["topic"]: c for c in msg["channels"]})
            got["channels"] = {t: c["schemaName"] for t, c in channels.items()}
            await ws.send(
                json.dumps(
                    {"op": "subscribe", "subscriptions": [{"id": 7, "channelId": channels["/seam/measurement"]["id"]}]}
                )
            )
            await asyncio.sleep(0.3)
            await asyncio.get_running_loop().run_in_executor(None, run)
            while True:
                m = await asyncio.wait_for(ws.recv(), 10)
                if isinstance(m, bytes) and m[0] == 1:
                    (sub,) = struct.unpack_from("<I", m, 1)
                    got["message"] = (sub, json.loads(m[1 + 4 + 8 :]))
                    return

    def run():
        with build_sim_rig(world, head, robot, noise="ideal", seed=1) as rig:
            ctl = StepwiseController(StepwiseParams(b_mm=head.image_centre_x_mm, closed_seam=False))
            run_mission(
                rig.camera,
                rig.base,
                ctl,
                head,
                params=MissionParams(max_images=2),
                observer=rig.observer,
                on_frame=log.on_frame,
            )

    try:
        asyncio.run(client(run))
    finally:
        log.close()
    assert got["channels"] == {**TOPICS, **SIM_TOPICS}
    sub, body = got["message"]
    assert sub == 7 and body["image_idx"] == 0 and body["case"] == "single"
