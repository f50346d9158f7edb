"""A simulated robot ready for a mission: world, true sensor head, slip base, camera.

``link="direct"`` drives the :class:`SlipBase` in-process; ``link="serial"``
puts a virtual MCU on a pseudo-terminal in front of the same simulated robot
and talks to it through :class:`SerialBase`, the code path of the real robot.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from seamtrack.geometry import Pose2
from seamtrack.robot.base import Base
from seamtrack.robot.config import RobotConfig
from seamtrack.sensor.model import SensorHead
from seamtrack.sim.camera import SimCamera
from seamtrack.sim.noise import calibration_uncertainty, perturb_head, realize
from seamtrack.sim.render import Motion, Renderer
from seamtrack.sim.slip_base import PROFILES as SLIP_PROFILES
from seamtrack.sim.slip_base import SlipBase, SlipPlant
from seamtrack.sim.timing import FrameTiming, blur_bounded_exposure_s, mm_per_px_along_track
from seamtrack.sim.truth import Truth, head_in_body_frame, truth_in_frame_of
from seamtrack.sim.world import World

__all__ = ["SimRig", "build_sim_rig", "start_near_seam"]


@dataclass
class SimRig:
    world: World
    head: SensorHead  # the calibrated head: what the vision uses
    renderer: Renderer
    base: Base
    camera: SimCamera
    plant: SlipPlant
    observer: Callable[[], Truth]  # the truth of the moment (its pose the robot's true pose)
    _closers: list = field(default_factory=list)

    def close(self) -> None:
        for c in reversed(self._closers):
            try:
                c()
            except Exception:  # noqa: BLE001 - closing must go on
                pass
        self._closers.clear()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _skin_guard(world: World) -> Callable[[Pose2], str]:
    x0, y0, x1, y1 = world.skin.extent

    def guard(pose: Pose2) -> str:
        if not (x0 <= pose.x <= x1 and y0 <= pose.y <= y1):
            return f"the robot left the skin at x={pose.x:.0f} mm, y={pose.y:.0f} mm"
        return ""

    return guard


def start_near_seam(world: World, offset_mm: float, yaw: float) -> Pose2:
    """A start pose relative to the seam point nearest the world's start (its first seam's start
    without one): O ``offset_mm`` to the seam's left (right when negative, along the seam's normal
    there), heading ``yaw`` (rad) counter-clockwise of the seam's direction of travel."""
    import numpy as np

    if not world.seams:
        raise ValueError("no seam to start from")
    ref = world.start
    if ref is None:
        k, s = 0, 0.0
    else:
        f = world.seam_field(np.array([ref.x], np.float32), np.array([ref.y], np.float32))
        k, s = int(f.seam[0]), float(f.s[0])
        if k < 0:
            raise ValueError("the start pose is near no seam")
    seam = world.seams[k]
    p, t = seam.point_at(s), seam.tangent_at(s)
    n = np.array([-t[1], t[0]])  # the left normal of travel
    xy = p + offset_mm * n
    return Pose2(float(xy[0]), float(xy[1]), float(math.atan2(t[1], t[0]) + yaw))


def build_sim_rig(
    world: World,
    head: SensorHead,
    robot: RobotConfig,
    *,
    noise: str = "realistic",
    seed: int = 1,
    link: str = "direct",
    ambient: bool = True,
    start: Pose2 | None = None,
    true_head: SensorHead | None = None,
    timing: FrameTiming | None = None,
    blur_limit_px: float | None = None,
) -> SimRig:
    """Everything a simulated mission needs, seeded. ``true_head`` is the head that renders
    (default: ``head`` off by the noise profile's calibration residuals); ``timing`` when each
    picture is of against the odometry (sim.timing; default: the instant it is read);
    ``blur_limit_px`` holds the exposure short enough that at the robot's top speed the skin moves
    at most that many of the head's pixels during it (default: the camera's own range)."""
    start = start if start is not None else (world.start or Pose2())
    prof = realize(noise, seed)  # a family (randomized) draws this run's scene
    # the head the vision uses states what the simulated calibration leaves (the
    # residuals perturb_head draws): its [uncertainty], as a calibration's file would
    # (a head file with its own table keeps it: that is what its vision would use)
    if head.uncertainty is None:
        head = replace(head, uncertainty=calibration_uncertainty(head, prof))
    if not ambient:
        # a band-pass filter in front of the lens: the ambient light all but gone
        prof = replace(prof, ambient=prof.ambient * 0.02)
    slip = noise if noise in SLIP_PROFILES else "realistic"  # the image family rides on realistic wheels
    guard = _skin_guard(world)
    closers = []
    base: Base
    plant: SlipPlant
    if link == "direct":
        base = SlipBase(robot, profile=slip, seed=seed, start_pose=start, guard=guard)
        plant = base.plant
    elif link == "serial":
        from seamtrack.robot.serial_base import SerialBase
        from seamtrack.sim.mcu import VirtualMcu

        plant = SlipPlant(robot, profile=slip, seed=seed, start_pose=start, guard=guard)
        mcu = VirtualMcu(plant, clock="lockstep").start()
        closers.append(mcu.close)
        base = SerialBase(mcu.device, robot, mode="lockstep")
    else:
        raise ValueError(f"link must be direct or serial, got {link!r}")
    closers.append(base.close)
    if true_head is None and head.base_frame == "driving":
        # a calibrated head's numbers are in the frame of the way this robot drives: the head
        # as built (what renders, in the body frame) is that head, off by the profile's
        # calibration residuals, turned back by the robot's own creep angle
        true_head = head_in_body_frame(perturb_head(head, prof, seed), plant.drive_direction)
    renderer = Renderer(world, head, prof, seed, true_head=true_head)
    geometry = robot.geometry

    def motion() -> Motion:
        tw = geometry.forward(plant.wheel_speeds)
        return tw

    max_exposure_s = None
    if blur_limit_px is not None:
        max_exposure_s = blur_bounded_exposure_s(
            robot.limits.max_speed_mm_s, mm_per_px_along_track(renderer.true_head), blur_limit_px
        )
    camera = SimCamera(
        renderer,
        lambda: plant.true_pose,
        motion=motion,
        clock=base.now_s,
        timing=timing,
        max_exposure_s=max_exposure_s,
    )

    def observer() -> Truth:
        # in the frame the vision's head is given in (body, or the robot's driving direction)
        return truth_in_frame_of(
            world,
            renderer.true_head,
            plant.true_pose,
            vision_head=head,
            drive_direction=plant.drive_direction,
            b_mm=head.image_centre_x_mm,
        )

    return SimRig(world, head, renderer, base, camera, plant, observer, closers)
