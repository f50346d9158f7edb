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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from seamtrack.geometry import Pose2
from seamtrack.messages import Twist

__all__ = ["FrameTiming"]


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
