"""The crossing gate: the last stage of :func:`~seamtrack.vision.measure`.

A crossing is kept — counted toward the case, handed to the controller,
recorded as a gap/flush reading and judged by the verdict — only if it
passes this gate. Everything it refuses is kept in
:attr:`Measurement.refused` with the reason (logged, never judged).

The gate asks whether a crossing's figures are ones a laser stripe falling
into a real gap can give on this head, and nothing else; it is a filter
over what the earlier stages found, a pure function of (image, head,
measurement). Its tests and thresholds (:class:`CrossingGate`):

1. **finite figures** — position, height, flush, width (and gap, where
   known) are finite numbers.
2. **inside the height window** — the crossing and both panels beside it
   (``z ± flush / 2``) lie within ``[z_min_mm, z_max_mm]``, the heights the
   vision was told the skin can have and built its stripe bands for. Light
   found outside them came from the bands' flank rows (kept only to read the
   background) or from something that is not the laser on the skin; a flush
   beyond the window's span cannot be measured at all (issue 11: bright
   reflections read as |flush| up to 30 mm).
3. **panels that are surfaces** — the RMS residual of the two panels' fit is
   at most ``max_fit_rms_px`` pixels of stripe displacement, turned into mm
   of height through the laser's triangulation at the crossing
   (``(dv/dz)⁻¹``: 0.25 mm on the reference head, a 30° sheet seen at
   0.147 mm/px). Why one pixel: a stripe centre on painted metal scatters by
   speckle, whose grain is about a pixel at this magnification; fully
   developed speckle (contrast 1) leaves a centre of a line several pixels
   wide within a fraction of a pixel (a third of one at 35 % contrast, issue
   13), and a panel a few tenths of a mm from flat is no panel. Two bright
   lines of different rows taken for one stripe fit with residuals of
   millimetres.
4. **a gap is dark in the ambient light too** — where the skin beside the
   stripe is lit by at least ``min_ambient_dn`` (two of the vision's
   ``break_signal.MIN_AMBIENT_DN``: fainter light shows nothing), the break's middle, on
   the stripe's own rows, is at most ``max_floor_fraction`` (0.7) of that
   paint's brightness. A groove returns at most ~30 % of the paint's light
   (its floor 1-3 mm down, shadowed by the edges, often sealant-dark), and
   the optics' blur (sigma <= 1 px) leaks the panels' light into it: along
   the row the dark run is as long as the break itself, so its middle half
   stays under ~0.6 of the paint for any gap the vision reads (from
   ``min_gap_mm``), with stray laser light from a lit floor (shifted off the
   stripe's rows by the sheet's tilt: 4 px per mm of depth here) on top. A
   break where the paint shows as bright as beside it, or where another
   light still shines, is the end of a reflection or of the stripe, not a
   gap. A sealant floor a few tenths of a mm down is the exception: its
   laser light lands 1-3 rows off the panels' stripe row, on the very rows
   the test reads, brighter than the paint. Where the crossing stage found
   the break's light lying below the panels
   (:func:`~seamtrack.vision.break_light.lights_the_floor`), the groove's
   darkness is read beside the stripe instead (:func:`beside_darkness`:
   along the seam line, on the rows the paint is read on, the darker side):
   the hangar's light reaches the whole groove, the laser only its sheet.
   A speckle dropout or a reflection's end shows the paint there as bright as
   beside; a mark's light lies at the panels' height and gets no such
   reading. On a frame with no ambient light (a head that filters it out) the
   test cannot be made and is skipped: such a head also filters out the
   hangar's reflections.

A seam line is kept while it keeps a crossing; a line whose direction came
from the stripes alone (``theta_source == "stripes"``) and lost one of them
is refused whole, its direction and gaps having rested on the refused one.
The case is then re-read from what is left, as :func:`measure` reads it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from seamtrack.messages.measurement import Crossing, Measurement, SeamLine
from seamtrack.sensor.model import SensorHead
from seamtrack.vision import gate_kernels as kernels
from seamtrack.vision.case import case_of, case_order_key

__all__ = ["CrossingGate", "gate_crossing", "apply_gate"]


# Where the seam's direction is not known, the dark line beside the stripe is looked
# for along straight paths up to this steep in the image (du/dv, px per row): a
# line 6 deg off the stripes, the flattest the vision pairs (1 / tan 6 deg ~ 9.5).
_BESIDE_MAX_SLOPE = 10.0
_BESIDE_SLOPES = 81


@dataclass(frozen=True)
class CrossingGate:
    """Thresholds of the crossing gate (see the module's docstring for why each)."""

    z_min_mm: float = -2.5
    z_max_mm: float = 2.5
    max_fit_rms_px: float = 1.0
    max_floor_fraction: float = 0.7
    min_ambient_dn: float = 16.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.z_min_mm) and math.isfinite(self.z_max_mm) and self.z_max_mm > self.z_min_mm):
            raise ValueError("gate z_max_mm must exceed z_min_mm (both finite)")
        if not (self.max_fit_rms_px > 0 and 0 < self.max_floor_fraction < 1 and self.min_ambient_dn >= 0):
            raise ValueError("gate thresholds: max_fit_rms_px > 0, 0 < max_floor_fraction < 1, min_ambient_dn >= 0")


def _height_per_px(head: SensorHead, stripe: str, y_mm: float, z_mm: float) -> float:
    """mm of skin height per pixel of stripe displacement at a crossing (triangulation)."""
    las = head.laser(stripe)
    uv = head.project_base(head.stripe_on_plane(las, np.array([y_mm, y_mm]), np.array([z_mm - 0.5, z_mm + 0.5])))
    px = float(np.hypot(*(uv[1] - uv[0])))
    return 1.0 / px if px > 1e-9 else math.inf


def _bilinear_rows(image: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Image values at sub-pixel points (nearest row, linear along u; NaN outside)."""
    h, w = image.shape
    r = np.rint(v).astype(int)
    u0 = np.floor(u).astype(int)
    ok = (r >= 0) & (r < h) & (u0 >= 0) & (u0 < w - 1)
    out = np.full(u.shape, np.nan)
    if ok.any():
        f = u[ok] - u0[ok]
        flat = r[ok] * w + u0[ok]
        out[ok] = np.take(image, flat).astype(np.float64) * (1 - f) + np.take(image, flat + 1).astype(np.float64) * f
    return out


def break_darkness(image: np.ndarray, head: SensorHead, crossing: Crossing) -> tuple[float, float]:
    """(brightness of the break's middle on the stripe's rows, of the paint beside the
    stripe) in DN, for the ambient-light test; NaN where the image does not show them.

    The break runs along the stripe from ``y - w/2`` to ``y + w/2`` (its width
    along the stripe ``w``) at the crossing's height; its middle half is read
    on the stripe's centre row and the rows either side (the median of their
    mean: the whole run is dark in a gap). The paint is the median of the rows
    6-9 px either side of the stripe (clear of its light), over the break and
    40 px beyond each end.
    """
    las = head.laser(crossing.stripe)
    half = 0.5 * crossing.width_along_mm
    ys = crossing.y_mm + np.linspace(-0.5 * half, 0.5 * half, max(int(math.ceil(crossing.width_along_mm / 0.05)), 3))
    uv = head.project_base(head.stripe_on_plane(las, ys, crossing.z_mm))
    ends = head.project_base(
        head.stripe_on_plane(las, np.array([crossing.y_mm + half, crossing.y_mm - half]), crossing.z_mm)
    )
    d = ends[1] - ends[0]
    n = float(np.hypot(*d))
    along = d / n if n > 1e-9 else np.array([1.0, 0.0])
    t = np.arange(-40.0, n + 40.0, 1.0)
    line = ends[0] + t[:, None] * along
    floor, paint = kernels.break_darkness_levels(
        image, np.ascontiguousarray(uv[:, 0]), np.ascontiguousarray(uv[:, 1]), line[:, 0].copy(), line[:, 1].copy()
    )
    return float(floor), float(paint)


def beside_darkness(image: np.ndarray, head: SensorHead, crossing: Crossing, theta: float | None) -> float:
    """The seam's dark line in the ambient light beside the stripe (DN): the median
    brightness along the line through the crossing, on the rows 6-9 px either side
    of the stripe (where the paint is read, clear of the stripe's light), on the
    darker side. The line runs along ``theta`` (the seam line's direction, base
    frame); where that is not known, the darkest of the straight paths through the
    break within :data:`_BESIDE_MAX_SLOPE` of across the stripe. NaN where the image
    does not show it.

    The laser lights only its sheet: a lit groove floor a depth ``d`` down shines
    on rows shifted by the triangulation (about 3.5 rows per mm on the reference
    head), so a sealed floor 0.2-0.8 mm down shines on the stripe's own rows and
    one side of them, and a deep floor further off on the same side. The hangar's
    light reaches the whole groove, which runs on beyond the stripe: on the side
    the floor's laser light does not reach it is as dark as the groove is.
    """
    u0, v0 = float(crossing.pixel[0]), float(crossing.pixel[1])
    dv = np.array([6.0, 7.0, 8.0, 9.0])
    if theta is not None:
        p = np.array([crossing.x_mm, crossing.y_mm, crossing.z_mm])
        step = np.array([math.sin(theta), math.cos(theta), 0.0])
        uv = head.project_base(np.array([p, p + step]))
        d = uv[1] - uv[0]
        if not abs(float(d[1])) > 1e-6:
            return math.nan
        slopes = np.array([float(d[0] / d[1])])
    else:
        slopes = np.linspace(-_BESIDE_MAX_SLOPE, _BESIDE_MAX_SLOPE, _BESIDE_SLOPES)
    best = math.nan
    for sign in (-1.0, 1.0):
        rr = sign * dv
        vals = _bilinear_rows(image, u0 + slopes[:, None] * rr[None, :], np.broadcast_to(v0 + rr, (len(slopes), 4)))
        if not np.isfinite(vals).all():
            continue
        level = float(np.min(np.median(vals, axis=1)))
        best = level if not best <= level else best
    return best


def gate_crossing(
    crossing: Crossing,
    image: np.ndarray,
    head: SensorHead,
    gate: CrossingGate = CrossingGate(),
    *,
    theta: float | None = None,
    lit_floor: bool = False,
) -> str:
    """Why the gate refuses a crossing (an empty string: it passes). ``theta`` is the
    direction of the seam line it belongs to, where known; ``lit_floor`` says that
    the break's core holds light below the panels (a lit groove floor, as the
    crossing stage read it: :func:`~seamtrack.vision.break_light.lights_the_floor`).
    See the module docstring."""
    figures = [
        crossing.x_mm,
        crossing.y_mm,
        crossing.z_mm,
        crossing.flush_mm,
        crossing.width_along_mm,
        crossing.quality.fit_rms_mm,
    ]
    if crossing.gap_mm is not None:
        figures.append(crossing.gap_mm)
    if not all(math.isfinite(float(v)) for v in figures):
        return "non-finite figures"
    z, f = crossing.z_mm, crossing.flush_mm
    lo, hi = min(z, z - 0.5 * f, z + 0.5 * f), max(z, z - 0.5 * f, z + 0.5 * f)
    if lo < gate.z_min_mm or hi > gate.z_max_mm:
        return (
            f"outside the height window: panels at {z - 0.5 * f:.2f} and {z + 0.5 * f:.2f} mm "
            f"(window {gate.z_min_mm:g} to {gate.z_max_mm:g} mm)"
        )
    rms_max = gate.max_fit_rms_px * _height_per_px(head, crossing.stripe, crossing.y_mm, z)
    if crossing.quality.fit_rms_mm > rms_max:
        return f"panels not surfaces: fit RMS {crossing.quality.fit_rms_mm:.3f} mm > {rms_max:.3f} mm"
    floor, paint = break_darkness(image, head, crossing)
    if math.isfinite(paint) and paint >= gate.min_ambient_dn and math.isfinite(floor):
        if floor > gate.max_floor_fraction * paint and not (
            lit_floor and beside_darkness(image, head, crossing, theta) <= gate.max_floor_fraction * paint
        ):
            return (
                f"break not dark in the ambient light: {floor:.0f} DN against the paint's {paint:.0f} DN "
                f"(a gap is at most {gate.max_floor_fraction:.0%})"
            )
    return ""


def apply_gate(
    m: Measurement,
    image: np.ndarray,
    head: SensorHead,
    gate: CrossingGate = CrossingGate(),
    *,
    lit_floor: frozenset[tuple[float, float]] = frozenset(),
) -> Measurement:
    """The measurement with the crossings the gate refuses taken out (into ``refused``,
    with the reason), lines left without crossings dropped, the case, the lines' order
    and the corners re-read from what is left. ``lit_floor`` holds the image pixels
    (:attr:`Crossing.pixel`) of the crossings whose break holds a lit floor's light."""
    crossed: list[tuple[int, SeamLine]] = []
    ambient_only: list[tuple[int, SeamLine]] = []
    refused: list[tuple[Crossing, str]] = []
    for k, line in enumerate(m.seams):
        if not line.crossings:
            ambient_only.append((k, line))
            continue
        verdicts = [
            (c, gate_crossing(c, image, head, gate, theta=line.theta, lit_floor=c.pixel in lit_floor))
            for c in line.crossings
        ]
        bad = [(c, why) for c, why in verdicts if why]
        good = tuple(c for c, why in verdicts if not why)
        refused.extend(bad)
        if bad and good and line.theta_source == "stripes":
            refused.extend((c, "its seam line's direction rested on a refused crossing") for c in good)
        elif good:
            crossed.append((k, line if not bad else replace(line, crossings=good)))
    if not refused:
        return m
    case = case_of([line for _, line in crossed])
    if case != m.case:
        crossed.sort(key=lambda kl: case_order_key(kl[1], case))
    kept = crossed + ambient_only
    index = {k: i for i, (k, _) in enumerate(kept)}
    corners = tuple(
        replace(c, incoming=index[c.incoming], outgoing=index[c.outgoing])
        for c in m.corners
        if c.incoming in index and c.outgoing in index
    )
    reason = m.reason
    if case == "none" and m.case != "none":
        reason = f"no crossing passed the gate ({len(refused)} refused: {refused[0][1]})"
    return replace(
        m,
        case=case,
        seams=tuple(line for _, line in kept),
        corners=corners,
        reason=reason,
        refused=m.refused + tuple(refused),
    )
