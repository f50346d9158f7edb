"""The folder camera: headers checked before decoding, unreadable files stop it or are skipped and counted."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import cv2
import numpy as np
import pytest

from seamtrack.camera import CameraError, FolderCamera

_spec = importlib.util.spec_from_file_location("_image_file_tests", Path(__file__).with_name("test_image_file.py"))
_mod = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_mod)
png_bomb = _mod.png_bomb


def _frame(value: int) -> np.ndarray:
    return np.full((8, 16), value, np.uint16)


@pytest.fixture
def folder(tmp_path):
    cv2.imwrite(str(tmp_path / "00.png"), _frame(1))
    (tmp_path / "01.png").write_bytes(png_bomb(40_000, 40_000))  # a header bomb
    (tmp_path / "02.png").write_bytes(b"truncated")  # not an image
    cv2.imwrite(str(tmp_path / "03.png"), _frame(3))
    return tmp_path


def test_a_header_bomb_in_the_folder_stops_the_camera_naming_it_before_decoding(folder, monkeypatch):
    cam = FolderCamera(folder)
    assert int(cam.capture().image[0, 0]) == 1
    decoded = []
    real = cv2.imdecode
    monkeypatch.setattr(cv2, "imdecode", lambda *a: decoded.append(1) or real(*a))
    with pytest.raises(CameraError, match=r"01\.png: the file declares a 40000x40000 image .* not decoded"):
        cam.capture()
    assert decoded == []


def test_skip_unreadable_skips_and_counts_every_bad_file(folder):
    cam = FolderCamera(folder, skip_unreadable=True)
    got = []
    while (f := cam.capture()) is not None:
        got.append(int(f.image[0, 0]))
    assert got == [1, 3]
    assert [Path(p).name for p, _ in cam.skipped] == ["01.png", "02.png"]
    assert all(why for _, why in cam.skipped)


def test_a_colour_frame_with_alpha_is_made_grey(tmp_path):
    cv2.imwrite(str(tmp_path / "a.png"), np.full((4, 4, 4), 200, np.uint8))
    img = FolderCamera(tmp_path).capture().image
    assert img.shape == (4, 4) and img.dtype == np.uint8


@pytest.mark.timeout(120)
def test_a_run_on_a_folder_camera_skipping_unreadable_files_says_how_many(tmp_path):
    # the robot's code path: folder camera, serial link to a virtual MCU on a pty (real time)
    import json
    import math

    from click.testing import CliRunner

    from seamtrack.cli import main
    from seamtrack.geometry import Pose2
    from seamtrack.robot.config import load_robot_config
    from seamtrack.sensor import reference_head
    from seamtrack.sim.mcu import VirtualMcu
    from seamtrack.sim.render import Renderer
    from seamtrack.sim.slip_base import SlipPlant
    from seamtrack.sim.world_file import load_world

    frames = tmp_path / "frames"
    frames.mkdir()
    r = Renderer(load_world("straight"), reference_head(), "realistic", seed=1)
    for i, x in enumerate((300.0, 350.0)):
        cv2.imwrite(str(frames / f"{2 * i:02d}.png"), r.render(Pose2(x, 0.0, math.radians(2.0))))
    (frames / "01.png").write_bytes(png_bomb(40_000, 40_000))
    with VirtualMcu(SlipPlant(load_robot_config(None), profile="ideal"), clock="realtime") as mcu:
        res = CliRunner().invoke(
            main,
            [
                "run",
                "--camera",
                f"folder:{frames}",
                "--base",
                f"serial:{mcu.device}",
                "--skip-unreadable",
                "--controller",
                "continuous",
                "--no-record",
                "--no-log",
                "--out",
                str(tmp_path / "o"),
                "--json",
            ],
        )
    assert res.exit_code == 4, res.output  # the folder ran out of frames: not completed (docs/stopping.md)
    s = json.loads(res.stdout.strip().splitlines()[-1])
    assert s["images"] == 2
    assert s["camera_skipped"]["files"] == 1 and "01.png" in s["camera_skipped"]["first"][0]
