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
    """RMS over simulated robots of the drives' direction against each robot's own driving
    direction, fitted as the calibration fits it (seamtrack.calibration.mount's random-walk GLS)
    but on the TRUE poses (each move in the body frame of its half-way heading): the random
    slip the plan leaves, without the views' own noise."""
    import math

    from seamtrack.calibration.random_walk import fit_random_walk, walk_shape
    from seamtrack.robot.config import load_robot_config
    from seamtrack.sim.slip_base import SlipBase

    errs = []
    for seed in seeds:
        base = SlipBase(load_robot_config(None), profile="realistic", seed=seed)
        # the session's own order: the drives come after the turns, which leave the wheels'
        # encoder counts out of step (the moves' corrections then slip sideways)
        for d in [moves.backlash_deg, -moves.backlash_deg, *moves.turns()]:
            base.move(0.0, 0.0, math.radians(d))
            assert base.wait_until_idle(30.0)
        poses = [base.true_pose]
        for d in moves.drives():
            base.move(d, 0.0, 0.0)
            assert base.wait_until_idle(30.0)
            poses.append(base.true_pose)
        beta = base.plant.drive_direction
        steps = [
            Pose2(0.0, 0.0, 0.5 * (p.yaw + q.yaw) + beta).inverse().apply(q.xy - p.xy)
            for p, q in zip(poses[:-1], poses[1:], strict=False)
        ]
        path = np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])  # x along the robot's own direction
        # the line y = a + tan(beta) x with the sideways slip's random walk over the distance driven
        t = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(path[:, 0])))])
        fit = fit_random_walk(np.column_stack([np.ones(len(path)), path[:, 0]]), path[:, 1], [walk_shape(t)])
        errs.append(math.degrees(math.atan(float(fit.x[1]))))
        base.close()
    return float(np.sqrt(np.mean(np.square(errs))))


def test_the_default_drives_average_the_random_slip_down():
    """The yaw's error turns the whole head about O: at the image centre (b = 67.5 mm) it is an
    offset error of b * yaw, which must stay under a tenth of the vision's own offset p95 with
    the true head (about 0.044 mm on the realistic profile): 0.0044 mm, 0.0037 deg, for 95 % of
    robots, so 0.0018 deg RMS. Four passes of 8 mm moves (the plan before) leave 0.003 deg RMS
    on these robots (0.006 on seeds 1-16), sixteen 0.001 (0.0015). Fresh seeds, not those of the
    benchmark."""
    assert _driving_direction_scatter_deg(MountMoves(), range(101, 109)) <= 0.0018
