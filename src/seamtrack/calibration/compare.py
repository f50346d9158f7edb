"""How far two sensor heads differ where it matters: the pixel -> skin mapping of each stripe,
and the seam's angle and offset each would read from the same frame.

The mapping is judged over the whole image and the height window the vision
searches (``z`` in [-2.5, 2.5] mm): points of a laser's sheet are taken on
head B over the stripe's length and the window, imaged through B, and the
pixels mapped back onto the sheet by head A; the distance between the two
points is A's mapping error where B is right (and the other way round: the
comparison pools both directions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from seamtrack.sensor.model import SensorHead

__all__ = ["HeadDifference", "compare_heads", "mapping_errors"]


@dataclass(frozen=True)
class HeadDifference:
    """Differences of two heads: the mapping (mm, per laser and pooled) and the seam readings."""

    mapping_p95_mm: float
    mapping_max_mm: float
    by_laser: dict
    theta_max_deg: float
    offset_max_mm: float
    n_points: int

    def to_json(self) -> dict:
        return {
            "mapping_mm": {"p95": self.mapping_p95_mm, "max": self.mapping_max_mm},
            "by_laser_mm": self.by_laser,
            "theta_deg": {"max": self.theta_max_deg},
            "offset_mm": {"max": self.offset_max_mm},
            "n_points": self.n_points,
        }


def _sheet_points(head: SensorHead, name: str, z_window: tuple[float, float], n_y: int = 81, n_z: int = 11):
    las = head.laser(name)
    y = np.linspace(-las.half_length_mm, las.half_length_mm, n_y)
    z = np.linspace(z_window[0], z_window[1], n_z)
    yy, zz = np.meshgrid(y, z)
    return head.stripe_on_plane(las, yy.ravel(), zz.ravel())


def mapping_errors(a: SensorHead, b: SensorHead, name: str, *, z_window=(-2.5, 2.5)) -> np.ndarray:
    """Distances (mm) between B's sheet points and where A maps their pixels (in view only)."""
    pts = _sheet_points(b, name, z_window)
    px = b.project_base(pts)
    cam = b.camera
    inside = (px[:, 0] >= 0) & (px[:, 0] <= cam.width - 1) & (px[:, 1] >= 0) & (px[:, 1] <= cam.height - 1)
    mapped = a.pixel_to_plane(px[inside], name)
    return np.linalg.norm(mapped - pts[inside], axis=1)


def _seam_reading(head: SensorHead, px_by_laser: dict) -> tuple[float, float]:
    """θ (deg) and the offset at x = b (mm) of the seam through the stripes' crossing pixels."""
    pts = np.array([head.pixel_to_plane(px, name) for name, px in px_by_laser.items()])
    d = pts[-1, :2] - pts[0, :2]
    d = d if d[0] >= 0 else -d
    # θ: the angle from the stripe's +y direction to the seam's forward direction
    theta = math.degrees(math.acos(d[1] / math.hypot(*d)))
    b_x = head.image_centre_x_mm
    t = (b_x - pts[0, 0]) / d[0] if abs(d[0]) > 1e-9 else 0.0
    offset = float(pts[0, 1] + t * d[1])
    return theta, offset


def compare_heads(a: SensorHead, b: SensorHead, *, z_window=(-2.5, 2.5)) -> HeadDifference:
    """The differences of head A from head B (both directions pooled for the mapping)."""
    names = [l.name for l in b.lasers if l.name in a.laser_names]
    if not names:
        raise ValueError("the two heads share no laser name")
    by_laser, pooled = {}, []
    for name in names:
        e = np.concatenate([mapping_errors(a, b, name, z_window=z_window), mapping_errors(b, a, name, z_window=z_window)])
        by_laser[name] = {"p95": float(np.percentile(e, 95)), "max": float(e.max())}
        pooled.append(e)
    allv = np.concatenate(pooled)
    # seams crossing the stripes: straight lines on the skin at offsets and angles the tracker meets
    dth, doff = [0.0], [0.0]
    if len(names) >= 2:
        for theta_deg in (60.0, 75.0, 90.0, 105.0, 120.0):
            for off in (-40.0, -20.0, 0.0, 20.0, 40.0):
                th = math.radians(theta_deg)
                direction = np.array([math.sin(th), math.cos(th)])
                px = {}
                for name in names:
                    las = b.laser(name)
                    # where the seam (through (b_x, off), along `direction`) meets the stripe on z = 0
                    x_s = b.stripe_on_plane(las, np.array(off), 0.0)[0]
                    s = (x_s - b.image_centre_x_mm) / direction[0]
                    y = off + s * direction[1]
                    px[name] = b.project_base(b.stripe_on_plane(las, np.array(y), 0.0))
                ta, oa = _seam_reading(a, px)
                tb, ob = _seam_reading(b, px)
                dth.append(abs(ta - tb))
                doff.append(abs(oa - ob))
    return HeadDifference(float(np.percentile(allv, 95)), float(allv.max()), by_laser, float(max(dth)),
                          float(max(doff)), int(allv.size))
