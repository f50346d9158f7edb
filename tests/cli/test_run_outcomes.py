"""How `seamtrack run` ends when something cannot be opened or fails (issue 11 items 11, 12):
no orphan run rows, and an exit code a script can act on."""

from __future__ import annotations

import socket

import pytest
from click.testing import CliRunner

from seamtrack.cli import main
from seamtrack.records.store import Store


def _runs(db):
    if not db.exists():
        return []
    with Store(db) as st:
        return st.runs()


@pytest.mark.timeout(120)
def test_an_unwritable_log_is_bad_input_and_leaves_no_run_row(tmp_path):
    """Old code: the run row was begun before the log failed to open, and stayed 'killed' with 0 images."""
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    db = tmp_path / "runs.db"
    r = CliRunner().invoke(
        main,
        [
            "run",
            "--world",
            "straight",
            "--db",
            str(db),
            "--out",
            str(tmp_path / "run"),
            "--mcap",
            str(blocker / "run.mcap"),
        ],
    )
    assert r.exit_code == 2, r.output
    assert "cannot open the log" in r.output and "Traceback" not in r.output
    assert _runs(db) == []


@pytest.mark.timeout(120)
def test_a_live_port_in_use_ends_the_row_with_the_reason(tmp_path):
    db = tmp_path / "runs.db"
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = CliRunner().invoke(
            main,
            [
                "run",
                "--world",
                "straight",
                "--db",
                str(db),
                "--out",
                str(tmp_path / "run"),
                "--live",
                "--live-host",
                "127.0.0.1",
                "--live-port",
                str(port),
            ],
        )
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output
    for run in _runs(db):  # whatever was begun is ended, with why
        assert run["state"] == "error" and run["ended"] == "error"


@pytest.fixture(scope="module")
def mcu():
    from seamtrack.robot.config import load_robot_config
    from seamtrack.sim.mcu import VirtualMcu
    from seamtrack.sim.slip_base import SlipPlant

    with VirtualMcu(SlipPlant(load_robot_config(), profile="ideal"), clock="realtime") as m:
        yield m


def _frames(folder, n, *, corrupt_last=False):
    import cv2

    from seamtrack.sensor.config import load_sensor_config
    from seamtrack.sim.render import Renderer
    from seamtrack.sim.world_file import load_world

    world = load_world("straight")
    r = Renderer(world, load_sensor_config(None), "realistic", 2)
    folder.mkdir()
    for i in range(n):
        cv2.imwrite(str(folder / f"f{i:03d}.png"), r.render(world.start))
    if corrupt_last:
        (folder / f"f{n:03d}.png").write_bytes(b"\x89PNG\r\n\x1a\n broken")
    return folder


@pytest.mark.timeout(120)
@pytest.mark.parametrize(
    "corrupt,code,ended", [(True, 5, "fault"), (False, 4, "camera")], ids=["camera-fault", "frames-ran-out"]
)
def test_the_exit_code_says_how_a_robot_run_ended(tmp_path, mcu, corrupt, code, ended):
    """Old code: 0 after a camera fault and after the camera ran out, as after a completed run."""
    frames = _frames(tmp_path / "frames", 3, corrupt_last=corrupt)
    db = tmp_path / "runs.db"
    r = CliRunner().invoke(
        main,
        [
            "run",
            "--camera",
            f"folder:{frames}",
            "--base",
            f"serial:{mcu.device}",
            "--db",
            str(db),
            "--out",
            str(tmp_path / "run"),
            "--controller",
            "continuous",
        ],
    )
    assert r.exit_code == code, r.output
    (run,) = _runs(db)
    assert run["ended"] == ended


def test_the_verdict_sets_the_exit_status_only_when_asked():
    # a completed run that measured a part out of tolerance has done its job (0); a script
    # that gates on the part asks for the verdict (--verdict-exit: 3 for FAIL, 4 for a leg not measured)
    from seamtrack.exit_codes import ExitCode, run_exit_code

    assert run_exit_code("finished", None) == ExitCode.OK
    assert run_exit_code("finished", "fail") == ExitCode.INSPECTION_FAILED
    assert run_exit_code("finished", "incomplete") == ExitCode.INCOMPLETE
    assert run_exit_code("lost", None) == ExitCode.INCOMPLETE
