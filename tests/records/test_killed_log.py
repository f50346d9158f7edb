"""A killed run's log still reads (issue 11, item 2).

A run killed with SIGKILL leaves its MCAP log without the chunk that was being
filled and without its summary. Replay must read every image up to the last
finished chunk and say what was cut; `seamtrack log recover` must write a
complete log of the same; the writer's time-based flush bounds what a kill costs.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pytest.importorskip("foxglove")

from seamtrack.records.mcap_log import FLUSH_EVERY_S

SRC = str(Path(__file__).parents[2] / "src")

_CHILD = textwrap.dedent("""
    import time
    from pathlib import Path
    from seamtrack import recording
    from seamtrack.assembly import RunSpec, run

    real = recording.Recording.on_frame

    def on_frame(self, rec, frame):
        real(self, rec, frame)          # logged (not yet necessarily on disk) when this returns
        print(rec.index, time.monotonic(), flush=True)

    recording.Recording.on_frame = on_frame
    tmp = Path({tmp!r})
    run(RunSpec(world="paper-sawtooth", controller="stepwise", seed=1, max_images=400, write_folder=False,
                db_path=tmp / "runs.db", mcap_path=tmp / "run.mcap"))
""")


def _images_in_finished_chunks(path: Path) -> list[int]:
    """The image indices whose frame and raw result lie in chunks written whole, read with the
    mcap library's own stream reader (independently of seamtrack's reader)."""
    import json
    import struct

    from mcap.exceptions import McapError
    from mcap.records import Channel, Chunk, Message
    from mcap.stream_reader import StreamReader, breakup_chunk

    topics, images, raws = {}, set(), {}
    with open(path, "rb") as fh:
        try:
            for rec in StreamReader(fh, emit_chunks=True).records:
                for r in breakup_chunk(rec) if isinstance(rec, Chunk) else [rec]:
                    if isinstance(r, Channel):
                        topics[r.id] = r.topic
                    elif isinstance(r, Message):
                        if topics.get(r.channel_id) == "/camera/image":
                            images.add(r.log_time)
                        elif topics.get(r.channel_id) == "/seam/raw":
                            raws[r.log_time] = json.loads(r.data)["image_idx"]
        except (McapError, struct.error, ValueError):
            pass  # the unfinished chunk: cut short, or still carrying the writer's placeholder length
    return sorted(i for t, i in raws.items() if t in images)


def _seamtrack(*args):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([SRC, os.environ.get("PYTHONPATH", "")])}
    return subprocess.run(
        [sys.executable, "-m", "seamtrack", *map(str, args)], capture_output=True, text=True, env=env, timeout=300
    )


def test_a_run_killed_mid_run_replays_every_image_before_the_last_finished_chunk(tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([SRC, os.environ.get("PYTHONPATH", "")])}
    code = _CHILD.format(tmp=str(tmp_path))
    child = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    )
    logged: list[tuple[int, float]] = []
    n_before_kill = 10 + random.Random().randrange(10)  # a different moment each time
    deadline = time.monotonic() + 180
    try:
        while len(logged) < n_before_kill and time.monotonic() < deadline:
            line = child.stdout.readline()
            if not line:
                break
            i, t = line.split()
            logged.append((int(i), float(t)))
        time.sleep(random.Random().uniform(0.0, 0.5))
    finally:
        t_kill = time.monotonic()
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=30)
    logged += [(int(i), float(t)) for i, t in (line.split() for line in child.stdout.read().splitlines() if line)]
    assert len(logged) >= 10, child.stderr.read()[-2000:]
    assert child.returncode == -signal.SIGKILL
    log = tmp_path / "run.mcap"

    from seamtrack.records.replay import read_log

    survived = _images_in_finished_chunks(log)
    _, frames = read_log(log)
    replayed = [idx for idx, _, _ in frames]
    assert frames.cut is not None  # a killed run's log is not complete, and replay says so
    assert replayed == survived == list(range(len(survived)))
    # the bound: an image logged more than FLUSH_EVERY_S before the kill is on disk. The
    # flusher wakes every FLUSH_EVERY_S; on this shared 2-core machine its wake-up can be
    # late by a scheduler's share, so one more interval is allowed here (the figure itself
    # comes from benchmarks/bench_log_kill.py).
    old = [i for i, t in logged if t < t_kill - 2 * FLUSH_EVERY_S]
    assert set(old) <= set(survived), (old, survived)

    p = _seamtrack("replay", log)
    assert p.returncode == 0, p.stderr
    assert f"{len(survived)} images re-measured" in p.stdout and "note: the log is cut short" in p.stdout
    fixed = tmp_path / "fixed.mcap"
    p = _seamtrack("log", "recover", log, "--out", fixed)
    assert p.returncode == 0, p.stderr
    from mcap.reader import make_reader

    with open(fixed, "rb") as fh:  # complete now: the summary-first reader takes it
        summary = make_reader(fh).get_summary()
        assert summary is not None and summary.statistics.message_count > 0
    p = _seamtrack("replay", fixed, "--json")
    assert p.returncode == 0, p.stderr
    import json

    res = json.loads(p.stdout)
    assert res["images"] == len(survived) and res["complete"] is True and res["different"] == 0


def test_the_writer_flushes_its_open_chunk_within_the_flush_interval(tmp_path):
    """Frames without images fill a chunk slowly; what a kill at any moment would leave (the
    file's bytes as they are) must hold every frame logged more than the interval ago."""
    import shutil

    from seamtrack.assembly import make_controller
    from seamtrack.mission import MissionParams, run_mission
    from seamtrack.records.mcap_log import RunLog
    from seamtrack.records.mcap_read import LogFile
    from seamtrack.robot.config import load_robot_config
    from seamtrack.sensor.config import default_sensor_text, load_sensor_config
    from seamtrack.sim.rig import build_sim_rig
    from seamtrack.sim.world_file import load_world

    world, head, robot = load_world("straight"), load_sensor_config(None), load_robot_config(None)
    frames = []
    with build_sim_rig(world, head, robot, noise="realistic", seed=1) as rig:
        run_mission(
            rig.camera,
            rig.base,
            make_controller("stepwise", head, False, robot.limits),
            head,
            params=MissionParams(max_images=3),
            observer=rig.observer,
            on_frame=lambda rec, frame: frames.append((rec, frame)),
        )

    def commands_on_disk(flush_every_s: float) -> int:
        path = tmp_path / f"f{flush_every_s}.mcap"
        log = RunLog(
            path, head=head, sensor_toml=default_sensor_text(), meta={}, image_every=1000, flush_every_s=flush_every_s
        )
        try:
            for rec, frame in frames:
                log.on_frame(rec, frame)
            time.sleep(0.5)  # 2.5 flush intervals of 0.2 s: room for a late wake-up
            snap = tmp_path / "snapshot.mcap"
            shutil.copyfile(path, snap)  # what a SIGKILL now would leave on disk
        finally:
            log.close()
        lf = LogFile(snap)
        topics = {}
        n = 0
        for r in lf.records():
            if type(r).__name__ == "Channel":
                topics[r.id] = r.topic
            elif type(r).__name__ == "Message" and topics.get(r.channel_id) == "/robot/command":
                n += 1
        assert lf.cut is not None
        return n

    assert commands_on_disk(0.2) == len(frames) == 3
    assert commands_on_disk(1000.0) == 0  # without the flush the open chunk would die with the process


def test_what_was_cut_is_said_for_each_way_a_log_can_end(short_run, tmp_path):
    """A complete log reads whole; cut at any byte past its header, it reads up to the last
    record before the cut and says so; before the header it is not an MCAP file."""
    from seamtrack.records.mcap_read import LogFile, LogReadError

    _, mcap, _, _ = short_run
    data = Path(mcap).read_bytes()
    whole = LogFile(mcap)
    n_whole = sum(1 for _ in whole.records())
    assert whole.cut is None and whole.complete
    rng = random.Random(7)
    for at in sorted(rng.sample(range(100, len(data) - 1), 12)):
        p = tmp_path / "cut.mcap"
        p.write_bytes(data[:at])
        lf = LogFile(p)
        n = sum(1 for _ in lf.records())
        assert lf.cut is not None and 0 < lf.cut.read_bytes <= at == lf.cut.file_bytes
        assert n <= n_whole and "cut short" in lf.cut.describe()
    (tmp_path / "head.mcap").write_bytes(data[:5])
    with pytest.raises(LogReadError, match="not an MCAP file"):
        list(LogFile(tmp_path / "head.mcap").records())
