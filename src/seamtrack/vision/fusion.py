"""Fusion along the seam: single-frame gap and flush readings of each stretch
of seam combined into one fused reading with its spread.

At 150 mm/s and 40 ms a frame the skin moves 6 mm between frames and the two
stripes are 5 mm apart, so a point of seam is read by one or two stripe
crossings; gap and flush vary slowly along a seam (over tens of mm), so the
readings of a stretch of about 10 mm estimate the same gap and flush, each
with its own single-frame noise (speckle above all). Their mean over the
stretch has the noise divided by the square root of their number; their
spread says how well the stretch was read.

The readings are placed by where the robot's own odometry puts them (the
crossing's base-frame point through the odometry pose): over 10 mm of travel
the odometry's drift is far below a millimetre, so no ground truth is needed.
Pure functions over arrays; nothing here imports the simulator (see
docs/readings.md for which kind of reading the verdict uses).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from seamtrack.uncertainty import ReadingUncertainty, fused_uncertainty

__all__ = ["RawReading", "FusedReading", "fuse_readings", "WINDOW_MM"]

# The stretch of seam one fused reading stands for (mm): gap and flush change
# little over it (their variation along a seam is over tens of mm), and at the
# reference speed and frame rate it holds two to four stripe readings.
WINDOW_MM = 10.0
# Readings further than this (mm) off the stretch's line, or at a seam direction
# more than this apart, belong to another seam line (a corner's next leg).
_OFF_LINE_MM = 2.0
_ANGLE_RAD = math.radians(20.0)
# Outliers inside a stretch: beyond this many robust sigmas from its median
# (at least _MIN_SIGMA_MM) a reading is left out of the mean (kept in the raw).
_REJECT_SIGMAS = 3.0
_MIN_SIGMA_MM = 0.01
# Readings closer than this along the seam read the same skin (mm): the stripe's lit
# width (its 1/e^2 width, 0.2-0.7 mm) and the paint's finest texture (~0.5 mm) — the
# speckle, frozen while the skin does not move under the sensor, and the paint's marks
# under the stripe are the same in each. A robot standing or creeping reads one line of
# skin in many frames; their mean is worth one reading, not many.
DISTINCT_MM = 1.0
# ... and only in stretches of this many readings or more: the median absolute
# deviation of fewer is too uncertain to reject by (it would trim good readings
# and understate the spread)
_MIN_FOR_REJECTION = 6


@dataclass(frozen=True)
class RawReading:
    """One single-frame reading of one stripe crossing a seam.

    ``x_mm``, ``y_mm`` place it in the odometry frame; ``direction`` is the
    seam's direction there (rad, odometry frame), or None where unknown.
    """

    frame: int
    stripe: str
    x_mm: float
    y_mm: float
    gap_mm: float
    flush_mm: float
    direction: float | None = None
    #: the crossing's uncertainties (:class:`seamtrack.uncertainty.ReadingUncertainty`), if evaluated
    gap_u: ReadingUncertainty | None = None
    flush_u: ReadingUncertainty | None = None


@dataclass(frozen=True)
class FusedReading:
    """The readings of one stretch of seam, combined.

    ``gap_mm`` and ``flush_mm`` are means over the readings kept (outliers
    beyond 3 robust sigmas left out); ``*_spread_mm`` the sample standard
    deviation of the readings kept (0 for one reading), ``*_u_mm`` the
    standard uncertainty of the mean from it (spread / sqrt(n); None for one
    reading: a single reading's own noise is not known from itself).
    ``members`` indexes the raw readings the stretch holds; ``n`` counts those
    kept. The flush's uncertainty counts once the readings of one frame that
    share one flush (both stripes' fits of a line combined by the vision).
    """

    x_mm: float
    y_mm: float
    length_mm: float
    gap_mm: float
    flush_mm: float
    gap_spread_mm: float
    flush_spread_mm: float
    gap_u_mm: float | None
    flush_u_mm: float | None
    n: int
    members: tuple[int, ...]
    #: the fused reading's whole budget (Type A averaged down, the calibration's and the
    #: edge break's parts not: :func:`seamtrack.uncertainty.fused_uncertainty`), None
    #: where the members carry none
    gap_U: ReadingUncertainty | None = None
    flush_U: ReadingUncertainty | None = None

    def to_json(self) -> dict[str, Any]:
        r = _round4
        return {
            "x_mm": r(self.x_mm),
            "y_mm": r(self.y_mm),
            "length_mm": r(self.length_mm),
            "gap_mm": r(self.gap_mm),
            "flush_mm": r(self.flush_mm),
            "gap_spread_mm": r(self.gap_spread_mm),
            "flush_spread_mm": r(self.flush_spread_mm),
            "gap_u_mm": r(self.gap_u_mm),
            "flush_u_mm": r(self.flush_u_mm),
            "n": self.n,
            "gap_U_mm": None if self.gap_U is None else r(self.gap_U.U_mm),
            "flush_U_mm": None if self.flush_U is None else r(self.flush_U.U_mm),
            "members": list(self.members),
        }


def _round4(v: float | None) -> float | None:
    return None if v is None else round(float(v), 4)


def _distinct(raw: list[RawReading], idx: list[int], direction: float | None) -> int:
    """How many of the readings ``idx`` lie on distinct skin: along the seam (``direction``,
    odometry frame; unknown: their own spread's main axis), counted greedily from the
    first at least :data:`DISTINCT_MM` past the last counted, per stripe (each stripe
    lights its own line of skin)."""
    count = 0
    for stripe in {raw[i].stripe for i in idx}:
        xy = np.array([[raw[i].x_mm, raw[i].y_mm] for i in idx if raw[i].stripe == stripe], float)
        if direction is not None:
            along = xy @ np.array([math.cos(direction), math.sin(direction)])
        elif len(xy) > 1:
            c = xy - xy.mean(axis=0)
            along = c @ np.linalg.svd(c, full_matrices=False)[2][0]
        else:
            along = np.zeros(len(xy))
        last = -math.inf
        for a in np.sort(along):
            if a - last >= DISTINCT_MM:
                count += 1
                last = a
    return max(count, 1)


def _robust_keep(v: np.ndarray) -> np.ndarray:
    if len(v) < _MIN_FOR_REJECTION:
        return np.ones(len(v), bool)
    med = float(np.median(v))
    sigma = max(1.4826 * float(np.median(np.abs(v - med))), _MIN_SIGMA_MM)
    keep: np.ndarray = np.abs(v - med) <= _REJECT_SIGMAS * sigma
    return keep


def _angle_diff(a: float, b: float) -> float:
    """Difference of two undirected line angles, in [0, pi/2]."""
    d = (a - b) % math.pi
    return min(d, math.pi - d)


def fuse_readings(raw: list[RawReading], *, window_mm: float = WINDOW_MM) -> list[FusedReading]:
    """Fuse single-frame readings into one reading per stretch of ``window_mm`` of seam.

    The readings are taken in frame order; each joins the first open stretch
    whose first reading lies within ``window_mm`` of it, on the same seam line
    (within 2 mm of the stretch's line, at a direction within 20°), else it
    starts a new stretch. A reading whose gap or flush is None is not fused.
    """
    if not window_mm > 0:
        raise ValueError(f"fusion window_mm must be positive, got {window_mm}")
    stretches: list[dict[str, Any]] = []
    for i, rd in enumerate(raw):
        if rd.gap_mm is None or rd.flush_mm is None:
            continue
        p = np.array([rd.x_mm, rd.y_mm])
        home = None
        for st in reversed(stretches):
            d = p - st["p0"]
            if float(np.hypot(*d)) > window_mm:
                continue
            ang = st["dir"]
            if ang is not None and rd.direction is not None and _angle_diff(ang, rd.direction) > _ANGLE_RAD:
                continue
            if ang is not None:
                normal = np.array([-math.sin(ang), math.cos(ang)])
                if abs(float(d @ normal)) > _OFF_LINE_MM:
                    continue
            home = st
            break
        if home is None:
            home = {"p0": p, "dir": rd.direction, "members": []}
            stretches.append(home)
        elif home["dir"] is None:
            home["dir"] = rd.direction
        home["members"].append(i)
    out = []
    for st in stretches:
        idx = st["members"]
        g = np.array([raw[i].gap_mm for i in idx], float)
        f = np.array([raw[i].flush_mm for i in idx], float)
        keep = _robust_keep(g) & _robust_keep(f)
        xy = np.array([[raw[i].x_mm, raw[i].y_mm] for i in idx], float)
        n = int(np.count_nonzero(keep))
        gs = float(np.std(g[keep], ddof=1)) if n > 1 else 0.0
        fs = float(np.std(f[keep], ddof=1)) if n > 1 else 0.0
        length = float(np.max(np.linalg.norm(xy - xy[0], axis=1))) if len(xy) > 1 else 0.0
        c = xy[keep].mean(axis=0)
        kept = [i for i, k in zip(idx, keep, strict=True) if k]
        gu = [raw[i].gap_u for i in kept if raw[i].gap_u is not None]
        # the stripes' crossings of one line in one frame share one flush, their fits combined
        # (vision.lines): one measurement, not one per stripe, in the flush's uncertainty
        once = list({(raw[i].frame, raw[i].flush_mm): i for i in kept}.values())
        nf = len(once)
        direction = st["dir"]
        fs_once = float(np.std([raw[i].flush_mm for i in once], ddof=1)) if nf > 1 else 0.0
        fu = [raw[i].flush_u for i in once if raw[i].flush_u is not None]
        out.append(
            FusedReading(
                x_mm=float(c[0]),
                y_mm=float(c[1]),
                length_mm=length,
                gap_mm=float(g[keep].mean()),
                flush_mm=float(f[keep].mean()),
                gap_spread_mm=gs,
                flush_spread_mm=fs,
                gap_u_mm=gs / math.sqrt(n) if n > 1 else None,
                flush_u_mm=fs_once / math.sqrt(nf) if nf > 1 else None,
                n=n,
                members=tuple(idx),
                gap_U=fused_uncertainty(gu, gs, n, _distinct(raw, kept, direction)) if len(gu) == n else None,
                flush_U=(
                    fused_uncertainty(fu, fs_once, nf, _distinct(raw, once, direction)) if len(fu) == nf else None
                ),
            )
        )
    return out
