"""Simulated worlds: a skin surface carrying panels, seams and rivet rows.

A seam is a path in the skin's plane (world x, y in mm) made of straight
segments and, where a vertex has a fillet radius, circular arcs. Its
*direction of travel* is the order of its vertices. The panel on the right
of that direction stands ``flush`` higher than the panel on the left, and
the two panel edges are ``gap`` apart; both vary along the seam as a sum of
sinusoids of arc length. Panel edges are rounded or chamfered.

A *leg* is a run of the seam between two sharp corners (vertices with no
fillet and a turn of more than :data:`CORNER_MIN_TURN`); a filleted bend
stays inside one leg.

This module is simulation only: ground truth lives here.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely

from seamtrack.configfile import default_of
from seamtrack.geometry import Pose2, Rigid3
from seamtrack.sim.world_schema import (
    MAX_FLUSH_MM,
    MAX_GAP_MM,
    MIN_CYLINDER_RADIUS_MM,
    MIN_GAP_MM,
    RivetsTable,
    SeamTable,
    SkinTable,
)

__all__ = [
    "Variation",
    "EdgeProfile",
    "Segment",
    "Arc",
    "Seam",
    "Skin",
    "RivetRow",
    "World",
    "SeamField",
    "CORNER_MIN_TURN",
]

CORNER_MIN_TURN = math.radians(1.0)


@dataclass(frozen=True)
class Variation:
    """A quantity along a seam: ``mean + sum(a * sin(2 pi s / wavelength + phase))``.

    ``terms`` holds (amplitude_mm, wavelength_mm, phase_rad) triples.
    """

    mean: float
    terms: tuple[tuple[float, float, float], ...] = ()

    def __post_init__(self) -> None:
        if not math.isfinite(self.mean):
            raise ValueError("variation mean must be a finite number")
        for a, lam, ph in self.terms:
            if not (math.isfinite(a) and math.isfinite(lam) and math.isfinite(ph)):
                raise ValueError("variation amplitude, wavelength and phase must be finite numbers")
            if not lam > 0:
                raise ValueError("variation wavelength must be positive")
        object.__setattr__(self, "terms", tuple(tuple(float(v) for v in t) for t in self.terms))

    def __call__(self, s) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        out = np.full(s.shape, self.mean)
        for a, lam, ph in self.terms:
            out = out + a * np.sin((2.0 * math.pi / lam) * s + ph)
        return out

    @property
    def min(self) -> float:
        return self.mean - sum(abs(a) for a, _, _ in self.terms)

    @property
    def max(self) -> float:
        return self.mean + sum(abs(a) for a, _, _ in self.terms)


@dataclass(frozen=True)
class EdgeProfile:
    """How a panel edge is finished: ``round`` (radius), ``chamfer`` (45°, leg length) or ``sharp``."""

    kind: str = default_of(SeamTable, "edge")
    size_mm: float = default_of(SeamTable, "edge_mm")

    def __post_init__(self) -> None:
        if self.kind not in ("round", "chamfer", "sharp"):
            raise ValueError(f"edge kind must be round, chamfer or sharp, got {self.kind!r}")
        if not self.size_mm >= 0:
            raise ValueError("edge size_mm must not be negative")

    @property
    def width(self) -> float:
        return 0.0 if self.kind == "sharp" else self.size_mm

    def _integral(self, e):
        """Integral of the surface-tilt cosine from the wall (0) out to e (mm), e >= 0."""
        r = np.float32(self.width)
        e = np.maximum(np.asarray(e, dtype=np.float32), 0.0)
        if r <= 0:
            return e
        if self.kind == "chamfer":
            c = np.float32(math.sqrt(0.5))
            return np.where(e < r, c * e, c * r + (e - r))
        u = np.clip(1.0 - e / r, 0.0, 1.0)
        H = 0.5 * (u * np.sqrt(np.maximum(1.0 - u * u, 0.0)) + np.arcsin(u))
        return np.where(e < r, r * (np.float32(math.pi / 4) - H), r * np.float32(math.pi / 4) + (e - r))

    def pixel_shade(self, e, footprint_mm: float):
        """Shading of a pixel centred at distance e from the wall (negative: in the
        gap), integrated over its footprint across the edge: (mean cosine of the
        panel surface over the whole pixel, fraction of the pixel over the gap)."""
        e = np.asarray(e, dtype=np.float32)
        half = np.float32(0.5 * footprint_mm)
        shade = (self._integral(e + half) - self._integral(e - half)) / np.float32(footprint_mm)
        gap = np.clip((half - e) / np.float32(footprint_mm), 0.0, 1.0)
        return shade.astype(np.float32), gap.astype(np.float32)

    def drop(self, e):
        """Height drop (mm) and cosine of the surface tilt at distance e >= 0 from the wall."""
        e = np.asarray(e, dtype=np.float32)
        r = np.float32(self.width)
        if r <= 0:
            return np.zeros_like(e), np.ones_like(e)
        inside = e < r
        if self.kind == "chamfer":
            drop = np.where(inside, r - e, 0.0).astype(np.float32)
            cos = np.where(inside, np.float32(math.sqrt(0.5)), np.float32(1.0))
            return drop, cos
        q = np.clip(r - e, 0.0, r)
        root = np.sqrt(np.maximum(r * r - q * q, 0.0))
        drop = r - root
        cos = np.where(inside, root / r, 1.0).astype(np.float32)
        return drop.astype(np.float32), cos


@dataclass(frozen=True)
class Segment:
    """A straight piece of a seam from ``a`` to ``b``, starting at arc length ``s0``."""

    a: np.ndarray
    b: np.ndarray
    s0: float

    @cached_property  # the field and the evaluation ask for these per call: computed once
    def length(self) -> float:
        return float(np.linalg.norm(self.b - self.a))

    @cached_property
    def direction(self) -> np.ndarray:
        d = (self.b - self.a) / self.length
        d.setflags(write=False)
        return d

    def point_at(self, s: float) -> np.ndarray:
        return self.a + (s - self.s0) * self.direction

    def tangent_at(self, s: float) -> np.ndarray:
        return self.direction

    def field(self, px, py):
        """Signed distance (left of travel positive), arc length, and whether the
        projection falls on the piece, for points (px, py) (float32 arrays)."""
        u = self.direction.astype(np.float32)
        dx = px - np.float32(self.a[0])
        dy = py - np.float32(self.a[1])
        t = u[0] * dx + u[1] * dy
        d = u[0] * dy - u[1] * dx
        on = (t >= 0) & (t <= self.length)
        return d, t + np.float32(self.s0), on, t

    def bbox(self) -> tuple[float, float, float, float]:
        return (
            min(self.a[0], self.b[0]),
            min(self.a[1], self.b[1]),
            max(self.a[0], self.b[0]),
            max(self.a[1], self.b[1]),
        )


@dataclass(frozen=True)
class Arc:
    """A circular piece of a seam: centre, radius, start angle, signed sweep (CCW > 0)."""

    centre: np.ndarray
    radius: float
    start: float
    sweep: float
    s0: float

    @property
    def length(self) -> float:
        return abs(self.sweep) * self.radius

    def point_at(self, s: float) -> np.ndarray:
        ang = self.start + math.copysign((s - self.s0) / self.radius, self.sweep)
        return self.centre + self.radius * np.array([math.cos(ang), math.sin(ang)])

    def tangent_at(self, s: float) -> np.ndarray:
        ang = self.start + math.copysign((s - self.s0) / self.radius, self.sweep)
        sign = 1.0 if self.sweep > 0 else -1.0
        return sign * np.array([-math.sin(ang), math.cos(ang)])

    @property
    def a(self) -> np.ndarray:
        return self.point_at(self.s0)

    @property
    def b(self) -> np.ndarray:
        return self.point_at(self.s0 + self.length)

    def field(self, px, py):
        dx = px - np.float32(self.centre[0])
        dy = py - np.float32(self.centre[1])
        rho = np.sqrt(dx * dx + dy * dy)
        rel = np.arctan2(dy, dx) - np.float32(self.start)
        rel = (rel + np.float32(math.pi)) % np.float32(2 * math.pi) - np.float32(math.pi)
        if self.sweep < 0:
            rel = -rel
        # a left (CCW) turn has its centre on the left: left of travel is inside the circle
        d = (np.float32(self.radius) - rho) if self.sweep > 0 else (rho - np.float32(self.radius))
        t = rel * np.float32(self.radius)
        on = (rel >= 0) & (rel <= abs(self.sweep))
        return d, t + np.float32(self.s0), on, t

    def bbox(self) -> tuple[float, float, float, float]:
        ang = self.start + np.linspace(0.0, self.sweep, 65)
        pts = self.centre + self.radius * np.column_stack([np.cos(ang), np.sin(ang)])
        return (pts[:, 0].min(), pts[:, 1].min(), pts[:, 0].max(), pts[:, 1].max())


def _build_pieces(vertices: np.ndarray, closed: bool, fillets: np.ndarray):
    """Lines and fillet arcs of a polyline; also its sharp corners.

    Segment j runs from vertex j to vertex j+1 (for a closed seam the last
    one returns to vertex 0). Vertex k joins segment k-1 (incoming) to
    segment k (outgoing); a fillet there trims both and inserts an arc.
    Returns (pieces in travel order, [(arc length, position, turn)]).
    """
    n = len(vertices)
    n_seg = n if closed else n - 1
    ends = [(vertices[j], vertices[(j + 1) % n]) for j in range(n_seg)]
    units = [(b - a) / np.linalg.norm(b - a) for a, b in ends]
    joints = range(n) if closed else range(1, n - 1)
    trim_start = [0.0] * n_seg
    trim_end = [0.0] * n_seg
    turn_at: dict[int, float] = {}
    for k in joints:
        u1, u2 = units[(k - 1) % n_seg], units[k % n_seg]
        turn_at[k] = math.atan2(u1[0] * u2[1] - u1[1] * u2[0], float(u1 @ u2))
        r = float(fillets[k])
        if r > 0 and abs(turn_at[k]) > 1e-9:
            trim = r * math.tan(abs(turn_at[k]) / 2.0)
            trim_end[(k - 1) % n_seg] += trim
            trim_start[k % n_seg] += trim
    pieces: list[Segment | Arc] = []
    corners: list[tuple[float, np.ndarray, float]] = []
    s = 0.0
    for j in range(n_seg):
        a, b = ends[j]
        u = units[j]
        L = float(np.linalg.norm(b - a))
        if trim_start[j] + trim_end[j] > L + 1e-9:
            raise ValueError(f"the fillets at both ends of segment {j} do not fit in its {L:.1f} mm")
        a2, b2 = a + trim_start[j] * u, b - trim_end[j] * u
        if np.linalg.norm(b2 - a2) > 1e-9:
            pieces.append(Segment(a2, b2, s))
            s += float(np.linalg.norm(b2 - a2))
        k = (j + 1) % n
        if k not in turn_at or abs(turn_at[k]) <= 1e-9:
            continue
        turn = turn_at[k]
        r = float(fillets[k])
        if r > 0:
            left = np.array([-u[1], u[0]])
            centre = b2 + (left if turn > 0 else -left) * r
            start = math.atan2(b2[1] - centre[1], b2[0] - centre[0])
            arc = Arc(centre, r, start, turn, s)
            pieces.append(arc)
            s += arc.length
        elif abs(turn) > CORNER_MIN_TURN:
            corners.append((s, np.array(b, dtype=float), turn))
    return pieces, corners


@dataclass(frozen=True)
class Seam:
    """One seam: a path with gap, flush and edge finish."""

    name: str
    vertices: np.ndarray
    closed: bool = False
    gap: Variation = Variation(default_of(SeamTable, "gap_mm").mean)
    flush: Variation = Variation(default_of(SeamTable, "flush_mm").mean)
    edge: EdgeProfile = EdgeProfile()
    fillets: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        v = np.array(self.vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2 or len(v) < 2:
            raise ValueError("a seam needs at least two [x, y] vertices")
        if self.closed and len(v) < 3:
            raise ValueError("a closed seam needs at least three vertices")
        if self.closed and np.allclose(v[0], v[-1]):
            v = v[:-1]
        steps = np.linalg.norm(np.diff(np.vstack([v, v[:1]]) if self.closed else v, axis=0), axis=1)
        if np.any(steps < 1e-6):
            raise ValueError("a seam has two consecutive vertices at the same place")
        v.setflags(write=False)
        object.__setattr__(self, "vertices", v)
        fil = tuple(float(f) for f in self.fillets) if self.fillets else (0.0,) * len(v)
        if len(fil) == 1:
            fil = fil * len(v)
        if len(fil) != len(v):
            raise ValueError(f"a seam needs one fillet radius or one per vertex ({len(v)}), got {len(fil)}")
        if any(f < 0 for f in fil):
            raise ValueError("fillet radii must not be negative")
        object.__setattr__(self, "fillets", fil)
        if self.gap.min <= MIN_GAP_MM:
            raise ValueError(
                f"seam {self.name}: gap must stay above {MIN_GAP_MM:g} mm (its minimum is {self.gap.min:.3f})"
            )
        if self.gap.max > MAX_GAP_MM:
            raise ValueError(f"seam {self.name}: gap must stay at most {MAX_GAP_MM:g} mm")
        if max(abs(self.flush.min), abs(self.flush.max)) > MAX_FLUSH_MM:
            raise ValueError(f"seam {self.name}: |flush| must stay at most {MAX_FLUSH_MM:g} mm")
        _ = self._pieces  # validates fillets

    @cached_property
    def _pieces(self):
        return _build_pieces(self.vertices, self.closed, np.array(self.fillets))

    @property
    def pieces(self) -> list:
        return self._pieces[0]

    @property
    def corners(self) -> list[tuple[float, np.ndarray, float]]:
        """Sharp corners: (arc length, position, signed turn angle; CCW > 0)."""
        return self._pieces[1]

    @property
    def length(self) -> float:
        last = self.pieces[-1]
        return last.s0 + last.length

    def leg_index(self, s) -> np.ndarray:
        """Which leg (0-based) arc lengths belong to."""
        bounds = np.array([c[0] for c in self.corners])
        idx = np.searchsorted(bounds, np.asarray(s), side="right")
        if self.closed and len(bounds):
            idx = np.where(idx == len(bounds), 0, idx)
        return idx

    @property
    def n_legs(self) -> int:
        n = len(self.corners)
        return max(n, 1) if self.closed else n + 1

    def leg_range(self, leg: int) -> tuple[float, float]:
        """Arc-length interval of a leg (for a closed seam the first leg wraps past the start)."""
        bounds = [c[0] for c in self.corners]
        if self.closed and bounds:
            starts = bounds
            ends = bounds[1:] + [bounds[0] + self.length]
            k = (leg - 1) % len(bounds)
            return starts[k], ends[k]
        edges = [0.0] + bounds + [self.length]
        return edges[leg], edges[leg + 1]

    @cached_property
    def _piece_ends(self) -> list[float]:
        return [p.s0 + p.length for p in self.pieces]

    @cached_property
    def _piece_index(self) -> shapely.STRtree:
        """An R-tree of the pieces' bounding boxes: which pieces are near a place is a
        query whose cost does not grow with the seam's length."""
        boxes = np.array([p.bbox() for p in self.pieces], dtype=float)
        return shapely.STRtree(shapely.box(boxes[:, 0], boxes[:, 1], boxes[:, 2], boxes[:, 3]))

    def pieces_near(self, box: tuple[float, float, float, float], margin_mm: float = 0.0) -> list[int]:
        """Indices (in travel order) of the pieces whose bounding box, grown by ``margin_mm``,
        meets ``box`` (x0, y0, x1, y1)."""
        x0, y0, x1, y1 = box
        hits = self._piece_index.query(shapely.box(x0 - margin_mm, y0 - margin_mm, x1 + margin_mm, y1 + margin_mm))
        return sorted(int(i) for i in hits)

    def piece_at(self, s: float):
        s = s % self.length if self.closed else min(max(s, 0.0), self.length)
        k = bisect.bisect_left(self._piece_ends, s - 1e-9)
        return self.pieces[min(k, len(self.pieces) - 1)], s

    def point_at(self, s: float) -> np.ndarray:
        p, s = self.piece_at(s)
        return p.point_at(s)

    def tangent_at(self, s: float) -> np.ndarray:
        p, s = self.piece_at(s)
        return p.tangent_at(s)

    def bbox(self) -> tuple[float, float, float, float]:
        boxes = np.array([p.bbox() for p in self.pieces])
        return (boxes[:, 0].min(), boxes[:, 1].min(), boxes[:, 2].max(), boxes[:, 3].max())

    @cached_property
    def vertex_normals(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Pseudo-normal (left of travel) at the start and end of each piece, for signs past the ends
        (computed once: the field asks for them on every call)."""
        out = []
        pieces = self.pieces
        for i, p in enumerate(pieces):
            t0, t1 = p.tangent_at(p.s0), p.tangent_at(p.s0 + p.length)
            n0, n1 = np.array([-t0[1], t0[0]]), np.array([-t1[1], t1[0]])
            prev = pieces[i - 1] if (i > 0 or self.closed) else None
            nxt = pieces[(i + 1) % len(pieces)] if (i < len(pieces) - 1 or self.closed) else None
            if prev is not None:
                tp = prev.tangent_at(prev.s0 + prev.length)
                m = n0 + np.array([-tp[1], tp[0]])
                n0 = m / np.linalg.norm(m) if np.linalg.norm(m) > 1e-9 else n0
            if nxt is not None:
                tn = nxt.tangent_at(nxt.s0)
                m = n1 + np.array([-tn[1], tn[0]])
                n1 = m / np.linalg.norm(m) if np.linalg.norm(m) > 1e-9 else n1
            out.append((n0, n1))
        return out


@dataclass(frozen=True)
class SeamField:
    """Per-point seam quantities: signed distance to the nearest seam (left of
    travel positive), the arc length there, and the seam's index (-1: none)."""

    distance: np.ndarray
    s: np.ndarray
    seam: np.ndarray


@dataclass(frozen=True)
class Skin:
    """The skin surface: flat (z = 0) or a convex cylinder whose top line runs
    along ``axis`` (a unit vector in the xy plane) through ``axis_point``."""

    kind: str = default_of(SkinTable, "kind")
    radius_mm: float = math.inf
    axis_point: tuple[float, float] = (0.0, 0.0)
    axis_deg: float = default_of(SkinTable, "axis_deg")
    # not a file default (a world file must give its extent): a convenience for worlds built in code
    extent: tuple[float, float, float, float] = (-1000.0, -1000.0, 1000.0, 1000.0)
    albedo: float = default_of(SkinTable, "albedo")
    texture: float = default_of(SkinTable, "texture")
    texture_seed: int = default_of(SkinTable, "texture_seed")

    def __post_init__(self) -> None:
        if self.kind not in ("flat", "cylinder"):
            raise ValueError(f"skin kind must be flat or cylinder, got {self.kind!r}")
        if self.kind == "cylinder" and not (MIN_CYLINDER_RADIUS_MM <= self.radius_mm < 1e7):
            raise ValueError(
                f"a cylinder skin needs radius_mm of at least {MIN_CYLINDER_RADIUS_MM:g} (gentle curvature)"
            )
        x0, y0, x1, y1 = self.extent
        if not (x1 > x0 and y1 > y0):
            raise ValueError("skin extent must be [x_min, y_min, x_max, y_max] with max > min")
        if not 0 < self.albedo < 1:
            raise ValueError("skin albedo must be between 0 and 1 (a reflectance)")

    @property
    def axis(self) -> np.ndarray:
        a = math.radians(self.axis_deg)
        return np.array([math.cos(a), math.sin(a)])

    def lateral(self, x, y):
        """Signed distance from the cylinder's top line, in the skin plane."""
        ax = self.axis
        return (np.asarray(y) - self.axis_point[1]) * ax[0] - (np.asarray(x) - self.axis_point[0]) * ax[1]

    def height(self, x, y) -> np.ndarray:
        """Surface height z at world (x, y)."""
        if self.kind == "flat":
            return np.zeros(np.broadcast(np.asarray(x), np.asarray(y)).shape)
        w = self.lateral(x, y)
        R = self.radius_mm
        return np.sqrt(np.maximum(R * R - w * w, 0.0)) - R

    def normal(self, x, y) -> np.ndarray:
        """Unit surface normal(s) at world (x, y), shape (..., 3)."""
        if self.kind == "flat":
            shape = np.broadcast(np.asarray(x), np.asarray(y)).shape
            n = np.zeros(shape + (3,))
            n[..., 2] = 1.0
            return n
        w = np.asarray(self.lateral(x, y), dtype=float)
        R = self.radius_mm
        ax = self.axis
        perp = np.array([-ax[1], ax[0]])  # direction of increasing lateral w
        sin_t = w / R
        cos_t = np.sqrt(np.maximum(1 - sin_t**2, 0.0))
        return np.stack([sin_t * perp[0], sin_t * perp[1], cos_t], axis=-1)

    def inside(self, x, y) -> np.ndarray:
        x0, y0, x1, y1 = self.extent
        return (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)

    def base_frame(self, pose: Pose2) -> Rigid3:
        """The robot's base frame in 3-D: origin on the surface under O, z along
        the surface normal, x along the heading projected on the tangent plane."""
        z = float(self.height(pose.x, pose.y))
        n = self.normal(pose.x, pose.y)
        h = np.array([math.cos(pose.yaw), math.sin(pose.yaw), 0.0])
        x_axis = h - (h @ n) * n
        x_axis /= np.linalg.norm(x_axis)
        y_axis = np.cross(n, x_axis)
        return Rigid3(np.column_stack([x_axis, y_axis, n]), np.array([pose.x, pose.y, z]))


@dataclass(frozen=True)
class RivetRow:
    """Flush countersunk rivets every ``pitch_mm`` from ``start`` to ``end``."""

    start: tuple[float, float]
    end: tuple[float, float]
    pitch_mm: float = default_of(RivetsTable, "pitch_mm")
    head_diameter_mm: float = default_of(RivetsTable, "head_diameter_mm")

    def __post_init__(self) -> None:
        if not self.pitch_mm > self.head_diameter_mm:
            raise ValueError("rivet pitch_mm must exceed the head diameter")
        if not self.head_diameter_mm > 0:
            raise ValueError("rivet head_diameter_mm must be positive")
        if math.dist(self.start, self.end) < 1e-6:
            raise ValueError("a rivet row needs distinct start and end")

    def centres(self) -> np.ndarray:
        a, b = np.array(self.start), np.array(self.end)
        n = int(math.floor(np.linalg.norm(b - a) / self.pitch_mm)) + 1
        u = (b - a) / np.linalg.norm(b - a)
        return a + np.outer(np.arange(n) * self.pitch_mm, u)


@dataclass(frozen=True)
class World:
    """A skin with its seams and rivets, and where a run starts."""

    name: str
    skin: Skin
    seams: tuple[Seam, ...] = ()
    rivets: tuple[RivetRow, ...] = ()
    start: Pose2 | None = None
    description: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "seams", tuple(self.seams))
        object.__setattr__(self, "rivets", tuple(self.rivets))
        names = [s.name for s in self.seams]
        if len(set(names)) != len(names):
            raise ValueError(f"seam names must be unique, got {names}")

    @cached_property
    def rivet_centres(self) -> np.ndarray:
        if not self.rivets:
            return np.zeros((0, 2))
        return np.vstack([r.centres() for r in self.rivets])

    @cached_property
    def rivet_radius(self) -> np.ndarray:
        if not self.rivets:
            return np.zeros(0)
        return np.concatenate([np.full(len(r.centres()), r.head_diameter_mm / 2) for r in self.rivets])

    def seam_field(self, px, py, *, near: tuple[float, float, float, float] | None = None) -> SeamField:
        """Signed distance to the nearest seam for points (float32 arrays).

        ``near`` (x0, y0, x1, y1) limits the work to pieces whose bounding
        box, grown by 20 mm, touches that box. Points nearer to no piece get
        distance +inf and seam -1.
        """
        best = np.full(px.shape, np.inf, dtype=np.float32)
        signed = np.full(px.shape, np.inf, dtype=np.float32)
        s_best = np.zeros(px.shape, dtype=np.float32)
        seam_idx = np.full(px.shape, -1, dtype=np.int16)
        for k, seam in enumerate(self.seams):
            normals = seam.vertex_normals
            which = range(len(seam.pieces)) if near is None else seam.pieces_near(near, 20.0)
            for i in which:
                piece, (n0, n1) = seam.pieces[i], normals[i]
                d, s, on, t = piece.field(px, py)
                unsigned = np.abs(d)
                sgn = d
                off = np.flatnonzero(~on)
                if off.size:
                    # past an end: distance to the end point, sign by the pseudo-normal there
                    qx, qy, tt = px[off], py[off], t[off]
                    before = tt < 0
                    ex = np.where(before, np.float32(piece.a[0]), np.float32(piece.b[0]))
                    ey = np.where(before, np.float32(piece.a[1]), np.float32(piece.b[1]))
                    nx = np.where(before, np.float32(n0[0]), np.float32(n1[0]))
                    ny = np.where(before, np.float32(n0[1]), np.float32(n1[1]))
                    dist_end = np.hypot(qx - ex, qy - ey)
                    unsigned = unsigned.copy()
                    unsigned[off] = dist_end
                    sgn = sgn.copy()
                    sgn[off] = np.where((qx - ex) * nx + (qy - ey) * ny >= 0, dist_end, -dist_end)
                    s = s.copy()
                    s[off] = np.where(before, np.float32(piece.s0), np.float32(piece.s0 + piece.length))
                better = unsigned < best
                best = np.where(better, unsigned, best)
                signed = np.where(better, sgn, signed)
                s_best = np.where(better, s, s_best)
                seam_idx = np.where(better, np.int16(k), seam_idx)
        return SeamField(signed, s_best, seam_idx)
