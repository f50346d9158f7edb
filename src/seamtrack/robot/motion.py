"""What the motor controller does with a command, tick by tick.

:class:`MotionController` turns the latest command (a velocity to hold, a
relative move, a stop) into the body twist to command this control tick,
ramped within :class:`MotionLimits`. Relative moves are closed on *encoder*
odometry, as firmware closes them: the move ends when the wheels say it is
done, whatever slip did to the real robot.

It is the reference behaviour for the STM32 firmware (docs/protocol.md,
"Motion"): the simulated base and the virtual MCU both run it.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from seamtrack.geometry import Pose2, wrap_angle
from seamtrack.robot.mecanum import MecanumGeometry, MotionLimits, Twist, limit_accel, limit_twist

__all__ = ["MoveTuning", "MotionController", "Mode"]


@dataclass(frozen=True)
class MoveTuning:
    """How a relative move closes on its target.

    The speed towards the target is ``min(max, sqrt(2 * decel_share * a * rest),
    gain * rest)``: a trapezoid with a slightly gentler braking ramp than the
    limit (so motor lag does not overshoot), ending in an exponential approach
    with time constant ``1 / gain``. The move is done when the encoder pose has
    stayed within ``tol_mm`` / ``tol_rad`` of the target for ``settle_s`` (longer
    than the motors' lag, so a robot still coasting through the target is not
    declared done). The tolerances are about one encoder count of the reference
    robot (0.19 mm of wheel travel; 0.001 rad of turn per count on every wheel).
    """

    gain: float = 8.0  # 1/s
    decel_share: float = 0.6
    tol_mm: float = 0.25
    tol_rad: float = 0.002
    settle_s: float = 0.04


class Mode(enum.Enum):
    IDLE = "idle"
    VELOCITY = "velocity"
    TRANSLATE = "translate"
    ROTATE = "rotate"
    STOPPING = "stopping"


class MotionController:
    """Command executor. Call :meth:`step` every control tick with the encoder pose."""

    def __init__(self, geometry: MecanumGeometry, limits: MotionLimits, tuning: MoveTuning = MoveTuning()) -> None:
        self.geometry = geometry
        self.limits = limits
        self.tuning = tuning
        self.mode = Mode.IDLE
        self.output = Twist()
        self._velocity = Twist()
        self._start = Pose2()
        self._target = (0.0, 0.0, 0.0)
        self._yaw_turned = 0.0
        self._last_yaw = 0.0
        self._settled_s = 0.0

    @property
    def busy(self) -> bool:
        """True while a move, a non-zero velocity or a ramp to rest is under way."""
        return self.mode is not Mode.IDLE or not self.output.is_zero()

    def set_limits(self, limits: MotionLimits) -> None:
        self.limits = limits

    def set_velocity(self, twist: Twist) -> None:
        self._velocity = limit_twist(twist, self.limits, self.geometry)
        self.mode = Mode.IDLE if self._velocity.is_zero() else Mode.VELOCITY
        if self.mode is Mode.IDLE and not self.output.is_zero():
            self.mode = Mode.STOPPING

    def start_move(self, forward_mm: float, left_mm: float, yaw: float, pose: Pose2) -> None:
        """Start a relative move from the current encoder pose ``pose``."""
        self._start = pose
        self._target = (float(forward_mm), float(left_mm), float(yaw))
        self._yaw_turned = 0.0
        self._last_yaw = pose.yaw
        self._settled_s = 0.0
        if math.hypot(forward_mm, left_mm) > self.tuning.tol_mm:
            self.mode = Mode.TRANSLATE
        elif abs(yaw) > self.tuning.tol_rad:
            self.mode = Mode.ROTATE
        else:
            self.mode = Mode.STOPPING

    def stop(self) -> None:
        self._velocity = Twist()
        self.mode = Mode.STOPPING

    def halt(self) -> None:
        """Emergency: command zero at once, no ramp (watchdog, fault)."""
        self._velocity = Twist()
        self.mode = Mode.IDLE
        self.output = Twist()

    def step(self, dt_s: float, pose: Pose2) -> Twist:
        """The twist to command for the next ``dt_s``, given the encoder pose now."""
        if self.mode in (Mode.TRANSLATE, Mode.ROTATE):
            self._yaw_turned += float(wrap_angle(pose.yaw - self._last_yaw))
            self._last_yaw = pose.yaw
        if self.mode is Mode.VELOCITY:
            desired = self._velocity
        elif self.mode is Mode.TRANSLATE:
            desired = self._translate(pose, dt_s)
        elif self.mode is Mode.ROTATE:
            desired = self._rotate(pose, dt_s)
        else:
            desired = Twist()
        desired = limit_twist(desired, self.limits, self.geometry)
        self.output = limit_accel(self.output, desired, dt_s, self.limits)
        if self.mode is Mode.STOPPING and self.output.is_zero():
            self.mode = Mode.IDLE
        return self.output

    def _approach(self, rest: float, vmax: float, amax: float) -> float:
        t = self.tuning
        return min(vmax, math.sqrt(2.0 * t.decel_share * amax * rest), t.gain * rest)

    def _settled(self, inside: bool, dt_s: float) -> bool:
        self._settled_s = self._settled_s + dt_s if inside else 0.0
        if self._settled_s >= self.tuning.settle_s:
            self._settled_s = 0.0
            return True
        return False

    def _translate(self, pose: Pose2, dt_s: float) -> Twist:
        rel = self._start.inverse() @ pose
        ex, ey = self._target[0] - rel.x, self._target[1] - rel.y
        rest = math.hypot(ex, ey)
        if self._settled(rest <= self.tuning.tol_mm, dt_s):
            self.mode = Mode.ROTATE if abs(self._target[2]) > self.tuning.tol_rad else Mode.STOPPING
            return Twist() if self.mode is Mode.STOPPING else self._rotate(pose, dt_s)
        if rest == 0.0:
            return Twist()
        speed = self._approach(rest, self.limits.max_speed_mm_s, self.limits.max_accel_mm_s2)
        # Velocity along the error, in the move's start frame, turned into the body frame.
        c, s = math.cos(rel.yaw), math.sin(rel.yaw)
        vx0, vy0 = speed * ex / rest, speed * ey / rest
        omega = -self.tuning.gain * rel.yaw  # hold the heading
        return Twist(c * vx0 + s * vy0, -s * vx0 + c * vy0, omega)

    def _rotate(self, pose: Pose2, dt_s: float) -> Twist:
        rest = self._target[2] - self._yaw_turned
        if self._settled(abs(rest) <= self.tuning.tol_rad, dt_s):
            self.mode = Mode.STOPPING
            return Twist()
        rate = self._approach(abs(rest), self.limits.max_yaw_rate, self.limits.max_yaw_accel)
        # Hold the position reached by the translation while turning about O.
        rel = self._start.inverse() @ pose
        ex, ey = self._target[0] - rel.x, self._target[1] - rel.y
        c, s = math.cos(rel.yaw), math.sin(rel.yaw)
        g = self.tuning.gain
        return Twist(g * (c * ex + s * ey), g * (-s * ex + c * ey), math.copysign(rate, rest))
