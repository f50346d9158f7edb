"""What a controller tells the mission to do with the base (body frame, mm, rad, s)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from seamtrack.geometry import Pose2
from seamtrack.messages.measurement import SeamHint

__all__ = ["Twist", "Drive", "Move", "Action", "SeamAhead", "Decision"]


@dataclass(frozen=True)
class Twist:
    """A body-frame velocity: ``vx``, ``vy`` in mm/s, ``omega`` in rad/s.

    The one body-velocity type of the project: a controller's command to hold
    a velocity until the next frame (:data:`Drive`), the Mecanum kinematics'
    body twist, the simulated camera's motion during an exposure. Also used
    for a body-frame displacement over one step (mm, mm, rad).
    """

    vx: float = 0.0
    vy: float = 0.0
    omega: float = 0.0

    def __post_init__(self) -> None:
        for name, value in (("vx", self.vx), ("vy", self.vy), ("omega", self.omega)):
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f"Twist.{name} must be finite, got {value!r}")
            object.__setattr__(self, name, value)

    def array(self) -> np.ndarray:
        return np.array([self.vx, self.vy, self.omega])

    @classmethod
    def from_array(cls, a: Any) -> Twist:
        return cls(float(a[0]), float(a[1]), float(a[2]))

    def scaled(self, factor: float) -> Twist:
        return Twist(self.vx * factor, self.vy * factor, self.omega * factor)

    @property
    def speed(self) -> float:
        """Translational speed |(vx, vy)|, mm/s."""
        return math.hypot(self.vx, self.vy)

    def is_zero(self) -> bool:
        return self.vx == 0.0 and self.vy == 0.0 and self.omega == 0.0


#: A controller's command "hold this body velocity until the next frame": a :class:`Twist`.
Drive = Twist


@dataclass(frozen=True)
class Move:
    """A relative move in the body frame, run to completion before the next
    picture: forward and left in mm, yaw in rad (CCW positive). One of the
    three is non-zero: a straight move, a sideways move or a turn in place."""

    forward_mm: float = 0.0
    left_mm: float = 0.0
    yaw: float = 0.0
    why: str = ""

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (self.forward_mm, self.left_mm, self.yaw)):
            raise ValueError("a move must be finite")


#: One thing the base is told to do: a move run to its end, or a velocity held.
Action = Move | Twist


@dataclass(frozen=True)
class SeamAhead:
    """Where a controller's map expects the seam under the stripes in the next picture
    (odom frame, mm and rad): a point on the seam's line, its direction of travel
    ``heading`` (from the odom x axis, counter-clockwise) and that direction's standard
    uncertainty ``heading_u``. The mission hands it to the vision in the next picture's
    base frame (:class:`seamtrack.messages.SeamHint`)."""

    x_mm: float
    y_mm: float
    heading: float
    heading_u: float

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (self.x_mm, self.y_mm, self.heading)) or not self.heading_u >= 0:
            raise ValueError(f"a seam ahead needs a finite point and heading and an uncertainty >= 0: {self!r}")

    def hint_at(self, pose: Pose2) -> SeamHint:
        """The expected seam in the base frame of a picture taken at odometry ``pose``."""
        x, y = (float(v) for v in pose.inverse().apply(np.array([self.x_mm, self.y_mm])))
        psi = self.heading - pose.yaw
        dx, dy = math.cos(psi), math.sin(psi)
        if dx < 0:  # the SeamLine convention: the direction pointing forward
            dx, dy = -dx, -dy
        return SeamHint((x, y), math.atan2(dx, dy), self.heading_u)


@dataclass(frozen=True)
class Decision:
    """A controller's answer to one picture.

    ``actions`` are carried out in order; ``search`` marks a blind search
    rotation (the no-seam case). ``finished`` ends the run as planned (back
    at the start of a closed seam, or at the end of an open one); ``lost``
    ends it because the seam could not be found again. ``info`` holds the
    controller's own figures for the record (named, mm and rad). ``seam_ahead``
    is where its map expects the seam in the next picture (None: it keeps no map,
    or does not know: searching, turning, a corner near the stripes).
    ``travel_headings`` are the directions of travel (odom frame, rad) of the legs
    its map knows near the stripes — the leg followed, the next one at a corner
    located, the one just left — for the sign of each line's flush in the records
    (:func:`seamtrack.records.travel.travel_signs`); empty where it keeps no map.
    """

    actions: tuple[Action, ...] = ()
    finished: bool = False
    lost: bool = False
    search: bool = False
    note: str = ""
    info: dict[str, float] = field(default_factory=dict)
    seam_ahead: SeamAhead | None = None
    travel_headings: tuple[float, ...] = ()

    def travel_headings_at(self, pose: Pose2) -> list[float]:
        """:attr:`travel_headings` in the base frame of a picture taken at odometry ``pose``."""
        return [h - pose.yaw for h in self.travel_headings]

    @property
    def drive(self) -> Twist | None:
        """The last velocity command among the actions, or None."""
        drives = [a for a in self.actions if isinstance(a, Twist)]
        return drives[-1] if drives else None
