"""Simulation only: the ground truth of one capture, kept beside what was measured.

The simulator's observer returns one :class:`Truth` per picture; the mission
stores it on the image's record (``ImageRecord.truth``), and evaluation and
the records read it. Nothing the controller sees comes from here.

The figures follow DESIGN.md section 2: ``theta`` is the angle from the
stripe's +y direction to the seam's forward-pointing direction (90° aligned,
< 90° the seam heads left); offsets are the seam's lateral position
(positive left) at the image centre x = b and at O; gap is perpendicular to
the seam; flush is the panel on the robot's right of the seam minus the one
on its left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from seamtrack.geometry import Pose2

__all__ = ["TruthCrossing", "TruthSeam", "Truth"]


@dataclass(frozen=True)
class TruthCrossing:
    stripe: str
    x_mm: float  # base frame
    y_mm: float
    gap_mm: float
    flush_mm: float  # as the robot sees it: its right panel minus its left
    s_mm: float  # arc length along the seam
    #: the seam's flush there relative to the robot's direction of travel along it: right of
    #: travel minus left (what is stored; it differs in sign from ``flush_mm`` where the leg
    #: runs backwards in the base frame, as a corner's other leg can, and from the seam's
    #: own-direction flush where the robot travels the seam against it)
    travel_flush_mm: float | None = None


@dataclass(frozen=True)
class TruthSeam:
    seam: str
    leg: int
    theta: float  # radians
    offset_mm: float  # at the image centre x = b
    offset_at_o_mm: float
    crossings: tuple[TruthCrossing, ...]

    @property
    def theta_deg(self) -> float:
        return math.degrees(self.theta)


@dataclass(frozen=True)
class Truth:
    """The truth of one capture: the robot's true pose (world frame), the case
    the stripes truly see, and the seam legs they cross (base frame).

    The base frame is the one the vision's head is given in: the body's, or for
    a head calibrated against the driving direction (``SensorHead.base_frame``
    ``"driving"``) the frame turned about O onto the direction this robot really
    drives in; ``pose`` is that frame's pose (the same O)."""

    pose: Pose2
    case: str
    seams: tuple[TruthSeam, ...]

    def crossing_near(self, stripe: str, y_mm: float, tol_mm: float = 3.0) -> TruthCrossing | None:
        """The true crossing of ``stripe`` nearest to y (base frame), within ``tol_mm``:
        what a measured crossing is compared with."""
        best = None
        for s in self.seams:
            for c in s.crossings:
                if c.stripe == stripe and abs(c.y_mm - y_mm) <= tol_mm:
                    if best is None or abs(c.y_mm - y_mm) < abs(best.y_mm - y_mm):
                        best = c
        return best

    def to_json(self) -> dict[str, Any]:
        return {
            "pose": {"x_mm": self.pose.x, "y_mm": self.pose.y, "yaw_deg": math.degrees(self.pose.yaw)},
            "case": self.case,
            "seams": [
                {
                    "theta_deg": s.theta_deg,
                    "offset_mm": s.offset_mm,
                    "offset_at_o_mm": s.offset_at_o_mm,
                    "seam": s.seam,
                    "leg": s.leg,
                    "crossings": [
                        {"stripe": c.stripe, "y_mm": c.y_mm, "gap_mm": c.gap_mm, "flush_mm": c.flush_mm}
                        for c in s.crossings
                    ],
                }
                for s in self.seams
            ],
        }
