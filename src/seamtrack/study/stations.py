"""Finding a study's stations again in a run, from the robot's own readings (no ground truth).

A station is "``after_mm`` past the k-th corner the robot passed" (k = 0:
past where it was placed). The robot finds the corner again from what it
measured: its readings, placed by odometry, are split into legs by the seam's
direction (a reading whose seam line runs more than 25° off the current leg's
belongs to another leg: the corners of interest turn by 40° or more, the
direction of a good reading scatters by a degree), each leg's readings are
fitted with a straight line, and the corner is where two consecutive legs'
lines meet. The station is then ``after_mm`` along the next leg from that
point: odometry only has to hold over ``after_mm`` (1–2 % of a few hundred mm,
a few mm), not over the whole seam. Its reading is the fused reading
(vision.fusion) of that leg nearest the station point within ``window_mm``,
or the raw reading nearest it where no fused one is.

Pure functions over the readings; nothing here imports the simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from seamtrack.uncertainty.readings import PIXEL_PHASE
from seamtrack.vision.fusion import FusedReading, RawReading

__all__ = ["Leg", "StationReading", "split_legs", "locate_station"]

#: A reading whose seam line runs more than this off the current leg's belongs to another leg.
LEG_ANGLE_RAD = math.radians(25.0)
#: A new leg is taken as found once this many readings agree on its direction (one or two
#: frames of a stray line are not a corner).
MIN_LEG_READINGS = 6
#: A reading of the previous leg's direction belongs to it only this near its last reading (the
#: stripes reach 70 mm to each side, so the leg just left stays in view that close to the corner).
PREVIOUS_LEG_MM = 100.0


@dataclass(frozen=True)
class Leg:
    """A straight run of readings: its line through ``point`` along ``direction`` (unit, the
    direction of travel), in the odometry frame, and the indices of its raw readings."""

    point: np.ndarray
    direction: np.ndarray
    members: tuple[int, ...]


@dataclass(frozen=True)
class StationReading:
    """What a run read at a station: the reading, where the robot took the station to be (odometry
    frame), and how far the reading lay from that point."""

    kind: str  # fused | raw | none
    gap_mm: float | None
    flush_mm: float | None
    gap_u_mm: float | None
    flush_u_mm: float | None
    n: int
    point_xy: tuple[float, float] | None
    distance_mm: float | None
    members: tuple[int, ...]


def _undirected(a: float) -> float:
    return a % math.pi


def _diff(a: float, b: float) -> float:
    d = (a - b) % math.pi
    return min(d, math.pi - d)


def split_legs(xy: np.ndarray, direction: list[float | None]) -> list[Leg]:
    """The legs of a run's raw readings, in the order met.

    Parameters
    ----------
    xy : ndarray, shape (N, 2)
        The readings' positions (odometry frame, mm), in frame order.
    direction : list of float or None, length N
        The seam's direction at each reading (rad, odometry frame), None where unknown.
    """
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    legs: list[list[int]] = [[]]
    heading: float | None = None
    prev_heading: float | None = None
    pending: list[int] = []
    for i, d in enumerate(direction):
        if d is None:
            legs[-1].append(i)
            continue
        a = _undirected(d)
        if heading is None:
            heading = a
            legs[-1].append(i)
            continue
        if _diff(a, heading) <= LEG_ANGLE_RAD:
            legs[-1].append(i)
            heading = _undirected(heading + 0.1 * (((a - heading + math.pi / 2) % math.pi) - math.pi / 2))
            pending = [j for j in pending if i - j < 60]  # a stray line long ago is no corner
            continue
        if (
            prev_heading is not None
            and _diff(a, prev_heading) <= LEG_ANGLE_RAD
            and len(legs) > 1
            and float(np.hypot(*(xy[i] - xy[legs[-2][-1]]))) <= PREVIOUS_LEG_MM
        ):
            # the leg just left, still in view while turning (near where it was last read: on a
            # zig-zag the leg after next runs the same way, and is not this one)
            legs[-2].append(i)
            continue
        pending.append(i)
        dirs = {j: direction[j] for j in pending}
        agree = [j for j, dj in dirs.items() if dj is not None and _diff(_undirected(dj), a) <= LEG_ANGLE_RAD]
        if len(agree) >= MIN_LEG_READINGS:
            pending = [j for j in pending if j not in agree]
            legs.append(sorted(agree))
            prev_heading, heading = heading, float(np.median([_undirected(float(dirs[j] or 0.0)) for j in agree]))
    out = []
    for members in legs:
        if len(members) < 2:
            continue
        pts = xy[members]
        c = pts.mean(axis=0)
        _, _, vt = np.linalg.svd(pts - c, full_matrices=False)
        u = vt[0]
        t = (pts - c) @ u
        if np.polyfit(np.arange(len(t)), t, 1)[0] < 0:  # along the direction of travel (frame order)
            u = -u
        out.append(Leg(c, u, tuple(members)))
    return out


def _intersect(a: Leg, b: Leg) -> np.ndarray | None:
    m = np.column_stack([a.direction, -b.direction])
    if abs(np.linalg.det(m)) < 1e-6:
        return None
    t = np.linalg.solve(m, b.point - a.point)
    return a.point + t[0] * a.direction


def station_point(legs: list[Leg], corner: int, after_mm: float, start_xy) -> tuple[np.ndarray, int] | None:
    """(point, leg index) ``after_mm`` past the ``corner``-th corner (0: past the start, the start
    being O's first position projected on the first leg), or None when the run did not get there."""
    if corner >= len(legs) or not legs:
        return None
    leg = legs[corner]
    if corner == 0:
        s = np.asarray(start_xy, dtype=float) - leg.point
        origin = leg.point + float(s @ leg.direction) * leg.direction
    else:
        met = _intersect(legs[corner - 1], leg)
        if met is None:
            return None
        origin = met
    return origin + after_mm * leg.direction, corner


def type_a_u(reading: FusedReading | RawReading, quantity: str) -> float | None:
    """The standard uncertainty (mm) of what changes from trial to trial in a fused or raw
    reading's ``quantity`` (gap or flush): its budget's Type A part (docs/uncertainty.md; a
    fused reading's averaged down over its members, or its stretch's observed spread where
    that shows more) and the pixels' phase against the dark line's edges (evaluated from a
    model, so Type B, but each trial puts the robot, hence the seam's edges, elsewhere
    against the pixels); else a fused reading's spread / sqrt(n), else None (a raw reading
    with no budget: its own noise is not known from itself). The calibration's part and the
    edge break's stay the same from trial to trial: they are in the operators' and the
    part's terms, not the repeatability."""
    gap = quantity == "gap"
    if isinstance(reading, FusedReading):
        budget = reading.gap_U if gap else reading.flush_U
        plain = reading.gap_u_mm if gap else reading.flush_u_mm
    else:
        budget, plain = (reading.gap_u if gap else reading.flush_u), None
    if budget is None:
        return plain
    phase = math.sqrt(sum(c.u_mm**2 for c in budget.components if c.name == PIXEL_PHASE))
    return float(math.hypot(budget.part("A"), phase))


def locate_station(point, members_allowed, raw, fused, window_mm: float) -> StationReading:
    """The reading a run gives a station at ``point``: the fused reading nearest it within
    ``window_mm`` whose raw readings are mostly in ``members_allowed`` (the station's leg; None: any),
    else the raw reading nearest it in that leg, else none."""
    p = np.asarray(point, dtype=float)
    allowed = None if members_allowed is None else set(members_allowed)
    best = None
    for f in fused:
        if allowed is not None and sum(m in allowed for m in f.members) * 2 <= len(f.members):
            continue
        d = float(math.hypot(f.x_mm - p[0], f.y_mm - p[1]))
        if d <= window_mm and (best is None or d < best[0]):
            best = (d, f)
    if best is not None:
        d, f = best
        return StationReading(
            "fused",
            f.gap_mm,
            f.flush_mm,
            type_a_u(f, "gap"),
            type_a_u(f, "flush"),
            f.n,
            (float(p[0]), float(p[1])),
            d,
            tuple(f.members),
        )
    raw_xy = np.array([[r.x_mm, r.y_mm] for r in raw], dtype=float).reshape(-1, 2)
    idx = np.arange(len(raw_xy)) if allowed is None else np.array(sorted(allowed), dtype=int)
    if idx.size:
        dist = np.hypot(*(raw_xy[idx] - p).T)
        k = int(np.argmin(dist))
        if dist[k] <= window_mm:
            r = raw[int(idx[k])]  # a single reading: its Type A is its budget's (None without one)
            return StationReading(
                "raw",
                r.gap_mm,
                r.flush_mm,
                type_a_u(r, "gap"),
                type_a_u(r, "flush"),
                1,
                (float(p[0]), float(p[1])),
                float(dist[k]),
                (int(idx[k]),),
            )
    return StationReading("none", None, None, None, None, 0, (float(p[0]), float(p[1])), None, ())
