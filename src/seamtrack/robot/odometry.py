"""Dead reckoning from wheel encoders, with a covariance that grows as the robot moves.

The same integrator runs on the Jetson (from the motor controller's encoder
reports) and inside the simulated base and virtual MCU (to close relative
moves on encoder distance, as firmware does).

Uncertainty model
-----------------
Mecanum odometry errors are mostly *slip*: the wheels turn by the encoder's
count but the robot moves less (or sideways, or turns). The model here treats
the error of each step's body displacement ``(dx, dy, dyaw)`` as zero-mean
with variances that grow with the distance travelled in each direction::

    var(dx)   = forward_frac**2  * L  * |dx|
    var(dy)   = sideways_frac**2 * L  * |dy|
    var(dyaw) = rotation_frac**2 * Lr * |dyaw| + heading_per_mm**2 * L * (|dx| + |dy|)

(L = ``correlation_mm``, Lr = ``correlation_rad``): a random walk whose one
sigma equals ``frac * d`` after a move of ``d = L``. Systematic slip grows like
``d`` rather than like ``sqrt(d)``, so for moves much longer than the
correlation length this under-states it; ``correlation_mm`` is set to the
length of a typical run segment (a seam leg, ~0.5 m) so that over the moves the
mission makes the one-sigma is about right. Translations also grow the yaw
variance (heading creep while driving straight), which is what turns into
lateral error later.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from seamtrack.configfile import default_of
from seamtrack.geometry import Pose2
from seamtrack.robot.mecanum import MecanumGeometry, Twist, integrate_twist
from seamtrack.robot.robot_schema import OdometryTable

__all__ = ["OdometryNoise", "DeadReckoner", "counts_to_angles"]


@dataclass(frozen=True)
class OdometryNoise:
    """One-sigma odometry error fractions believed by the robot (not the simulator's truth).

    Parameters
    ----------
    forward_frac, sideways_frac : error of a forward / sideways displacement as a
        fraction of it, at ``correlation_mm`` of travel.
    rotation_frac : error of a rotation as a fraction of it, at ``correlation_rad``.
    heading_per_mm : yaw error (rad) per mm of translation, at ``correlation_mm``.
    """

    # the defaults are the robot file's (robot_schema.OdometryTable, in degrees there)
    forward_frac: float = default_of(OdometryTable, "forward_frac")
    sideways_frac: float = default_of(OdometryTable, "sideways_frac")
    rotation_frac: float = default_of(OdometryTable, "rotation_frac")
    heading_per_mm: float = math.radians(default_of(OdometryTable, "heading_deg_per_m")) / 1000.0
    correlation_mm: float = default_of(OdometryTable, "correlation_mm")
    correlation_rad: float = math.radians(default_of(OdometryTable, "correlation_deg"))

    def __post_init__(self) -> None:
        for name in ("forward_frac", "sideways_frac", "rotation_frac", "heading_per_mm"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"OdometryNoise.{name} must be a number >= 0, got {value!r}")
            object.__setattr__(self, name, value)
        for name in ("correlation_mm", "correlation_rad"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"OdometryNoise.{name} must be positive, got {value!r}")
            object.__setattr__(self, name, value)

    def step_cov(self, d: Twist) -> np.ndarray:
        """Covariance, shape (3, 3), of one step's body displacement ``d`` (mm, mm, rad)."""
        lx, ly, lt = abs(d.vx), abs(d.vy), abs(d.omega)
        L, Lt = self.correlation_mm, self.correlation_rad
        var_x = self.forward_frac**2 * L * lx
        var_y = self.sideways_frac**2 * L * ly
        var_t = self.rotation_frac**2 * Lt * lt + self.heading_per_mm**2 * L * (lx + ly)
        return np.diag([var_x, var_y, var_t])


def counts_to_angles(counts, counts_per_rev: float) -> np.ndarray:
    """Wheel angles (rad), shape (4,), from cumulative encoder counts."""
    return np.asarray(counts, dtype=float) * (2.0 * math.pi / counts_per_rev)


class DeadReckoner:
    """Integrates wheel-angle increments into a pose in the odom frame, with covariance.

    Feed it cumulative wheel angles (rad, wheel order of :mod:`mecanum`) with
    :meth:`update`; the first call only sets the reference.
    """

    def __init__(self, geometry: MecanumGeometry, noise: OdometryNoise | None = None, pose: Pose2 = Pose2()) -> None:
        self.geometry = geometry
        self.noise = noise
        self.pose = pose
        self.cov = np.zeros((3, 3))
        self._last: np.ndarray | None = None
        self.distance_mm = 0.0
        self.rotation_rad = 0.0

    def reset(self, pose: Pose2 = Pose2()) -> None:
        self.pose = pose
        self.cov = np.zeros((3, 3))
        self.distance_mm = 0.0
        self.rotation_rad = 0.0

    def update(self, wheel_angles) -> Twist:
        """Advance by the change in wheel angles since the last call; return the
        body displacement of this step (mm, mm, rad)."""
        angles = np.asarray(wheel_angles, dtype=float)
        if self._last is None:
            self._last = angles.copy()
            return Twist()
        if np.array_equal(angles, self._last):
            return Twist()
        d = self.geometry.forward(angles - self._last)
        self._last = angles.copy()
        if d.is_zero():
            return d
        dx, dy, dth = integrate_twist(d)
        if self.noise is not None:
            # Linearised propagation: P <- F P F^T + G Q G^T with the step's
            # body displacement rotated into the odom frame at the step start.
            c, s = math.cos(self.pose.yaw), math.sin(self.pose.yaw)
            F = np.array([[1.0, 0.0, -s * dx - c * dy], [0.0, 1.0, c * dx - s * dy], [0.0, 0.0, 1.0]])
            G = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            self.cov = F @ self.cov @ F.T + G @ self.noise.step_cov(d) @ G.T
        self.pose = self.pose @ Pose2(dx, dy, dth)
        self.distance_mm += math.hypot(d.vx, d.vy)
        self.rotation_rad += abs(d.omega)
        return d
