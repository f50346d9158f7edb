"""The edge-break part model: how the panels' edges at the seam are broken, and
what that does to the gap the light shows.

This is a model of the part, given by the user from its drawing (``R0.1``,
``C0.1``); nothing in the image measures it. The crossings' gap is corrected
by it to read wall to wall, as a feeler gauge does
(:func:`seamtrack.vision.crossings.gap_across`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["EdgeBreak", "SHARP"]


@dataclass(frozen=True)
class EdgeBreak:
    """How the panels' edges at the seam are broken, as the part's drawing gives it
    (``R0.1``: ``EdgeBreak("round", 0.1)``; ``C0.1``: ``EdgeBreak("chamfer", 0.1)``).

    This is a *model of the part*, given by the user, for the gap; nothing in
    the image measures it.

    A feeler gauge measures the gap from wall to wall. The vision finds each
    edge where the laser's light falls half way from the panel's level to the
    gap's floor, which for a sharp edge under a symmetric blur is the wall
    itself. A broken edge returns less light: on matt paint (Lambert's law) a
    surface tilted by alpha returns cos(alpha) of the flat panel's light. As
    long as the break is narrower than the blur of the optics and the pixel
    (about one pixel's footprint, ~0.15 mm on the reference head), the blurred
    edge is a sharp one moved out from the wall by the light that is missing,

        delta = integral over the break of (1 - cos alpha(e)) de,

    ``r (1 - pi/4)`` ~ 0.215 r for a round of radius r, ``c (1 - 1/sqrt 2)`` ~
    0.293 c for a 45° chamfer of leg c (:attr:`optical_offset_mm`). The gap
    from wall to wall is then the one between the optical edges less 2 delta.

    What the first order leaves out cancels in the gap (not on either edge
    alone): the laser comes in at its sheet's tilt, so one edge faces it a
    little more (brighter) and the other a little less; and the edge's drop
    moves its light along the stripe the same way on both edges (parallax,
    and the sheet meeting the dropped surface further along x).

    Why a model: the break is narrower than a pixel, and the stripe's centres
    give out 3-4 px before the wall (their flanks run into the gap), so the
    image cannot tell a 0.1 mm round from a sharp wall 0.02 mm further out.
    The gap is only as good as the declared finish: a round of 0.1 +- 0.05 mm
    is +-0.011 mm on each edge, +-0.02 mm on the gap. For breaks wider than
    about a pixel's footprint the first order over-corrects (by ~0.005 mm an
    edge for a 0.3 mm round under the reference head's blur).

    The default is a sharp edge: no correction, the gap between the optical
    edges.
    """

    kind: str = "sharp"
    size_mm: float = 0.0
    #: the drawing's tolerance on the size (``R0.1±0.05``); None: not given, taken as
    #: half the size (a break is drawn to its size within about that)
    tolerance_mm: float | None = None

    def __post_init__(self) -> None:
        if self.tolerance_mm is not None and not (0.0 <= self.tolerance_mm <= max(self.size_mm, 0.0)):
            raise ValueError(f"edge break tolerance_mm must be between 0 and the size, got {self.tolerance_mm}")
        if self.kind not in ("sharp", "round", "chamfer"):
            raise ValueError(f"edge break kind must be sharp, round or chamfer, got {self.kind!r}")
        if not 0.0 <= self.size_mm <= 2.0:
            raise ValueError(f"edge break size_mm must be between 0 and 2, got {self.size_mm}")
        if self.kind == "sharp" and self.size_mm != 0.0:
            raise ValueError("a sharp edge has no size (size_mm must be 0)")
        if self.kind != "sharp" and self.size_mm <= 0.0:
            raise ValueError(f"a {self.kind} edge break needs a size above 0 (a sharp edge is 'sharp')")

    @classmethod
    def parse(cls, spec: str) -> EdgeBreak:
        """From a drawing's callout: ``sharp``, ``R0.1`` (round, radius in mm) or
        ``C0.1`` (45° chamfer, leg in mm); ValueError saying what is expected."""
        text = str(spec).strip()
        if text.lower() == "sharp":
            return cls()
        tol = None
        for sep in ("±", "+-", "+/-"):
            if sep in text:
                text, _, t = text.partition(sep)
                try:
                    tol = float(t)
                except ValueError:
                    tol = math.nan
                if not (math.isfinite(tol) and tol >= 0):
                    raise ValueError(
                        f"edge break {spec!r}: the tolerance after {sep} must be a number of mm (R0.1±0.05)"
                    )
                break
        kind = {"r": "round", "c": "chamfer"}.get(text[:1].lower())
        try:
            size = float(text[1:])
        except ValueError:
            size = math.nan
        if kind is None or not math.isfinite(size) or size <= 0.0:
            raise ValueError(f"edge break {spec!r}: expected sharp, R<radius mm> or C<chamfer mm> (e.g. R0.1)")
        return cls(kind, size, tol)

    def __str__(self) -> str:
        if self.kind == "sharp":
            return "sharp"
        tol = "" if self.tolerance_mm is None else f"±{self.tolerance_mm!r}"
        return f"{'R' if self.kind == 'round' else 'C'}{self.size_mm!r}{tol}"

    @property
    def gap_tolerance_mm(self) -> float:
        """Half-width (mm) of the gap's error from the break's size tolerance: both optical
        edges move together, by the offset's share of the size (0.215 for a round,
        0.293 for a chamfer) times the tolerance, uniform within it (a drawing's
        tolerance says where a part lies, not how often)."""
        if self.kind == "sharp" or self.size_mm <= 0:
            return 0.0
        return 2.0 * self.optical_offset_mm / self.size_mm * self.size_tolerance_mm

    @property
    def size_tolerance_mm(self) -> float:
        """Half-width (mm) of the break's size as made: the drawing's tolerance, or half the
        size where it gives none (a break is drawn to its size within about that)."""
        if self.kind == "sharp":
            return 0.0
        return 0.5 * self.size_mm if self.tolerance_mm is None else self.tolerance_mm

    def optical_offset_on_step_mm(self, contrast: float) -> float:
        """How far outside the wall the edge is seen (mm) where the gap's floor is not black
        but returns ``1 - contrast`` of the panel's light, as the hangar's light does on
        a groove's floor it reaches: the edge is found half way between the panel's
        level and the floor's, so the light the break does not return counts against
        that step, ``optical_offset_mm / contrast`` (first order, as the offset
        itself). ``contrast`` of 1 (a black floor), or not finite: the offset itself;
        ValueError for a contrast of 0 or less (no edge to read)."""
        if not math.isfinite(contrast) or contrast >= 1.0:
            return self.optical_offset_mm
        if contrast <= 0.0:
            raise ValueError(f"an edge's contrast must be above 0, got {contrast}")
        return self.optical_offset_mm / contrast

    @property
    def optical_offset_mm(self) -> float:
        """How far outside the wall the edge is seen (mm): the light the break does not return."""
        if self.kind == "round":
            return self.size_mm * (1.0 - math.pi / 4.0)
        if self.kind == "chamfer":
            return self.size_mm * (1.0 - math.sqrt(0.5))
        return 0.0


#: A sharp edge: no correction, the gap between the optical edges.
SHARP = EdgeBreak()
