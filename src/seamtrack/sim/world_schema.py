"""The world file's settings, each declared once: type, default, bounds, unit, description.

A world file (docs/worlds.md; the built-in worlds in ``seamtrack/data/worlds``)
has a ``[skin]``, any number of ``[[seam]]`` and ``[[rivets]]``, and an
optional ``[start]``. The loader (:mod:`seamtrack.sim.world_file`), the
defaults of :class:`~seamtrack.sim.world.Skin`, :class:`~seamtrack.sim.world.Seam`,
:class:`~seamtrack.sim.world.EdgeProfile` and :class:`~seamtrack.sim.world.RivetRow`,
the reference page (docs/settings.md) and the error messages come from the
models here. The world as a whole is checked by
:func:`seamtrack.sim.world_checks.check_world` (called from the file's schema).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from seamtrack.configfile import Settings, problem, setting

__all__ = [
    "SkinTable",
    "VariationTable",
    "SeamTable",
    "RivetsTable",
    "StartTable",
    "MAX_VERTICES",
    "MIN_WAVELENGTH_MM",
    "MIN_CYLINDER_RADIUS_MM",
    "MIN_GAP_MM",
    "MAX_GAP_MM",
    "MAX_FLUSH_MM",
]

#: A seam has at most this many vertices: a 100 m seam given every millimetre (curves are fillets,
#: not fine polylines); refused before the seam's geometry is built.
MAX_VERTICES = 100_000
#: Gap and flush vary with wavelengths of at least this (they vary slowly along a seam, and the
#: renderer samples them every millimetre).
MIN_WAVELENGTH_MM = 10.0
#: A cylinder skin is gently curved: the renderer treats each pixel's footprint as flat.
MIN_CYLINDER_RADIUS_MM = 500.0
#: The gap stays in this window along the whole seam: below it the groove is narrower than the
#: renderer's sampling of the edges; above it no panel joint.
MIN_GAP_MM, MAX_GAP_MM = 0.05, 10.0
#: |flush| stays below this along the whole seam: a step this high is no flush joint.
MAX_FLUSH_MM = 5.0

Pair = Annotated[list[float], Field(min_length=2, max_length=2)]
Term = Annotated[list[float], Field(min_length=3, max_length=3)]


class SkinTable(Settings):
    """`[skin]`: the skin surface, flat (z = 0) or a convex cylinder whose top line runs through
    `axis_point_mm` in direction `axis_deg`."""

    kind: Literal["flat", "cylinder"] = setting("flat", doc="the surface's shape")
    extent_mm: list[float] = setting(
        doc="x_min, y_min, x_max, y_max: beyond it there is no skin", unit="mm", min_length=4, max_length=4
    )
    albedo: float = setting(0.55, doc="diffuse reflectance of the paint", ge=0.05, le=0.95)
    texture: float = setting(0.04, doc="contrast of the paint's texture", ge=0, le=0.3)
    texture_seed: int = setting(7, doc="seed of the paint's texture", ge=0)
    radius_mm: float | None = setting(
        None,
        doc="a cylinder's radius (required for a cylinder; gently curved)",
        unit="mm",
        ge=MIN_CYLINDER_RADIUS_MM,
        lt=1e7,
    )
    axis_point_mm: Pair = setting([0.0, 0.0], doc="a point of a cylinder's top line", unit="mm")
    axis_deg: float = setting(0.0, doc="direction of a cylinder's top line", unit="°")

    @model_validator(mode="after")
    def _shape(self) -> SkinTable:
        if self.kind == "cylinder" and self.radius_mm is None:
            raise problem("radius_mm", "required for a cylinder skin")
        x0, y0, x1, y1 = self.extent_mm
        if not (x1 > x0 and y1 > y0):
            raise problem("extent_mm", f"must be [x_min, y_min, x_max, y_max] with max > min, got {self.extent_mm}")
        return self


class VariationTable(Settings):
    """`[seam.gap_mm]`, `[seam.flush_mm]`: a quantity along the seam, its mean plus sinusoids of arc
    length s: `mean + sum(a sin(2π s / wavelength + phase))`."""

    mean: float = setting(doc="the mean", unit="mm")
    variation: list[Term] = setting(
        [], doc=f"[amplitude_mm, wavelength_mm, phase_deg] terms (wavelength at least {MIN_WAVELENGTH_MM:g} mm)"
    )

    @model_validator(mode="after")
    def _wavelengths(self) -> VariationTable:
        for i, (_, lam, _) in enumerate(self.variation):
            if not lam >= MIN_WAVELENGTH_MM:
                raise problem(
                    f"variation[{i}]",
                    f"wavelength_mm must be at least {MIN_WAVELENGTH_MM:g} mm "
                    f"(gap and flush vary slowly along a seam), got {lam!r}",
                )
        return self

    @property
    def low(self) -> float:
        return self.mean - sum(abs(t[0]) for t in self.variation)

    @property
    def high(self) -> float:
        return self.mean + sum(abs(t[0]) for t in self.variation)


class SeamTable(Settings):
    """`[[seam]]`: a seam, a path of vertices in the direction of travel; the panel right of it
    stands `flush` higher than the one on its left, the panel edges `gap` apart."""

    name: str | None = setting(None, doc="the seam's name (default: seam1, seam2, ... in file order)", min_length=1)
    points_mm: list[Pair] = setting(
        doc="[x, y] vertices in the direction of travel", unit="mm", min_length=2, max_length=MAX_VERTICES
    )
    closed: bool = setting(False, doc="the last vertex joins the first")
    fillet_mm: list[Annotated[float, Field(ge=0)]] = setting(
        [0.0],
        doc="fillet radius: one number for every vertex, or a list of one per vertex (a fillet turns a "
        "corner into a circular arc)",
        unit="mm",
    )
    edge: Literal["round", "chamfer", "sharp"] = setting("round", doc="panel edge finish (chamfer: 45°)")
    edge_mm: float = setting(0.1, doc="the edge's radius or chamfer leg", unit="mm", ge=0, le=2)
    gap_mm: VariationTable = setting(
        VariationTable(mean=1.0), doc="gap between the panel edges, perpendicular to the seam"
    )
    flush_mm: VariationTable = setting(
        VariationTable(mean=0.0), doc="the panel right of travel minus the one on its left"
    )

    _fillets = field_validator("fillet_mm", mode="before")(
        lambda cls, v: [v] if isinstance(v, (int, float)) and not isinstance(v, bool) else v
    )

    @model_validator(mode="after")
    def _ranges(self) -> SeamTable:
        if not self.gap_mm.low > MIN_GAP_MM:
            raise problem(
                "gap_mm", f"must stay above {MIN_GAP_MM:g} mm along the seam (its minimum is {self.gap_mm.low:.3g})"
            )
        if not self.gap_mm.high <= MAX_GAP_MM:
            raise problem(
                "gap_mm", f"must stay at most {MAX_GAP_MM:g} mm along the seam (its maximum is {self.gap_mm.high:.3g})"
            )
        if not max(abs(self.flush_mm.low), abs(self.flush_mm.high)) <= MAX_FLUSH_MM:
            raise problem("flush_mm", f"|flush| must stay at most {MAX_FLUSH_MM:g} mm along the seam")
        return self


class RivetsTable(Settings):
    """`[[rivets]]`: a row of flush countersunk rivets every `pitch_mm` from `start_mm` to `end_mm`."""

    start_mm: Pair = setting(doc="[x, y] of the first rivet", unit="mm")
    end_mm: Pair = setting(doc="[x, y] where the row ends", unit="mm")
    pitch_mm: float = setting(25.0, doc="distance between rivets (more than the head)", unit="mm", gt=0)
    head_diameter_mm: float = setting(5.0, doc="rivet head diameter", unit="mm", ge=1, le=15)

    @model_validator(mode="after")
    def _row(self) -> RivetsTable:
        if not self.pitch_mm > self.head_diameter_mm:
            raise problem(
                "pitch_mm", f"must exceed head_diameter_mm ({self.head_diameter_mm:g}), got {self.pitch_mm:g}"
            )
        if self.start_mm == self.end_mm:
            raise problem("end_mm", "a row needs distinct start and end")
        return self


class StartTable(Settings):
    """`[start]`: where a run starts, the robot's centre O and heading on the skin (optional)."""

    x_mm: float = setting(doc="O's x", unit="mm")
    y_mm: float = setting(doc="O's y", unit="mm")
    yaw_deg: float = setting(0.0, doc="heading (x forward of the robot against the world's x)", unit="°")
