"""The public conformance checkers (seamtrack.checks) on the backends and controllers we ship,
and on broken ones, which they must fail.

The base checker's own suite is tests/robot/test_base_conformance.py."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from seamtrack.camera import Camera, CameraError, FolderCamera, Frame, open_camera_spec
from seamtrack.checks import CONTROLLER_CHECKS, ConformanceError, check_camera, check_controller
from seamtrack.control.continuous import ContinuousController, ContinuousParams
from seamtrack.control.controller import Controller
from seamtrack.control.stepwise import StepwiseController, StepwiseParams
from seamtrack.messages import Decision, Drive, Move
from seamtrack.robot.config import load_robot_config
from seamtrack.sensor.config import load_sensor_config

HEAD = load_sensor_config(None)
ROBOT = load_robot_config(None)
W, H = 320, 240


def _frames(n: int) -> list[np.ndarray]:
    """Frames a camera could see: a dark skin with one bright stripe, moving down a row at a time."""
    out = []
    for i in range(n):
        img = np.full((H, W), 40, np.uint8)
        img[100 + 4 * i : 104 + 4 * i, :] = 220
        out.append(img)
    return out


# --- cameras -----------------------------------------------------------------------------------------


def test_a_folder_of_images_passes_the_camera_check_and_ends(tmp_path: Path):
    for i, img in enumerate(_frames(4)):
        cv2.imwrite(str(tmp_path / f"f{i:03d}.png"), img)
    assert check_camera(FolderCamera(tmp_path), frames=4, ends=True, size=(W, H)) == [
        "frames",
        "time_stamps",
        "end",
        "close",
    ]


def test_a_folder_replays_its_images_in_name_order_with_their_pixels(tmp_path: Path):
    frames = _frames(3)
    for i, img in zip((2, 0, 1), frames, strict=False):  # written out of order
        cv2.imwrite(str(tmp_path / f"f{i:03d}.png"), img)
    cam = open_camera_spec(f"folder:{tmp_path}")
    got = [cam.capture() for _ in range(3)]
    assert [Path(f.source).name for f in got] == ["f000.png", "f001.png", "f002.png"]
    np.testing.assert_array_equal(got[0].image, frames[1])  # PNG is lossless: the very pixels
    assert [f.t_s for f in got] == pytest.approx([0.0, 0.04, 0.08])  # the folder camera's frame period


def test_a_folder_without_images_is_a_clear_error(tmp_path: Path):
    with pytest.raises(CameraError, match="no images"):
        FolderCamera(tmp_path)


def _video(path: Path, n: int) -> Path:
    """A small video file written with OpenCV (Motion-JPEG): what `opencv:` opens like a device."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (W, H), isColor=False)
    assert writer.isOpened()
    for img in _frames(n):
        writer.write(img)
    writer.release()
    return path


def test_an_opencv_camera_passes_the_camera_check(tmp_path: Path):
    cam = open_camera_spec(f"opencv:{_video(tmp_path / 'v.avi', 5)}")
    assert check_camera(cam, frames=5, size=(W, H)) == ["frames", "time_stamps", "close"]


def test_an_opencv_camera_gives_the_pixels_as_one_channel_and_fails_clearly_when_they_stop(tmp_path: Path):
    cam = open_camera_spec(f"opencv:{_video(tmp_path / 'v.avi', 3)}")
    first = cam.capture()
    assert first.image.shape == (H, W) and first.image.dtype == np.uint8  # colour from the codec made mono
    # Motion-JPEG is lossy: the stripe and the skin within a few grey levels of what was written
    assert abs(int(first.image[101, W // 2]) - 220) <= 8 and abs(int(first.image[20, W // 2]) - 40) <= 8
    cam.capture(), cam.capture()
    with pytest.raises(CameraError, match="delivered no frame"):  # a device that stops is a fault, not an end
        cam.capture()
    cam.close()


def test_an_opencv_camera_that_cannot_open_is_a_clear_error(tmp_path: Path):
    with pytest.raises(CameraError, match="cannot open camera"):
        open_camera_spec(f"opencv:{tmp_path / 'missing.avi'}")


def test_the_simulated_camera_passes_the_camera_check():
    from seamtrack.sim.rig import build_sim_rig
    from seamtrack.sim.world_file import load_world

    with build_sim_rig(load_world("straight"), HEAD, ROBOT, noise="realistic", seed=1) as rig:
        cam = rig.camera

        class Ticking(Camera):  # the mission lets time pass between pictures; so does this
            def capture(self) -> Frame | None:
                rig.base.wait(0.04)
                return cam.capture()

        check_camera(Ticking(), frames=2, size=(HEAD.camera.width, HEAD.camera.height))


class _FloatCamera(Camera):
    def __init__(self) -> None:
        self.t = 0.0

    def capture(self) -> Frame:
        self.t += 0.04
        return Frame(np.zeros((H, W), np.float32), self.t)


class _StuckClockCamera(Camera):
    def capture(self) -> Frame:
        return Frame(np.zeros((H, W), np.uint8), 1.0)


@pytest.mark.parametrize("camera,what", [(_FloatCamera, "dtype float32"), (_StuckClockCamera, "not increasing")])
def test_the_camera_check_fails_a_broken_camera(camera, what):
    with pytest.raises(ConformanceError, match=what):
        check_camera(camera())


# --- controllers -------------------------------------------------------------------------------------

CONTROLLERS = {
    "stepwise": lambda: StepwiseController(StepwiseParams(b_mm=HEAD.image_centre_x_mm)),
    "continuous": lambda: ContinuousController(ContinuousParams.from_head(HEAD, ROBOT.limits)),
}


@pytest.mark.parametrize("check", list(CONTROLLER_CHECKS))
@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_our_controllers_pass_the_controller_check(name: str, check: str):
    assert isinstance(CONTROLLERS[name](), Controller)  # the typed protocol, at run time
    assert check_controller(CONTROLLERS[name], only=[check]) == [check]


class _Blind:
    """Drives ahead whatever it sees."""

    name = "blind"
    continuous = True

    def decide(self, m, pose) -> Decision:
        return Decision((Drive(100.0, 0.0, 0.0),))


class _MovesWhileContinuous(_Blind):
    def decide(self, m, pose) -> Decision:
        return Decision((Move(forward_mm=10.0),))


class _Moody(_Blind):
    """Answers the same picture differently from one instance to the next (a hidden global state)."""

    made = 0

    def __init__(self) -> None:
        _Moody.made += 1
        self.k = 1.0 + _Moody.made

    def decide(self, m, pose) -> Decision:
        side = m.seams[0].offset_at_o_mm if m.seams else 0.0
        return Decision((Drive(50.0, self.k * side, 0.0),), search=not m.seams)


@pytest.mark.parametrize(
    "controller,check,what",
    [
        (_Blind, "corrects_towards_a_seam_to_the_side", "towards it"),
        (_Blind, "searches_or_stops_when_no_seam_is_seen", "neither searched"),
        (_MovesWhileContinuous, "follows_a_seam_straight_ahead", "answered with a Move"),
        (_Moody, "same_pictures_same_answers", "differently"),
    ],
)
def test_the_controller_check_fails_a_broken_controller(controller, check, what):
    with pytest.raises(ConformanceError, match=what):
        check_controller(controller, only=[check])


def test_the_controller_check_passes_a_minimal_correct_controller():
    class Minimal(_Blind):
        """Steers sideways onto the seam it sees; turns on the spot when it sees none."""

        def decide(self, m, pose) -> Decision:
            if not m.seams:
                return Decision((Drive(0.0, 0.0, 0.5),), search=True)
            return Decision((Drive(100.0, 4.0 * m.seams[0].offset_at_o_mm, 0.0),))

    assert check_controller(Minimal) == list(CONTROLLER_CHECKS)
