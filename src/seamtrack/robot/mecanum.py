"""Mecanum kinematics, and the limits that scale a command without bending it.

Conventions (the one place they are written down)
-------------------------------------------------
Body frame as DESIGN.md section 2: origin O at the robot's centre, x forward,
y left, yaw counter-clockwise positive. A body velocity (a *twist*) is
``(vx, vy, omega)`` in mm/s, mm/s, rad/s.

Wheel order, everywhere in the code and on the wire: **0 = front-left (FL),
1 = front-right (FR), 2 = rear-left (RL), 3 = rear-right (RR)**. Wheel ``i``
touches the skin at ``(±Lx, ±Ly)`` with ``Lx`` half the wheelbase (axle to
axle) and ``Ly`` half the track (contact centre to contact centre).

A wheel's angular speed is positive when, on its own, it would roll the
robot forward (so the motors on the right side turn the other way round
electrically; that sign flip belongs to the firmware's motor table, not here).

Rollers: the usual layout in which the axes of the rollers touching the
skin, seen from above, form an X through the robot's centre. Then FL and RR
spun forward on their own push the robot forward and to the *right*, FR and
RL forward and to the *left*. (Rollers mounted the other way round flip the
sign of sideways motion; one sideways move on the bench shows which.)
With r the wheel radius and ``k = Lx + Ly``::

    w_FL = (vx - vy - k*omega) / r
    w_FR = (vx + vy + k*omega) / r
    w_RL = (vx + vy - k*omega) / r
    w_RR = (vx - vy + k*omega) / r

and, inverting (least squares, exact for consistent wheel speeds)::

    vx    = r/4     * ( w_FL + w_FR + w_RL + w_RR)
    vy    = r/4     * (-w_FL + w_FR + w_RL - w_RR)
    omega = r/(4k)  * (-w_FL + w_FR - w_RL + w_RR)

The reference robot (``seamtrack/data/robot.toml``): 300 x 220 mm footprint,
80 mm mecanum wheels (r = 40 mm), wheelbase 200 mm, track 190 mm — wheels
about 30 mm wide tucked inside the 220 mm width, axles 50 mm in from each end.
These are plausible choices, not measured from a built robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from seamtrack.configfile import default_of
from seamtrack.messages.commands import Twist  # the one body-velocity type (defined there)
from seamtrack.robot.robot_schema import LimitsTable

__all__ = [
    "WHEEL_NAMES",
    "Twist",
    "MecanumGeometry",
    "MotionLimits",
    "limit_twist",
    "limit_accel",
    "integrate_twist",
]

#: Wheel order used by every array of four wheel values, and on the wire.
WHEEL_NAMES = ("front_left", "front_right", "rear_left", "rear_right")


@dataclass(frozen=True)
class MecanumGeometry:
    """Wheel layout of a four-wheel Mecanum base (mm).

    Parameters
    ----------
    wheel_radius_mm : effective rolling radius r.
    half_wheelbase_mm : Lx, from O to the front (and rear) axle.
    half_track_mm : Ly, from the centre line to a wheel's contact centre.
    """

    wheel_radius_mm: float
    half_wheelbase_mm: float
    half_track_mm: float

    def __post_init__(self) -> None:
        for name in ("wheel_radius_mm", "half_wheelbase_mm", "half_track_mm"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"MecanumGeometry.{name} must be a positive number, got {value!r}")
            object.__setattr__(self, name, value)

    @property
    def k_mm(self) -> float:
        """Lx + Ly: the lever arm of a wheel in the rotation terms."""
        return self.half_wheelbase_mm + self.half_track_mm

    @cached_property
    def jacobian(self) -> np.ndarray:
        """J, shape (4, 3): wheel speeds (rad/s) = J @ (vx, vy, omega)."""
        r, k = self.wheel_radius_mm, self.k_mm
        j = (
            np.array(
                [
                    [1.0, -1.0, -k],
                    [1.0, 1.0, k],
                    [1.0, 1.0, -k],
                    [1.0, -1.0, k],
                ]
            )
            / r
        )
        j.setflags(write=False)
        return j

    @cached_property
    def jacobian_pinv(self) -> np.ndarray:
        """Shape (3, 4): (vx, vy, omega) = pinv @ wheel speeds."""
        r, k = self.wheel_radius_mm, self.k_mm
        p = np.array(
            [
                [1.0, 1.0, 1.0, 1.0],
                [-1.0, 1.0, 1.0, -1.0],
                [-1.0 / k, 1.0 / k, -1.0 / k, 1.0 / k],
            ]
        ) * (r / 4.0)
        p.setflags(write=False)
        return p

    def inverse(self, twist: Twist) -> np.ndarray:
        """Wheel angular speeds, shape (4,), rad/s, in wheel order, for a body twist."""
        return self.jacobian @ twist.array()

    def forward(self, wheel_speeds) -> Twist:
        """Body twist from wheel speeds, shape (4,) rad/s (or a displacement from
        wheel angle increments, rad)."""
        w = np.asarray(wheel_speeds, dtype=float)
        if w.shape != (4,):
            raise ValueError(f"wheel speeds must have shape (4,), got {w.shape}")
        a, b, c, d = (float(v) for v in w)
        q = self.wheel_radius_mm / 4.0
        return Twist(q * (a + b + c + d), q * (-a + b + c - d), q * (-a + b - c + d) / self.k_mm)


@dataclass(frozen=True)
class MotionLimits:
    """Limits that every base honours (simulated and serial alike).

    ``max_speed_mm_s`` bounds |(vx, vy)|, ``max_yaw_rate`` |omega| (rad/s),
    ``max_accel_mm_s2`` |d(vx, vy)/dt|, ``max_yaw_accel`` |d omega/dt| (rad/s²),
    and ``max_wheel_speed`` each wheel's |angular speed| (rad/s).
    """

    # the defaults are the robot file's (robot_schema.LimitsTable, in degrees and rpm there)
    max_speed_mm_s: float = default_of(LimitsTable, "max_speed_mm_s")
    max_accel_mm_s2: float = default_of(LimitsTable, "max_accel_mm_s2")
    max_yaw_rate: float = math.radians(default_of(LimitsTable, "max_yaw_rate_deg_s"))
    max_yaw_accel: float = math.radians(default_of(LimitsTable, "max_yaw_accel_deg_s2"))
    max_wheel_speed: float = 2.0 * math.pi * default_of(LimitsTable, "max_wheel_speed_rpm") / 60.0

    def __post_init__(self) -> None:
        for name in ("max_speed_mm_s", "max_accel_mm_s2", "max_yaw_rate", "max_yaw_accel", "max_wheel_speed"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"MotionLimits.{name} must be a positive number, got {value!r}")
            object.__setattr__(self, name, value)


def limit_twist(twist: Twist, limits: MotionLimits, geometry: MecanumGeometry) -> Twist:
    """Scale a commanded twist down uniformly so that it meets the speed, yaw-rate
    and wheel-speed limits.

    All three components are multiplied by one factor in (0, 1], so the
    direction of travel and the ratio of turning to translating (the path's
    curvature) are kept; only the pace changes.
    """
    factor = 1.0
    if twist.speed > limits.max_speed_mm_s:
        factor = min(factor, limits.max_speed_mm_s / twist.speed)
    if abs(twist.omega) > limits.max_yaw_rate:
        factor = min(factor, limits.max_yaw_rate / abs(twist.omega))
    # max_i |w_i| in closed form: the four wheels take every sign combination
    # of (vy, k*omega) against vx, so the largest is |vx| + |vy| + k|omega|.
    wheel_peak = (abs(twist.vx) + abs(twist.vy) + geometry.k_mm * abs(twist.omega)) / geometry.wheel_radius_mm
    if wheel_peak > limits.max_wheel_speed:
        factor = min(factor, limits.max_wheel_speed / wheel_peak)
    return twist if factor == 1.0 else twist.scaled(factor)


def limit_accel(current: Twist, target: Twist, dt_s: float, limits: MotionLimits) -> Twist:
    """The twist to command after ``dt_s`` when heading from ``current`` to ``target``.

    The change ``target - current`` is scaled by one factor so that neither the
    translational nor the yaw acceleration limit is exceeded: the change keeps
    its direction, so a start from rest ramps up along the commanded direction.
    """
    if not dt_s > 0:
        raise ValueError(f"dt_s must be positive, got {dt_s!r}")
    delta = target.array() - current.array()
    factor = 1.0
    dv = math.hypot(delta[0], delta[1])
    if dv > limits.max_accel_mm_s2 * dt_s:
        factor = min(factor, limits.max_accel_mm_s2 * dt_s / dv)
    if abs(delta[2]) > limits.max_yaw_accel * dt_s:
        factor = min(factor, limits.max_yaw_accel * dt_s / abs(delta[2]))
    if factor == 1.0:
        return target
    return Twist.from_array(current.array() + factor * delta)


def integrate_twist(d: Twist):
    """The pose change (dx, dy, dyaw) in the body frame at the start of a step
    for a constant body twist applied over unit time (exact arc integration).

    ``d`` is the body displacement (mm, mm, rad) accumulated over the step.
    """
    th = d.omega
    if abs(th) < 1e-9:
        return d.vx, d.vy, th
    s, c = math.sin(th), math.cos(th)
    a = s / th
    b = (1.0 - c) / th
    return a * d.vx - b * d.vy, b * d.vx + a * d.vy, th
