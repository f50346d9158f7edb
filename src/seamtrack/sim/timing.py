"""When a simulated picture is of, against the odometry the mission pairs it with.

A camera triggered at t exposes its sensor over [t, t + E] (E the exposure):
the picture shows the skin as it was at the exposure's mid-time t + E/2 (the
renderer's motion blur spreads it over the whole exposure). The frame then
takes ``transfer_s`` to reach the computer (sensor read-out and the link: 1–3
ms for a megapixel over USB3 or GigE), and that is when the mission reads the
odometry it pairs the picture with. The camera's clock and the odometry's
disagree by ``skew_s``, which the robot does not know: 5 ms of it is 1.5 mm at
300 mm/s. The time from the frame's arrival to the command taking effect (the
vision, the controller, the serial link) is the mission's ``latency_s``.

So a picture is older than the odometry read with it by
``E/2 + transfer_s + skew_s``: :meth:`FrameTiming.pose_of_picture` moves the
true pose back along the body's velocity by that much, and the simulated
camera renders there. The default is no timing at all (a picture of the
instant the odometry is read), the simulator's behaviour before the model.

The exposure itself is bounded by the speed: during it the skin moves v E
under the camera, and the renderer blurs the picture by that much.
:func:`blur_bounded_exposure_s` is the longest exposure that keeps the blur
within a given number of pixels at the robot's top speed (one pixel, the
machine-vision rule, is 0.49 ms at 300 mm/s on the reference head's
0.147 mm pixels): the camera a faster robot needs is exposed shorter, and the
stripes' light (the laser at full power) is then all it has.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from seamtrack.geometry import Pose2
from seamtrack.messages import Twist
from seamtrack.sensor.model import SensorHead

__all__ = ["FrameTiming", "blur_bounded_exposure_s", "mm_per_px_along_track"]


@dataclass(frozen=True)
class FrameTiming:
    """The picture's timing against the odometry (seconds; see the module notes).

    ``mid_exposure``: whether the picture is of the exposure's mid-time (a
    real sensor's) or of its end; ``transfer_s``: read-out and link;
    ``skew_s``: the camera's clock behind the odometry's (positive: the
    picture older than the robot believes).
    """

    mid_exposure: bool = False
    transfer_s: float = 0.0
    skew_s: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.transfer_s) and self.transfer_s >= 0):
            raise ValueError(f"transfer_s must be a number >= 0, got {self.transfer_s!r}")
        if not math.isfinite(self.skew_s):
            raise ValueError(f"skew_s must be a finite number, got {self.skew_s!r}")

    def age_s(self, exposure_s: float) -> float:
        """How much older the picture is than the odometry read with it (s)."""
        return (0.5 * exposure_s if self.mid_exposure else 0.0) + self.transfer_s + self.skew_s

    def pose_of_picture(self, pose_now: Pose2, velocity: Twist, exposure_s: float) -> Pose2:
        """The true pose the picture shows: ``pose_now`` (when the odometry is read) moved
        back along the body-frame ``velocity`` by the picture's age (a constant twist over
        those few milliseconds: exact for a straight run or a steady turn)."""
        dt = -self.age_s(exposure_s)
        if dt == 0.0:
            return pose_now
        w = velocity.omega
        dyaw = w * dt
        if abs(dyaw) < 1e-9:
            dx, dy = velocity.vx * dt, velocity.vy * dt
        else:
            # the arc of a constant twist: body-frame displacement after dt
            s, c = math.sin(dyaw), math.cos(dyaw)
            dx = (velocity.vx * s - velocity.vy * (1.0 - c)) / w
            dy = (velocity.vx * (1.0 - c) + velocity.vy * s) / w
        return pose_now @ Pose2(dx, dy, dyaw)


def blur_bounded_exposure_s(speed_mm_s: float, mm_per_px: float, blur_px: float) -> float:
    """The longest exposure (s) over which the skin, moving at ``speed_mm_s`` under the camera,
    moves at most ``blur_px`` pixels of ``mm_per_px`` on the skin."""
    for name, v in (("speed_mm_s", speed_mm_s), ("mm_per_px", mm_per_px), ("blur_px", blur_px)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive number, got {v!r}")
    return blur_px * mm_per_px / speed_mm_s


def mm_per_px_along_track(head: SensorHead) -> float:
    """The skin's millimetres per image pixel at the image centre, along the robot's x (the way the
    skin moves under a robot driving ahead)."""
    centre = np.array([head.image_centre_x_mm, 0.0, 0.0])
    du, dv = head.project_base(centre + np.array([1.0, 0.0, 0.0])) - head.project_base(centre)
    return 1.0 / math.hypot(float(du), float(dv))
