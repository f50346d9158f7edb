"""A complete simulated calibration set: what `seamtrack calibrate simulate` writes.

One robot, built off its drawing (:func:`~seamtrack.sim.targets.draw_true_head`),
on a blank skin, with the ChArUco plate placed as an operator following
``calibrate capture``'s instructions would place it (each placement off by a
hand's accuracy: +-1 mm along, +-3 mm across, +-1 deg):

- ``camera`` (laser off): the plate flat at several places, on jigs 10 to
  30 mm high, and tilted 10-20 deg on wedges about either axis (24 views: the
  strip's 256 rows pin the focal length down only through the perspective of
  strongly tilted views);
- ``laser`` (laser on, half exposure so that the stripes on the white print
  do not saturate): the blank band under the stripes with the plate's face
  from -2.5 to 3 mm (the robot stood on 4, 2.5 and 1.5 mm gauge blocks, the
  plate on the skin or on a 1.5 mm spacer), rolled +-1.5 deg, pitched +-3
  to 4 deg, turned +-5 deg (16 views);
- ``turn`` and ``drive`` (laser off): the plate flat on the skin, the
  simulated slipping base turning in place in 4.5 deg steps to +-18 deg, then
  driving straight in 4 mm steps to +-12 mm, each image with the base's
  odometry.

``truth.json`` keeps what only the simulator knows (the true poses, the
direction the base really drives in, the placements); ``true_head.toml`` is
the head that rendered the images.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np

from seamtrack.calibration.board import Board, board_toml
from seamtrack.calibration.dataset import SetImage, manifest_toml
from seamtrack.geometry import Pose2, Rigid3
from seamtrack.robot.config import RobotConfig
from seamtrack.sensor.head_file import head_toml
from seamtrack.sensor.model import SensorHead
from seamtrack.sim.slip_base import SlipBase
from seamtrack.sim.targets import BuildTolerances, Placement, TargetRenderer, draw_true_head, plate_pose

__all__ = ["SetPlan", "simulate_set", "drive_direction", "head_in_drive_frame"]

LASER_EXPOSURE = 0.5


@dataclass(frozen=True)
class SetPlan:
    """How many moves the mount part makes (the static views are fixed by the design above)."""

    turn_step_deg: float = 4.5
    turn_steps: int = 4
    drive_step_mm: float = 4.0
    drive_steps: int = 3


def _stripe_mid_x(head: SensorHead, z_mm: float) -> float:
    """Base x half way between the outermost stripes on the plane z at y = 0."""
    xs = [float(head.stripe_on_plane(l, 0.0, z_mm)[0]) for l in head.lasers]
    return 0.5 * (min(xs) + max(xs))


def _camera_placements(t: float) -> list[tuple[Placement, str]]:
    c = 67.5
    return [
        (Placement(c, 0.0, t), "flat on the skin"),
        (Placement(c + 10, 6.0, t, yaw_deg=4.0), "flat on the skin, moved forward, turned"),
        (Placement(c - 10, -6.0, t, yaw_deg=-4.0), "flat on the skin, moved back, turned"),
        (Placement(c + 18, 0.0, t), "flat on the skin, far forward"),
        (Placement(c - 18, 0.0, t), "flat on the skin, far back"),
        (Placement(c + 8, 0.0, t + 10.0), "on a 10 mm jig"),
        (Placement(c - 8, 0.0, t + 20.0), "on a 20 mm jig"),
        (Placement(c, 0.0, t + 24.0, roll_deg=15.0), "on a 15 deg wedge, left side high"),
        (Placement(c, 0.0, t + 24.0, roll_deg=-15.0), "on a 15 deg wedge, right side high"),
        (Placement(c + 6, 0.0, t + 8.0, pitch_deg=15.0), "on a 15 deg wedge, front high"),
        (Placement(c - 6, 0.0, t + 8.0, pitch_deg=-15.0), "on a 15 deg wedge, back high"),
        (Placement(c, 0.0, t + 18.0, roll_deg=10.0, pitch_deg=10.0, yaw_deg=3.0), "on a compound wedge"),
        (Placement(c, 0.0, t + 18.0, roll_deg=-10.0, pitch_deg=-10.0, yaw_deg=-3.0), "on a compound wedge"),
        (Placement(c, 0.0, t + 18.0, roll_deg=10.0, pitch_deg=-10.0), "on a compound wedge"),
        (Placement(c, 0.0, t + 18.0, roll_deg=-10.0, pitch_deg=10.0), "on a compound wedge"),
        (Placement(c + 4, 0.0, t + 31.0, roll_deg=20.0), "on a 20 deg wedge"),
        (Placement(c - 4, 0.0, t + 31.0, roll_deg=-20.0), "on a 20 deg wedge"),
        (Placement(c + 12, 0.0, t + 24.0, roll_deg=15.0, yaw_deg=5.0), "on a 15 deg wedge, moved forward"),
        (Placement(c - 12, 0.0, t + 24.0, roll_deg=-15.0, yaw_deg=-5.0), "on a 15 deg wedge, moved back"),
        (Placement(c + 12, 0.0, t + 12.0, pitch_deg=20.0), "on a 20 deg wedge, front high"),
        (Placement(c - 12, 0.0, t + 12.0, pitch_deg=-20.0), "on a 20 deg wedge, back high"),
        (Placement(c + 10, 0.0, t + 20.0, roll_deg=12.0, pitch_deg=-12.0), "on a compound wedge, moved forward"),
        (Placement(c - 10, 0.0, t + 20.0, roll_deg=-12.0, pitch_deg=12.0), "on a compound wedge, moved back"),
        (Placement(c + 15, 0.0, t + 30.0), "on a 30 mm jig, moved forward"),
    ]


def _laser_placements(head: SensorHead, t: float) -> list[tuple[Placement, str]]:
    out = []
    for support, spacer, note in ((4.0, 0.0, "robot on 4 mm gauge blocks"), (1.5, 0.0, "robot on 1.5 mm blocks"),
                                  (0.0, 0.0, "plate on the skin"), (0.0, 1.5, "plate on a 1.5 mm spacer")):
        z = t + spacer - support
        out.append((Placement(_stripe_mid_x(head, z), 0.0, z, support_mm=support), f"band under the stripes, {note}"))
    z = t - 1.5 + 0.25
    for roll in (1.5, -1.5):
        out.append((Placement(_stripe_mid_x(head, z), 0.0, z, roll_deg=roll, support_mm=1.5),
                    f"band under the stripes, rolled {roll:+g} deg, robot on 1.5 mm blocks"))
    for pitch in (4.0, -4.0):
        out.append((Placement(_stripe_mid_x(head, t), 0.0, t, pitch_deg=pitch), f"band under the stripes, pitched {pitch:+g} deg"))
    z = t - 4.0 + 1.5
    for roll in (1.5, -1.5):
        out.append((Placement(_stripe_mid_x(head, z), 0.0, z, roll_deg=roll, support_mm=4.0),
                    f"band under the stripes, rolled {roll:+g} deg, robot on 4 mm blocks, plate on a 1.5 mm spacer"))
    z = t + 1.5
    for pitch in (4.0, -4.0):
        out.append((Placement(_stripe_mid_x(head, z), 0.0, z, pitch_deg=pitch),
                    f"band under the stripes, pitched {pitch:+g} deg, plate on a 1.5 mm spacer"))
    z = t - 2.5
    out.append((Placement(_stripe_mid_x(head, z), 0.0, z, support_mm=2.5), "band under the stripes, robot on 2.5 mm blocks"))
    z = t - 4.0
    out.append((Placement(_stripe_mid_x(head, z), 0.0, z, pitch_deg=3.0, support_mm=4.0),
                "band under the stripes, pitched +3 deg, robot on 4 mm blocks"))
    for yaw, z, support in ((5.0, t - 4.0, 4.0), (-5.0, t + 1.5, 0.0)):
        out.append((Placement(_stripe_mid_x(head, z), 0.0, z, yaw_deg=yaw, support_mm=support),
                    f"band under the stripes, turned {yaw:+g} deg"))
    return out


def _jitter(p: Placement, rng: np.random.Generator) -> Placement:
    return Placement(p.x_mm + rng.uniform(-1, 1), p.y_mm + rng.uniform(-3, 3), p.z_mm,
                     p.yaw_deg + rng.uniform(-1, 1), p.roll_deg, p.pitch_deg, p.support_mm)


def drive_direction(poses: list[Pose2]) -> float:
    """The direction (rad) the base really drove in, relative to its own x axis: the
    principal direction of O's true displacements, in the base frame of the first pose."""
    p0 = poses[0]
    T = np.array([p0.inverse().apply(p.xy) for p in poses])
    _, _, vt = np.linalg.svd(T - T.mean(axis=0), full_matrices=False)
    v = vt[0] if vt[0][0] >= 0 else -vt[0]
    return float(math.atan2(v[1], v[0]))


def head_in_drive_frame(head: SensorHead, angle: float) -> SensorHead:
    """``head`` re-expressed in the frame whose x axis is the real driving direction
    (``angle`` from the base's x axis, about O): what the tracking works in."""
    from dataclasses import replace

    from seamtrack.geometry import rotation_xyz

    Rz = rotation_xyz(0.0, 0.0, -angle)
    T = Rigid3(Rz, np.zeros(3)) @ head.T_base_cam
    lasers = tuple(replace(l, yaw=l.yaw - angle) for l in head.lasers)
    return replace(head, T_base_cam=T, lasers=lasers)


def simulate_set(out: Path, *, nominal: SensorHead, robot: RobotConfig, seed: int, noise: str = "realistic",
                 board: Board = Board(), plan: SetPlan = SetPlan(),
                 tolerances: BuildTolerances = BuildTolerances(), progress=None) -> dict:
    """Render a complete set into the folder ``out`` (created); returns the truth record."""
    out = Path(out)
    (out / "images").mkdir(parents=True, exist_ok=True)
    true_head = draw_true_head(nominal, seed, tolerances)
    rng = np.random.default_rng([seed, 0x5E7])
    target = TargetRenderer(board, true_head, noise, seed)
    t = board.thickness_mm
    images: list[SetImage] = []
    truth_images = []

    def write(name: str, img: np.ndarray) -> str:
        rel = f"images/{name}.png"
        if not cv2.imwrite(str(out / rel), img):
            raise OSError(f"cannot write {out / rel}")
        if progress is not None:
            progress(name)
        return rel

    static = [("camera", False, p, n) for p, n in _camera_placements(t)]
    static += [("laser", True, p, n) for p, n in _laser_placements(true_head, t)]
    counts = {"camera": 0, "laser": 0}
    for kind, laser, place, note in static:
        place = _jitter(place, rng)
        T = plate_pose(board, place)
        img = target.render(T, Pose2(), laser=laser, exposure=LASER_EXPOSURE if laser else 1.0)
        rel = write(f"{kind}_{counts[kind]:02d}", img)
        counts[kind] += 1
        images.append(SetImage(rel, kind, laser, None, note))
        truth_images.append({"file": rel, "pose": [0.0, 0.0, 0.0], "placement": asdict(place)})

    # the mount: the plate flat on the skin, the robot turning, then driving
    place = _jitter(Placement(_stripe_mid_x(true_head, t), 0.0, t), rng)
    T_world_plate = plate_pose(board, place)
    base = SlipBase(robot, profile=noise, seed=seed)
    drive_poses = []

    def shoot(kind: str, k: int, note: str) -> None:
        pose = base.true_pose
        img = target.render(T_world_plate, pose, laser=False)
        rel = write(f"{kind}_{k:02d}", img)
        images.append(SetImage(rel, kind, False, base.odometry().pose, note))
        truth_images.append({"file": rel, "pose": [pose.x, pose.y, pose.yaw], "placement": asdict(place)})
        if kind == "drive":
            drive_poses.append(pose)

    def move(forward: float, yaw_deg: float) -> None:
        base.move(forward, 0.0, math.radians(yaw_deg))
        if not base.wait_until_idle(30.0):
            raise RuntimeError("the simulated base did not finish a calibration move")

    step, n = plan.turn_step_deg, plan.turn_steps
    turns = [step] * n + [-step] * (2 * n) + [step] * n
    # take up the drive's backlash first (as the capture does): a small turn there and back
    move(0.0, 2.0)
    move(0.0, -2.0)
    k = 0
    shoot("turn", k, "start")
    for d in turns:
        move(0.0, d)
        k += 1
        shoot("turn", k, f"turned {d:+g} deg in place")
    step, n = plan.drive_step_mm, plan.drive_steps
    drives = [step] * n + [-step] * (2 * n) + [step] * n
    k = 0
    shoot("drive", k, "start")
    for d in drives:
        move(d, 0.0)
        k += 1
        shoot("drive", k, f"drove {d:+g} mm straight")
    base.close()

    angle = drive_direction(drive_poses)
    (out / "board.toml").write_text(board_toml(board), encoding="utf-8")
    (out / "set.toml").write_text(manifest_toml(images, comment=(
        f"Simulated calibration set: seed {seed}, noise {noise} (seamtrack calibrate simulate).")), encoding="utf-8")
    (out / "true_head.toml").write_text(head_toml(true_head, comment=(
        f"The TRUE head that rendered this set (seed {seed}): the drawing's head off by build tolerances\n"
        f"(uniform within: focal {tolerances.focal_frac:.1%}, principal point {tolerances.principal_px:g} px,\n"
        f"mount {tolerances.mount_mm:g} mm / {tolerances.mount_deg:g} deg, lasers {tolerances.laser_mm:g} mm / "
        f"{tolerances.laser_deg:g} deg).")), encoding="utf-8")
    (out / "true_head_drive_frame.toml").write_text(head_toml(head_in_drive_frame(true_head, angle), comment=(
        f"The TRUE head of this set with its x axis along the direction this base really drives\n"
        f"({math.degrees(angle):+.4f} deg from its body's x axis: the rollers' creep). Tracking works in this\n"
        "frame and calibration measures it: compare a calibrated head with this file.")), encoding="utf-8")
    truth = {
        "seed": seed, "noise": noise, "tolerances": asdict(tolerances),
        "drive_direction_deg": math.degrees(angle),
        "slip_systematic": {k: float(v) for k, v in base.plant.systematic.items()},
        "images": truth_images,
    }
    (out / "truth.json").write_text(json.dumps(truth, indent=2) + "\n", encoding="utf-8")
    return truth
