"""The capture session: every step gets a usable frame (a bad one is taken again), then the moves."""

from __future__ import annotations

import numpy as np

from seamtrack.calibration.board import Board
from seamtrack.calibration.capture import MountMoves, PlateStep, capture_set
from seamtrack.calibration.dataset import load_set
from seamtrack.camera import Frame
from seamtrack.geometry import Pose2

BOARD = Board()


def _plate_frame() -> np.ndarray:
    img = BOARD.pattern_image(30)[:256]  # the front field, 30 px a square
    out = np.full((256, 1024), 230, np.uint8)
    out[:, 2 : 2 + img.shape[1]] = np.where(img > 127, 230, 15)
    return out


class FakeCamera:
    def __init__(self, frames):
        self.frames = list(frames)
        self.n = 0

    def capture(self):
        img = self.frames.pop(0) if self.frames else _plate_frame()
        self.n += 1
        return Frame(img, float(self.n), "fake")


class FakeBase:
    def __init__(self):
        self.pose = Pose2()
        self.moves = []

    def move(self, fwd, left, yaw):
        self.moves.append((fwd, left, yaw))
        self.pose = self.pose @ Pose2(fwd, left, yaw)

    def wait_until_idle(self, timeout_s):
        return True

    def odometry(self):
        class Reading:
            pose = self.pose

        return Reading()


class Operator:
    def __init__(self):
        self.told, self.placed, self.lasers_on = [], [], []

    def place(self, step):
        self.placed.append(step)

    def lasers(self, on):
        self.lasers_on.append(on)

    def tell(self, message):
        self.told.append(message)


def test_a_frame_without_the_board_is_taken_again_and_the_set_is_complete(tmp_path):
    blank = np.full((256, 1024), 100, np.uint8)
    cam, base, op = FakeCamera([blank]), FakeBase(), Operator()
    steps = [PlateStep("camera", False, "flat", 67.5)]
    moves = MountMoves(turn_steps=1, drive_steps=1)
    images = capture_set(cam, base, BOARD, tmp_path / "set", op, steps=steps, moves=moves)
    assert sum("not usable" in m for m in op.told) == 1 and "complete" in op.told[-1]
    kinds = [im.kind for im in images]
    assert kinds.count("camera") == 1 and kinds.count("turn") == 1 + 4 and kinds.count("drive") == 1 + 4
    # the written set reads back, with odometry on every moved image
    s = load_set(tmp_path / "set")
    assert all(im.odometry is not None for im in s.images if im.kind in ("turn", "drive"))
    # backlash taken up first: a small turn there and back before the first turn image
    assert base.moves[0][2] == -base.moves[1][2] != 0
