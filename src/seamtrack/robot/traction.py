"""How hard the wheels can push on the skin before they slide: the traction ceiling of the motion limits.

A Mecanum wheel drives through its rollers, which turn freely about their own
axes (at 45° to the wheel's): a wheel can push on the skin only along its
roller axis, at most μN (μ the friction coefficient of the roller on the skin,
N the wheel's load). With the load shared evenly (N = m g / 4) and the two
roller orientations crossed:

- **translation**: the worst direction is a diagonal, where only the two
  wheels whose roller axes lie along it push, each with f = m a / 2; so
  a ≤ μ g / 2 in any direction (μ g / √2 straight ahead or sideways, where
  all four share it);
- **yaw**: every wheel pushes with the lever k = (wheelbase + track) / (2 √2)
  about O (its contact point's distance to O projected across its roller
  axis), so α ≤ 4 μ N k / I = μ g k / ρ², ρ the body's radius of gyration
  about O (a uniform box of the footprint, ρ² = (L² + W²) / 12: the batteries,
  motors and head spread over the body as a box's mass is);
- **both at once**: the worst wheel's force is the sum, so the share of the
  friction each uses adds: a / a_max + α / α_max ≤ 1.

The limits must leave a margin: ``safety_factor`` divides the friction the
limits may use. Polyurethane rollers on clean painted aluminium grip at
μ ≈ 0.6–0.9; the default μ = 0.5 stands for paint with dust, sealant smears
and primer overspray near a seam, and the factor of 2 for what the even-load
model leaves out: a gently curved skin under a four-wheeled body loads the
wheels unevenly (one can carry far less than a quarter), the contact jumps
from roller to roller once a roller turn (a force ripple), and the odometry's
error grows with micro-slip well before the wheels slide outright.

Pure functions of numbers: :mod:`seamtrack.robot.config` checks a robot
file's limits with them, and a run that raises a limit is checked the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["G_MM_S2", "Traction", "friction_share"]

G_MM_S2 = 9806.65  # standard gravity, mm/s²


@dataclass(frozen=True)
class Traction:
    """The wheels' grip on the skin and the body it must move (module notes).

    ``friction_coefficient``: μ of the rollers on the skin; ``safety_factor``:
    the friction the limits may use is μ / safety_factor; ``lever_mm``: k, each
    wheel's lever about O across its roller axis; ``gyration_mm``: ρ, the
    body's radius of gyration about O.
    """

    friction_coefficient: float
    safety_factor: float
    lever_mm: float
    gyration_mm: float

    def __post_init__(self) -> None:
        for name in ("friction_coefficient", "safety_factor", "lever_mm", "gyration_mm"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v!r}")

    @classmethod
    def of_body(
        cls,
        *,
        friction_coefficient: float,
        safety_factor: float,
        wheelbase_mm: float,
        track_mm: float,
        footprint_mm: tuple[float, float],
    ) -> Traction:
        """The traction of a Mecanum body with 45° rollers, its mass spread as a uniform box of its footprint."""
        length, width = footprint_mm
        return cls(
            friction_coefficient,
            safety_factor,
            lever_mm=(wheelbase_mm + track_mm) / (2.0 * math.sqrt(2.0)),
            gyration_mm=math.sqrt((length * length + width * width) / 12.0),
        )

    @property
    def accel_ceiling_mm_s2(self) -> float:
        """The largest |d(vx, vy)/dt| in any direction before the wheels slide (no turn): μ g / 2."""
        return self.friction_coefficient * G_MM_S2 / 2.0

    @property
    def yaw_accel_ceiling(self) -> float:
        """The largest |dω/dt| (rad/s²) before the wheels slide (no translation): μ g k / ρ²."""
        return self.friction_coefficient * G_MM_S2 * self.lever_mm / self.gyration_mm**2


def friction_share(traction: Traction, accel_mm_s2: float, yaw_accel: float) -> float:
    """The share of the wheels' friction the worst wheel uses at once accelerating by ``accel_mm_s2``
    (any direction) and ``yaw_accel`` (rad/s²): 1 is the point of sliding; a limit is safe at or below
    1 / safety_factor."""
    return abs(accel_mm_s2) / traction.accel_ceiling_mm_s2 + abs(yaw_accel) / traction.yaw_accel_ceiling
