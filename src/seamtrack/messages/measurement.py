"""Vision's answer to one picture: the case, the seam lines, their crossings, the corners.

Conventions (DESIGN.md section 2): base frame, mm and radians; θ is the angle
from the stripes' +y direction to the seam's forward-pointing direction (90°:
aligned; < 90°: the seam heads left); offsets are the seam's lateral
position, positive left; flush is the robot's right panel minus its left one.

These are plain frozen records; :func:`seamtrack.vision.measure` makes them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

import numpy as np

__all__ = [
    "CASES",
    "Case",
    "CrossingQuality",
    "Crossing",
    "SeamHint",
    "TracedLine",
    "SeamLine",
    "Corner",
    "StripeLog",
    "Timing",
    "Measurement",
]

#: What the stripes cross (DESIGN.md section 3): no seam, one seam line, two or more.
Case = Literal["none", "single", "double"]
CASES: tuple[Case, ...] = ("none", "single", "double")


class TracedLine(Protocol):
    """What a :class:`SeamLine` keeps of the dark line the vision traced in the
    ambient image (:class:`seamtrack.vision.ambient_trace.AmbientLine` is one)."""

    @property
    def direction(self) -> np.ndarray:
        """Unit direction (x, y), shape (2,), pointing forward (x >= 0)."""

    @property
    def length_mm(self) -> float:
        """Extent of the traced stretch along the line."""

    @property
    def extent(self) -> np.ndarray:
        """The stretch's two ends, shape (2, 2), the rear one first (base frame, mm)."""


@dataclass(frozen=True)
class CrossingQuality:
    """How much a crossing can be trusted.

    ``contrast`` is 1 - floor / panel level of the break; ``n_left`` and
    ``n_right`` the points used in each panel's fit; ``fit_rms_mm`` the fit's
    RMS residual; ``score`` a summary in [0, 1] (1: clean, both panels fully
    seen, residuals at the noise of a good stripe). ``flush_u_mm`` is the
    fitted step's standard uncertainty from the fit itself (its residuals, their
    correlation along the stripe and the points' spread), ``edge_u_mm`` each
    edge's (left, right) along the stripe from the signal's scatter and slope
    there: the Type A inputs of the reading's uncertainty (NaN: not known).
    Where the vision combined readings (a flush from both stripes' fits, a gap
    with the ambient image's width), ``flush_u_mm`` is the combined flush's and
    ``gap_u_mm`` the combined gap's standard uncertainty across the seam; NaN
    ``gap_u_mm``: the gap is the stripe's alone, its Type A from ``edge_u_mm``.
    ``gap_phase_u_mm`` is the part of the gap's uncertainty the pixels' phase
    against the ambient image's edges leaves (a Type B term, shared by the
    frames of one stretch; NaN: none or not known). ``flush_texture_u_mm`` is
    the flush's standard uncertainty from the ambient light's texture under
    the stripe, which moves its centres and which the fit's residuals do not
    show (:mod:`seamtrack.vision.background_texture`; a Type A term read from
    the rows beside the stripe; NaN: not known). ``gap_per_rad_mm`` is how far the
    stripe's gap moves per radian of the direction it was read across (its edges'
    vector along that direction: the edges need not lie square along the stripe), for
    the direction's part of its uncertainty (NaN: not read across a direction alone).
    """

    contrast: float
    n_left: int
    n_right: int
    fit_rms_mm: float
    score: float
    flush_u_mm: float = math.nan
    edge_u_mm: tuple[float, float] = (math.nan, math.nan)
    gap_u_mm: float = math.nan
    gap_phase_u_mm: float = math.nan
    flush_texture_u_mm: float = math.nan
    gap_per_rad_mm: float = math.nan


@dataclass(frozen=True)
class Crossing:
    """Where one stripe crosses one seam line (base frame, mm).

    ``gap_mm`` is perpendicular to the seam, in the skin plane, from wall to
    wall for the edge break given to :func:`seamtrack.vision.measure` (None where the vision
    withholds it, ``gap_source`` saying why: the seam's direction unknown, a shallow
    crossing with no dark line near it, the seam turning at the stripe, a stripes-only
    line's two gaps disagreeing;
    ``width_along_mm``, between the edges as the light shows them, is then all there
    is); ``flush_mm`` is the robot's right panel minus its left panel, normal to the
    skin. ``gap_source``/``flush_source`` name the evidence (docs/readings.md:
    ``stripe``, ``ambient``, ``stripe+ambient``, or why the gap is None).
    """

    stripe: str
    x_mm: float
    y_mm: float
    z_mm: float
    gap_mm: float | None
    flush_mm: float
    width_along_mm: float
    quality: CrossingQuality
    pixel: tuple[float, float]
    gap_source: str = "stripe"
    flush_source: str = "stripe"
    #: the readings' uncertainties (:class:`seamtrack.uncertainty.ReadingUncertainty`:
    #: ``u_mm``, ``k``, ``U_mm`` and the budget), None where not evaluated
    gap_u: Any = field(default=None, compare=False)
    flush_u: Any = field(default=None, compare=False)

    def to_json(self) -> dict[str, Any]:
        out = {
            "stripe": self.stripe,
            "x_mm": _r(self.x_mm),
            "y_mm": _r(self.y_mm),
            "gap_mm": _r(self.gap_mm),
            "gap_source": self.gap_source,
            "flush_mm": _r(self.flush_mm),
            "quality": round(self.quality.score, 3),
        }
        for name, u in (("gap", self.gap_u), ("flush", self.flush_u)):
            if u is not None:
                out[f"{name}_u_mm"], out[f"{name}_U_mm"], out[f"{name}_k"] = _r(u.u_mm, 5), _r(u.U_mm, 5), _r(u.k, 3)
        return out


@dataclass(frozen=True)
class SeamLine:
    """One seam line seen in the image.

    Attributes
    ----------
    theta : float or None
        Radians (DESIGN.md section 2); None where the direction cannot be known
        (one stripe crosses the leg and no ambient image shows it).
    offset_mm, offset_at_o_mm : float or None
        Lateral position (positive left) at the image centre x = b and at O.
    point : tuple of float
        A base-frame point (x, y) on the line (mm).
    crossings : tuple of Crossing
        In stripe order.
        Empty for a line seen only in the ambient image (no stripe crosses it:
        a leg ahead of the stripes, parallel to them, or behind them).
    theta_source : str
        ``"ambient"`` (the dark gap followed over the patch), ``"stripes"``
        (the line through two stripes' crossings) or ``"none"``.
    offset_source : str
        ``"stripes"`` (from the crossings, along ``theta``), ``"stripe"`` (the
        crossing on the image-centre stripe itself, direction unknown),
        ``"ambient"`` (a line no stripe crosses: from the traced dark line) or
        ``"none"``. A line (nearly) parallel to the stripes has huge offsets,
        or None when exactly parallel: use ``point`` and ``direction``, or
        :meth:`x_at`.
    ambient : TracedLine or None
        The traced dark line, when there was one.
    image_centre_x_mm : float
        x of the image centre (stripe b) the offset refers to.
    theta_u : float
        The standard uncertainty of ``theta`` (rad) where the vision knows it,
        else NaN: for a line through two stripes' crossings (``theta_source``
        ``"stripes"``), from each crossing's edge uncertainties over the
        stripes' spacing; a few millimetres apart, that direction is the least
        sure the sensor gives.
    ends : tuple
        (rear, forward) along ``direction``: the base-frame point (x, y) where
        the dark line is seen to stop inside the image (a corner, where
        :attr:`Measurement.corners` then gives the two legs' intersection, or
        the seam's end), else None (it runs out of sight: the frame's edge, a
        stripe, no ambient light).
    gap_theta, gap_theta_u : float or None, float
        Where ``theta`` is None but the crossing's gap was read across the seam's
        direction as the robot's map expects it (:class:`SeamHint`): that
        direction (rad, the same convention) and its standard uncertainty; else
        None and NaN. Not a direction the picture showed: ``theta`` stays None.
    """

    theta: float | None
    offset_mm: float | None
    offset_at_o_mm: float | None
    point: tuple[float, float]
    crossings: tuple[Crossing, ...]
    theta_source: str
    offset_source: str
    image_centre_x_mm: float
    ambient: TracedLine | None = field(default=None, repr=False)
    ends: tuple[tuple[float, float] | None, tuple[float, float] | None] = (None, None)
    theta_u: float = field(default=math.nan, compare=False)
    gap_theta: float | None = None
    gap_theta_u: float = field(default=math.nan, compare=False)

    @property
    def end_point(self) -> tuple[float, float] | None:
        """Where the line stops inside the image (base frame, mm): its forward
        end if seen, else its rear end, else None."""
        return self.ends[1] if self.ends[1] is not None else self.ends[0]

    @property
    def extent(self) -> tuple[tuple[float, float], tuple[float, float]] | None:
        """The two ends (rear, forward) of the stretch of the line seen (base frame,
        mm): the traced dark line's, else the crossings' (None for one crossing)."""
        if self.ambient is not None:
            e = self.ambient.extent
            if self.direction is not None and (e[1] - e[0]) @ self.direction < 0:
                e = e[::-1]
            return (float(e[0][0]), float(e[0][1])), (float(e[1][0]), float(e[1][1]))
        if len(self.crossings) >= 2:
            cs = sorted(self.crossings, key=lambda c: c.x_mm)
            return (cs[0].x_mm, cs[0].y_mm), (cs[-1].x_mm, cs[-1].y_mm)
        return None

    def x_at(self, y_mm: float) -> float | None:
        """Base-frame x where the line meets lateral position ``y_mm`` (for a line
        across the robot's path, e.g. parallel to the stripes: how far ahead of O
        it lies on the centre line at y = 0); None where the direction is unknown
        or the line runs along x."""
        if self.theta is None:
            return None
        c = math.cos(self.theta)
        if abs(c) < 1e-6:
            return None
        return self.point[0] + (y_mm - self.point[1]) * math.sin(self.theta) / c

    @property
    def theta_deg(self) -> float | None:
        return None if self.theta is None else math.degrees(self.theta)

    @property
    def direction(self) -> np.ndarray | None:
        """Forward-pointing unit direction (x, y) in the base frame, or None."""
        if self.theta is None:
            return None
        return np.array([math.sin(self.theta), math.cos(self.theta)])

    def offset_at(self, x_mm: float) -> float | None:
        """The seam's lateral position y (mm, positive left) at base-frame x, or None
        where the direction is unknown or the seam runs along the stripes."""
        if self.theta is None:
            if self.offset_source == "stripe" and abs(x_mm - self.point[0]) < 1e-9:
                return self.point[1]
            return None
        s = math.sin(self.theta)
        if abs(s) < 1e-6:
            return None
        return self.point[1] + (x_mm - self.point[0]) * math.cos(self.theta) / s

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "theta_deg": _r(self.theta_deg, 3),
            "offset_mm": _r(self.offset_mm),
            "offset_at_o_mm": _r(self.offset_at_o_mm),
            "point_mm": [_r(v) for v in self.point],
            "end_point_mm": None if self.end_point is None else [_r(v) for v in self.end_point],
            "crossings": [c.to_json() for c in self.crossings],
            "evidence": {
                "theta": self.theta_source,
                "offset": self.offset_source,
                "gap": [c.gap_source for c in self.crossings],
                "flush": "stripe",
                "ambient_length_mm": _r(self.ambient.length_mm, 1) if self.ambient else None,
            },
        }
        if self.gap_theta is not None:
            out["gap_theta_deg"] = _r(math.degrees(self.gap_theta), 3)  # the map's direction its gaps were read across
        return out


@dataclass(frozen=True)
class SeamHint:
    """Where the robot's own map expects the seam in a picture (base frame of that
    picture, mm and rad): a point on the seam's line, its direction ``theta`` (the
    :class:`SeamLine` convention) and that direction's standard uncertainty.

    A controller that keeps a map of the seam says where it expects the next picture
    to show it (:attr:`seamtrack.messages.Decision.seam_ahead`, odom frame); the
    mission places that in the picture's base frame through odometry and hands it to
    the vision (``measure(..., seam_hint=)``). The vision reads the gap of a lone
    crossing (one stripe crosses the seam, no dark line shows its direction) across
    it where the crossing lies on the expected line; it never takes it for a
    direction the picture showed (docs/readings.md).
    """

    point_mm: tuple[float, float]
    theta: float
    theta_u: float

    def __post_init__(self) -> None:
        if not all(math.isfinite(float(v)) for v in (*self.point_mm, self.theta)) or not self.theta_u >= 0:
            raise ValueError(f"a seam hint needs a finite point and direction and an uncertainty >= 0: {self!r}")

    @property
    def direction(self) -> np.ndarray:
        """Unit direction (x, y) of the expected line, base frame."""
        return np.array([math.sin(self.theta), math.cos(self.theta)])

    def distance_mm(self, x_mm: float, y_mm: float) -> float:
        """How far the base-frame point (x, y) lies from the expected line (mm)."""
        d = self.direction
        return abs(float((x_mm - self.point_mm[0]) * d[1] - (y_mm - self.point_mm[1]) * d[0]))

    def to_json(self) -> dict[str, Any]:
        """Unrounded: a replay of the log hands the vision the very hint the run did."""
        return {
            "point_mm": [float(v) for v in self.point_mm],
            "theta_rad": float(self.theta),
            "theta_u_rad": float(self.theta_u),
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> SeamHint:
        """The hint a log recorded (:meth:`to_json`)."""
        x, y = d["point_mm"]
        return cls((float(x), float(y)), float(d["theta_rad"]), float(d["theta_u_rad"]))


@dataclass(frozen=True)
class Corner:
    """Where one seam line stops and another leaves, seen in the ambient image.

    Attributes
    ----------
    point : tuple of float
        The two lines' intersection (base frame, mm).
    incoming, outgoing : int
        Indices into :attr:`Measurement.seams`: the leg the robot follows (the
        one nearer its heading, theta nearer 90°) and the next one.
    travel_in, travel_out : tuple of float
        Unit directions of travel (base frame): along the incoming leg towards
        the corner, along the outgoing one away from it.
    turn : float
        Signed turn from ``travel_in`` to ``travel_out`` (rad, CCW positive,
        in (-pi, pi]).
    """

    point: tuple[float, float]
    incoming: int
    outgoing: int
    travel_in: tuple[float, float]
    travel_out: tuple[float, float]
    turn: float

    @property
    def turn_deg(self) -> float:
        return math.degrees(self.turn)

    def to_json(self) -> dict[str, Any]:
        return {
            "point_mm": [_r(v) for v in self.point],
            "incoming": self.incoming,
            "outgoing": self.outgoing,
            "turn_deg": _r(self.turn_deg, 2),
        }


@dataclass(frozen=True)
class StripeLog:
    """The points extracted from one stripe, for logging: pixels and base-frame points
    of the lit columns (shape (N, 2) and (N, 3))."""

    laser: str
    pixels: np.ndarray = field(repr=False)
    points: np.ndarray = field(repr=False)
    level: float = 0.0

    @property
    def n_points(self) -> int:
        return len(self.pixels)


@dataclass(frozen=True)
class Timing:
    """Seconds spent in each stage."""

    stripes: float = 0.0
    profiles: float = 0.0
    crossings: float = 0.0
    lines: float = 0.0
    total: float = 0.0

    def to_json(self) -> dict[str, Any]:
        stages = {
            "stripes": self.stripes,
            "profiles": self.profiles,
            "crossings": self.crossings,
            "lines": self.lines,
            "total": self.total,
        }
        return {k: round(v * 1000.0, 4) for k, v in stages.items()}


@dataclass(frozen=True)
class Measurement:
    """What one image shows. Falsy when no seam was found (``reason`` says why).

    Attributes
    ----------
    case : str
        ``"none"``, ``"single"`` or ``"double"``: by what the STRIPES cross.
    seams : tuple of SeamLine
        First the lines some stripe crosses (double case: the more deviated
        line first; otherwise the nearest first), then the lines seen only in
        the ambient image (no crossings; longest first). A ``none`` frame may
        hold ambient-only lines.
    corners : tuple of Corner
        Where a line seen in the ambient image stops and another leaves.
    reason : str
        Why nothing was found (empty when a seam was).
    stripes : tuple of StripeLog
    timing : Timing
    ambient_level : float
        Median brightness of the frame (DN): whether ambient evidence was there.
    refused : tuple of (Crossing, str)
        Crossings the vision's stages found that its crossing gate refused,
        with why (``seamtrack.vision.gate``): counted nowhere, kept for the log.
    seam_hint : SeamHint or None
        Where the robot's map expected the seam when the picture was measured
        (None: no map, or none given); kept so that a replay measures as the run did.
    """

    case: Case
    seams: tuple[SeamLine, ...]
    reason: str = ""
    stripes: tuple[StripeLog, ...] = field(default=(), repr=False)
    timing: Timing = field(default_factory=Timing, repr=False)
    ambient_level: float = 0.0
    corners: tuple[Corner, ...] = ()
    refused: tuple[tuple[Crossing, str], ...] = ()
    seam_hint: SeamHint | None = None

    def __bool__(self) -> bool:
        return self.case != "none"

    @property
    def crossed_seams(self) -> tuple[SeamLine, ...]:
        """The lines some stripe crosses (what the case is decided by)."""
        return tuple(s for s in self.seams if s.crossings)

    @property
    def ambient_only_seams(self) -> tuple[SeamLine, ...]:
        """The lines only the ambient image shows (no stripe crosses them)."""
        return tuple(s for s in self.seams if not s.crossings)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"case": self.case, "seams": [s.to_json() for s in self.seams]}
        if self.corners:
            out["corners"] = [c.to_json() for c in self.corners]
        if self.reason:
            out["reason"] = self.reason
        if self.refused:
            out["refused"] = [dict(c.to_json(), why=why) for c, why in self.refused]
        if self.seam_hint is not None:
            out["seam_hint"] = self.seam_hint.to_json()
        out["timing_ms"] = self.timing.to_json()
        return out


def _r(x: float | None, nd: int = 4) -> float | None:
    return None if x is None else round(float(x), nd)
