"""A complete simulated calibration set: what `seamtrack calibrate simulate` writes.

One robot, built off its drawing (:func:`~seamtrack.sim.targets.draw_true_head`),
on a blank skin, goes through the same session ``calibrate capture`` runs on
the real robot (:func:`seamtrack.calibration.capture.capture_set`, its plan
:func:`~seamtrack.calibration.capture.plan_steps`), with a simulated camera
over the plate and a simulated operator who lays the plate as told, off by a
hand's accuracy (+-1 mm along, +-3 mm across, +-1 deg):

- ``camera`` (laser off): the plate flat at several places, on jigs 10 to
  30 mm high, and tilted 10-20 deg on wedges about either axis (24 views: the
  strip's 256 rows pin the focal length down only through the perspective of
  strongly tilted views);
- ``laser`` (laser on, half exposure so that the stripes on the white print
  do not saturate): the blank band under the stripes with the plate's face
  from -2.5 to 3 mm (the robot stood on 4, 2.5 and 1.5 mm gauge blocks, the
  plate on the skin or on a 1.5 mm spacer), rolled +-1.5 deg, pitched +-3
  to 4 deg, turned +-5 deg (24 views);
- ``turn`` and ``drive`` (laser off): the plate flat on the skin, the
  simulated slipping base turning in place in 4.5 deg steps to +-36 deg and
  back, both ways, twice, then driving straight in 8 mm steps to +-24 mm and
  back, sixteen times (:class:`~seamtrack.calibration.capture.MountMoves`), each
  image with the base's odometry.

``truth.json`` keeps what only the simulator knows (the true poses, the
direction this robot drives in when told to go straight, the direction its
drives in this set really went, the placements); ``true_head.toml`` is the
head that rendered the images, ``true_head_drive_frame.toml`` the same head
with its x axis along the robot's driving direction (what a calibration is
compared with).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from pathlib import Path

import numpy as np

from seamtrack.calibration.board import Board
from seamtrack.calibration.capture import MountMoves, PlateStep, capture_set
from seamtrack.calibration.dataset import manifest_toml
from seamtrack.camera import Frame
from seamtrack.geometry import Pose2, Rigid3
from seamtrack.robot.config import RobotConfig
from seamtrack.sensor.head_file import head_toml
from seamtrack.sensor.model import SensorHead
from seamtrack.sim.slip_base import SlipBase
from seamtrack.sim.targets import BuildTolerances, Placement, TargetRenderer, draw_true_head, plate_pose
from seamtrack.sim.truth import head_in_drive_frame

__all__ = ["simulate_set", "SimOperator", "SimPlateCamera", "drive_direction", "head_in_drive_frame"]

LASER_EXPOSURE = 0.5


def _stripe_mid_x(head: SensorHead, z_mm: float) -> float:
    """Base x half way between the outermost stripes on the plane z at y = 0."""
    xs = [float(head.stripe_on_plane(l, 0.0, z_mm)[0]) for l in head.lasers]
    return 0.5 * (min(xs) + max(xs))


class SimOperator:
    """The simulated hand of :func:`~seamtrack.calibration.capture.capture_set`: lays the plate as
    told, off by a hand's accuracy (+-1 mm along, +-3 mm across, +-1 deg), the band under the
    TRUE stripes where asked; switches the simulated lasers."""

    def __init__(self, camera: SimPlateCamera, seed: int, *, log=None) -> None:
        self.camera = camera
        self.rng = np.random.default_rng([seed, 0x5E7])
        self.placements: list[dict] = []
        self._log = log

    def place(self, step: PlateStep) -> None:
        head = self.camera.target.true_head
        x = _stripe_mid_x(head, step.face_mm) if step.x_mm is None else step.x_mm
        p = Placement(
            x + self.rng.uniform(-1, 1),
            step.y_mm + self.rng.uniform(-3, 3),
            step.face_mm,
            step.yaw_deg + self.rng.uniform(-1, 1),
            step.roll_deg,
            step.pitch_deg,
            step.support_mm,
        )
        # the plate is laid in the world where the robot stands now
        self.camera.T_world_plate = self.camera.T_world_base() @ plate_pose(self.camera.target.board, p)
        self.placements.append(asdict(p))

    def lasers(self, on: bool) -> None:
        self.camera.laser = on

    def tell(self, message: str) -> None:
        if self._log is not None:
            self._log(message)


class SimPlateCamera:
    """A camera over the plate: renders it at the simulated base's TRUE pose (the
    :class:`~seamtrack.camera.Camera` interface's ``capture``)."""

    def __init__(self, target: TargetRenderer, base: SlipBase, *, laser_exposure: float = LASER_EXPOSURE) -> None:
        self.target = target
        self.base = base
        self.laser = False
        self.laser_exposure = laser_exposure
        self.T_world_plate = Rigid3.identity()
        self.poses: list[Pose2] = []

    def T_world_base(self) -> Rigid3:
        from seamtrack.geometry import rotation_xyz

        p = self.base.true_pose
        return Rigid3(rotation_xyz(0.0, 0.0, p.yaw), np.array([p.x, p.y, 0.0]))

    def capture(self) -> Frame:
        pose = self.base.true_pose
        img = self.target.render(
            self.T_world_plate, pose, laser=self.laser, exposure=self.laser_exposure if self.laser else 1.0
        )
        self.poses.append(pose)
        return Frame(img, self.base.now_s(), "sim:calibration plate")

    def close(self) -> None:
        pass


def drive_direction(poses: list[Pose2], *, body_frame: bool = True) -> float:
    """The direction (rad) the base really drove in, relative to its own x axis, from its TRUE
    poses: the principal direction of O's path. ``body_frame``: each move's displacement taken
    in the body's frame at that move (its heading half way), so that the heading's random walk
    (which turns the body, not the rollers' direction) is left out; else O's displacements in
    the first pose's frame (the chord of the path, heading wander included)."""
    if body_frame:
        steps = [
            Pose2(0.0, 0.0, 0.5 * (p.yaw + q.yaw)).inverse().apply(q.xy - p.xy)
            for p, q in zip(poses[:-1], poses[1:], strict=False)
        ]
        T = np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])
    else:
        p0 = poses[0]
        T = np.array([p0.inverse().apply(p.xy) for p in poses])
    _, _, vt = np.linalg.svd(T - T.mean(axis=0), full_matrices=False)
    v = vt[0] if vt[0][0] >= 0 else -vt[0]
    return float(math.atan2(v[1], v[0]))


def simulate_set(
    out: Path,
    *,
    nominal: SensorHead,
    robot: RobotConfig,
    seed: int,
    noise: str = "realistic",
    board: Board = Board(),
    moves: MountMoves = MountMoves(),
    tolerances: BuildTolerances = BuildTolerances(),
    progress=None,
) -> dict:
    """Render a complete set into the folder ``out`` (created) by running
    :func:`~seamtrack.calibration.capture.capture_set` on a simulated robot with a simulated
    operator; returns the truth record (also written as ``truth.json``)."""
    out = Path(out)
    true_head = draw_true_head(nominal, seed, tolerances)
    target = TargetRenderer(board, true_head, noise, seed)
    base = SlipBase(robot, profile=noise, seed=seed)
    camera = SimPlateCamera(target, base)
    operator = SimOperator(camera, seed, log=progress)
    kept: list[Pose2] = []
    try:
        images = capture_set(
            camera, base, board, out, operator, moves=moves, on_image=lambda im: kept.append(camera.poses[-1])
        )
    finally:
        base.close()
    drive_poses = [p for p, im in zip(kept, images, strict=False) if im.kind == "drive"]
    # the frame tracking works in: the direction this robot drives in when told to go straight
    # (its rollers' creep, SlipPlant.drive_direction, what a mission's truth turns by); the
    # set's own drives scatter about it by their random slip, which the calibration must state
    angle = base.plant.drive_direction
    (out / "set.toml").write_text(
        manifest_toml(
            images, comment=(f"Simulated calibration set: seed {seed}, noise {noise} (seamtrack calibrate simulate).")
        ),
        encoding="utf-8",
    )
    (out / "true_head.toml").write_text(
        head_toml(
            true_head,
            comment=(
                f"The TRUE head that rendered this set (seed {seed}): the drawing's head off by build tolerances\n"
                f"(uniform within: focal {tolerances.focal_frac:.1%}, principal point {tolerances.principal_px:g} px,\n"
                f"mount {tolerances.mount_mm:g} mm / {tolerances.mount_deg:g} deg, lasers {tolerances.laser_mm:g} mm / "
                f"{tolerances.laser_deg:g} deg)."
            ),
        ),
        encoding="utf-8",
    )
    (out / "true_head_drive_frame.toml").write_text(
        head_toml(
            head_in_drive_frame(true_head, angle),
            comment=(
                f"The TRUE head of this set with its x axis along the direction this base really drives\n"
                f"({math.degrees(angle):+.4f} deg from its body's x axis: the rollers' creep). Tracking works in this\n"
                "frame and calibration measures it: compare a calibrated head with this file."
            ),
        ),
        encoding="utf-8",
    )
    truth = {
        "seed": seed,
        "noise": noise,
        "tolerances": asdict(tolerances),
        "drive_direction_deg": math.degrees(angle),
        "set_drive_direction_deg": math.degrees(drive_direction(drive_poses)),
        "set_drive_chord_deg": math.degrees(drive_direction(drive_poses, body_frame=False)),
        "slip_systematic": {k: float(v) for k, v in base.plant.systematic.items()},
        "images": [{"file": im.file, "pose": [p.x, p.y, p.yaw]} for im, p in zip(images, kept, strict=False)],
        "placements": operator.placements,
    }
    (out / "truth.json").write_text(json.dumps(truth, indent=2) + "\n", encoding="utf-8")
    return truth
