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
    moves = MountMoves(turn_steps=1, turn_rounds=1, drive_steps=1, drive_passes=1)
    images = capture_set(cam, base, BOARD, tmp_path / "set", op, steps=steps, moves=moves)
    assert sum("not usable" in m for m in op.told) == 1 and "complete" in op.told[-1]
    kinds = [im.kind for im in images]
    assert kinds.count("camera") == 1 and kinds.count("turn") == 1 + 4 and kinds.count("drive") == 1 + 4
    # the written set reads back, with odometry on every moved image
    s = load_set(tmp_path / "set")
    assert all(im.odometry is not None for im in s.images if im.kind in ("turn", "drive"))
    # backlash taken up first: a small turn there and back before the first turn image
    assert base.moves[0][2] == -base.moves[1][2] != 0


def _driving_direction_scatter_deg(moves: MountMoves, seeds) -> float:
    """RMS over simulated robots of the default drives' direction (from the TRUE poses, in the body
    frame) against each robot's own driving direction: the random slip the plan leaves."""
    import math

    from seamtrack.robot.config import load_robot_config
    from seamtrack.sim.calibration_set import drive_direction
    from seamtrack.sim.slip_base import SlipBase

    errs = []
    for seed in seeds:
        base = SlipBase(load_robot_config(None), profile="realistic", seed=seed)
        poses = []
        # the session's own order: the drives come after the turns (whose slip the controller
        # carries into them)
        for d in [moves.backlash_deg, -moves.backlash_deg, *moves.turns()]:
            base.move(0.0, 0.0, math.radians(d))
            assert base.wait_until_idle(30.0)
        poses.append(base.true_pose)
        for d in moves.drives():
            base.move(d, 0.0, 0.0)
            assert base.wait_until_idle(30.0)
            poses.append(base.true_pose)
        errs.append(math.degrees(drive_direction(poses) - base.plant.drive_direction))
        base.close()
    return float(np.sqrt(np.mean(np.square(errs))))


def test_the_default_drives_average_the_random_slip_down():
    """The yaw's error is a sideways bias of b * yaw at the image centre; kept to a thirtieth of
    the tracker's 0.3 mm RMS bound (0.01 mm) at b = 70 mm, its scatter must stay under 0.008 deg.
    One pass of 4 mm moves leaves about 0.012 deg RMS on the realistic base; the default plan
    (8 mm moves, four passes) about 0.005. Fresh seeds, not those of the benchmark."""
    assert _driving_direction_scatter_deg(MountMoves(), range(101, 109)) <= 0.008
