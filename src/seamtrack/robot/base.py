"""The motion-base interface: one for the simulated base and the real robot alike.

The mission holds a :class:`Base` and never knows which one it is. Two
implementations exist: :class:`seamtrack.sim.slip_base.SlipBase` (a simulated
base in lockstep time) and :class:`seamtrack.robot.serial_base.SerialBase` (the
serial link to the motor controller, real or virtual).

Semantics every implementation keeps
------------------------------------
- Units: mm, rad, s; body frame as DESIGN.md section 2 (x forward, y left,
  yaw counter-clockwise).
- ``move`` starts a relative move and returns at once; ``wait_until_idle``
  waits for it. A combined move (translation and yaw) is executed as a
  straight-line translation to (forward, left) with the heading held, then a
  rotation in place about O by ``yaw``. Moves and velocity commands replace each
  other: the latest command wins.
- ``drive`` holds a body velocity until the next command; :class:`MotionLimits`
  apply (the command is scaled down uniformly, never bent).
- Time passes only in ``wait`` / ``wait_until_idle`` for a simulated base; the
  real one moves on its own, and these calls sleep while servicing the link.
- A fault (dead link, silent controller, a fault flag from the controller, the
  simulated robot leaving the skin) raises :class:`LinkError` (or its subclass
  :class:`MotionFault`) from the next ``move``, ``drive``, ``wait`` or
  ``wait_until_idle``; ``status``, ``odometry``, ``now_s`` and ``stop`` never
  raise because of a fault, so the mission can always stop and report.
- ``emergency_stop`` is the one call that may come from another thread while
  the mission's thread is inside any other call (a signal's watcher thread,
  docs/stopping.md): it puts the stop on its way at once and latches a halt,
  after which ``move`` and ``drive`` raise :class:`Halted`; ``stop``, ``wait``
  and the rest still work, so the mission can let the ramp to rest run and
  report.
"""

from __future__ import annotations

import abc
import enum
from dataclasses import dataclass, field

import numpy as np

from seamtrack.geometry import Pose2
from seamtrack.robot.mecanum import MotionLimits, Twist

__all__ = ["BaseState", "Odometry", "BaseStatus", "Base", "LinkError", "MotionFault", "Halted", "MotionLimits", "Twist"]


class LinkError(RuntimeError):
    """The base cannot be commanded: the link is down, replies stopped, or the
    motor controller reports a fault. The message says which and where."""


class MotionFault(LinkError):
    """The base is up but in a fault state (e.g. a latched controller fault, or a
    simulated robot that left the skin)."""


class Halted(LinkError):
    """A motion command after :meth:`Base.emergency_stop`: refused, the robot was stopped on request."""


class BaseState(enum.Enum):
    IDLE = "idle"  #: not moving; a relative move, if one was started, is done
    MOVING = "moving"  #: a move or a non-zero velocity command is under way
    FAULT = "fault"  #: stopped by a fault; see BaseStatus.fault


@dataclass(frozen=True)
class Odometry:
    """Dead-reckoned pose in the odom frame at time ``t_s`` (the base's clock).

    ``cov``, shape (3, 3), is the covariance of (x mm, y mm, yaw rad): mm², mm·rad,
    rad². The odom frame is the base frame at the moment the base was created
    (or reset), so odometry starts at the identity.
    """

    t_s: float
    pose: Pose2
    cov: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))

    def __post_init__(self) -> None:
        cov = np.array(self.cov, dtype=float).reshape(3, 3)
        cov.setflags(write=False)
        object.__setattr__(self, "cov", cov)

    @property
    def sigma_xy_mm(self) -> float:
        """One-sigma radius of the position uncertainty, sqrt(var x + var y)."""
        return float(np.sqrt(max(self.cov[0, 0] + self.cov[1, 1], 0.0)))

    @property
    def sigma_yaw(self) -> float:
        return float(np.sqrt(max(self.cov[2, 2], 0.0)))


@dataclass(frozen=True)
class BaseStatus:
    """What the base is doing; ``fault`` says why when ``state`` is FAULT.
    ``battery_v`` is None when the base does not know."""

    state: BaseState
    fault: str = ""
    battery_v: float | None = None


class Base(abc.ABC):
    """A Mecanum motion base. Use as a context manager, or call :meth:`close`."""

    limits: MotionLimits

    @abc.abstractmethod
    def move(self, forward_mm: float, left_mm: float, yaw: float) -> None:
        """Start a relative move in the body frame (see the module notes for a
        combined one). Returns at once."""

    @abc.abstractmethod
    def drive(self, vx: float, vy: float, omega: float) -> None:
        """Hold a body velocity (mm/s, mm/s, rad/s) until the next command; limits applied."""

    @abc.abstractmethod
    def stop(self) -> None:
        """Ramp to rest at the deceleration limits; cancels a move. Never raises for a fault."""

    @abc.abstractmethod
    def emergency_stop(self) -> None:
        """Stop now, from any thread, while another thread may be inside any other call;
        never blocks on the mission's thread and never raises. Latches a halt: ``move`` and
        ``drive`` raise :class:`Halted` from then on."""

    @abc.abstractmethod
    def wait(self, dt_s: float) -> None:
        """Let ``dt_s`` seconds pass (simulated: advance the simulation; hardware: sleep
        while servicing the link)."""

    @abc.abstractmethod
    def wait_until_idle(self, timeout_s: float) -> bool:
        """Wait until the base is idle (a move done, a ramp to rest finished); False
        when ``timeout_s`` (on the base's clock) passed first."""

    @abc.abstractmethod
    def odometry(self) -> Odometry:
        """The latest dead-reckoned pose with its covariance."""

    @abc.abstractmethod
    def status(self) -> BaseStatus:
        """Current state, fault text and battery voltage."""

    @abc.abstractmethod
    def now_s(self) -> float:
        """The base's clock in seconds (simulated time, or monotonic since opening)."""

    def clear_fault(self) -> None:
        """Clear a latched fault once its cause is gone; raises :class:`MotionFault` if it persists."""
        raise MotionFault(f"{type(self).__name__} cannot clear faults")

    def close(self) -> None:  # noqa: B027 - a base with nothing to release need not override it
        """Stop the robot and release the base. Safe to call twice."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def check_duration(name: str, value: float) -> float:
    """A finite, non-negative number of seconds, or a ValueError naming the argument."""
    v = float(value)
    if not (np.isfinite(v) and v >= 0):
        raise ValueError(f"{name} must be a finite number of seconds >= 0, got {value!r}")
    return v
