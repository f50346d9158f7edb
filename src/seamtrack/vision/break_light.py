"""What light a break in a stripe still holds: a groove, or a mark on the paint.

A seam is a groove. Where the laser sheet crosses it the light falls into the
opening: onto the floor and the walls, a depth below the panels, which the
triangulation puts rows away from the panels' stripe row (on the reference
head about 3.5 rows per mm of depth). At the panels' own height nothing is
left in the break's core, only the optics' blur of its two edges.

A marker-ink line, a scuffed scratch or a stain is a reflectance change with
no depth. The paint there returns a fraction of the light, laser and ambient
alike, and the stripe goes on through the mark at the panels' height, dimmed
by that fraction. A summed-light test cannot tell the two apart: a dark mark
takes more light than a narrow gap's blurred floor leaves.

:func:`break_light` reads the break's core columns. These lie more than the
edges' blur from both half-level edges. In each one it measures the laser's
light around the panels' stripe row, interpolated across the break, less the
dark line's own ambient level. That level is read along the line, off the
stripe (:func:`_line_ambient`): the mark darkens the ambient light as much
as the laser's. The result is the light as a fraction of the panels' and the
depth below the panels' line at which it lies (its centroid).
:func:`is_reflectance_dip` calls the break a mark when light of a clear
fraction lies at the panels' height. A groove's core holds light only below
the panels (a sealant floor a few tenths of a mm down, the walls), or none
at all.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from seamtrack.sensor.model import SensorHead
from seamtrack.vision import break_light_kernels as kernels
from seamtrack.vision.numeric import median

__all__ = [
    "BreakLight",
    "break_light",
    "is_reflectance_dip",
    "holds_the_stripe",
    "lights_the_floor",
    "DIP_FRACTION",
    "DIP_DEPTH_MM",
    "FLOOR_DEPTH_MM",
    "SURE_CORE",
]

# Light this fraction of the panels' (or more) at the panels' height in the
# core is a mark's. A groove's core returns there only noise and the tails
# of its edges' blur beyond the margin (a Gaussian's beyond 2.5 sigma: under
# 1 %). Paint under a marker or a scuff keeps 15-50 % of its return. A black
# marker that keeps under a tenth cannot be told from a groove this way.
DIP_FRACTION = 0.1
# ... and lying no deeper than this (mm) below the panels' line: a sealant
# floor, the shallowest groove floor, lies 0.2 mm or more down. Half of that
# is still several standard errors of the light's centroid over a few
# columns (the speckle moves a stripe centre by a few tenths of a pixel, and
# a pixel of row is about 0.3 mm of height on the reference head).
DIP_DEPTH_MM = 0.1
# Light this deep (mm) or more below the panels' line is a lit groove floor's, read as
# a groove's evidence where the break's darkness alone cannot tell (a sealant floor
# shines on the stripe's own rows): the shallowest sealant floor's depth, twice the
# mark test's bound. A mark's light lies at the panels' height, but its centroid
# scatters by about 0.1 mm under contrasty speckle over one or a few core columns
# (and a skewed stripe profile biases it by some hundredths), so a mark reads at
# most about this deep only rarely; floors shallower than ~0.25 mm are then told
# by their darkness or their ambient line alone.
FLOOR_DEPTH_MM = 0.2
# A break read over this many core columns (or more) is judged alone: the light's
# centroid is then averaged over as many looks. Over fewer (a mark or a gap
# under ~0.9 mm along the stripe) one column's centroid scatters by about
# 0.1 mm of height under contrasty speckle, the depth the test must resolve,
# and the crossings of one line are judged together (:func:`holds_the_stripe`).
SURE_CORE = 3
# The core starts this far (px) inside each half-level edge: the edges' blur
# along the stripe is the optics' (a lens that resolves a 0.3 mm stripe at
# ~0.13 mm/px: sigma under 1 px, pixel included), and 2 sigma past a blurred
# step's half level its tail holds under 2.5 % of the panels' light (a
# groove's core at the panels' height: under 5 % from both edges). A break
# narrower than twice this has no core and is not judged.
_MARGIN_PX = 2.0
# The dark line's own ambient level is read along it, off the stripe: rows
# from this many stripe sigmas away (the stripe's light there is gone), over
# a few rows, on the darker side.
_OFF_STRIPE_SIGMAS = 3.5
_OFF_ROWS = 5


@dataclass(frozen=True)
class BreakLight:
    """The light in a break's core, at and around the panels' stripe row.

    Attributes
    ----------
    fraction : float
        The laser's light near the panels' row in the core, as a fraction of
        the panels' beside the break (median over the core columns; NaN where
        there is no core).
    depth_mm : float
        How far below the panels' line that light's centroid lies (mm,
        positive down; NaN where there is none to place).
    n_core : int
        Core columns read.
    """

    fraction: float
    depth_mm: float
    n_core: int


def is_reflectance_dip(light: BreakLight) -> bool:
    """Whether a break is a mark on the paint: light of :data:`DIP_FRACTION` or more in
    its core, lying at the panels' height (less than :data:`DIP_DEPTH_MM` below)."""
    return (
        light.n_core > 0
        and light.fraction >= DIP_FRACTION
        and math.isfinite(light.depth_mm)
        and light.depth_mm < DIP_DEPTH_MM
    )


def lights_the_floor(light: BreakLight) -> bool:
    """Whether the light a break's core holds lies below the panels, at least
    :data:`FLOOR_DEPTH_MM` down: a groove's floor or walls lit by the sheet (a sealant
    floor a few tenths of a mm down shines on the stripe's own rows), not the stripe
    going on through a mark at the panels' height."""
    return light.n_core > 0 and math.isfinite(light.depth_mm) and light.depth_mm >= FLOOR_DEPTH_MM


def holds_the_stripe(lights: Sequence[BreakLight | None]) -> bool:
    """Whether the breaks of one line (its crossings on the stripes) are a mark: each
    holds light of :data:`DIP_FRACTION` or more in its core, and their depths, one
    look per stripe, average less than :data:`DIP_DEPTH_MM`. A groove's crossing
    with no light at the panels' height (or none read) makes the line a groove."""
    if not lights or any(b is None or not (b.n_core > 0 and b.fraction >= DIP_FRACTION) for b in lights):
        return False
    depths = [b.depth_mm for b in lights if b is not None and math.isfinite(b.depth_mm)]
    return len(depths) == len(lights) and sum(depths) / len(depths) < DIP_DEPTH_MM


def break_light(
    image: np.ndarray,
    head: SensorHead,
    laser: str,
    edges_u: tuple[float, float],
    edges_v: tuple[float, float],
    panel_u: np.ndarray,
    panel_v: np.ndarray,
    panel_background: np.ndarray,
    *,
    stripe_sigma_px: float,
) -> BreakLight:
    """The light a break's core holds, read along the dark line that makes the break.

    Parameters
    ----------
    image : ndarray, shape (H, W)
    head : SensorHead
        The calibrated head (rows to heights on ``laser``'s sheet).
    laser : str
    edges_u : (float, float)
        The break's half-level edges, image columns (left < right).
    edges_v : (float, float)
        The panels' stripe row at each edge.
    panel_u, panel_v, panel_background : ndarray, shape (N,)
        The panels' stripe centres beside the break (columns, rows) and the
        ambient level under each (DN).
    stripe_sigma_px : float
        The stripe's width across itself (Gaussian sigma, px).
    """
    ul, ur = edges_u
    vl, vr = edges_v
    sig = max(float(stripe_sigma_px), 0.7) if math.isfinite(stripe_sigma_px) else 1.0
    half_core = 0.5 * (ur - ul) - _MARGIN_PX
    if not half_core >= 0.0:
        return BreakLight(math.nan, math.nan, 0)
    offsets = np.arange(-math.floor(half_core), math.floor(half_core) + 1, dtype=np.float64)
    uc, vc = 0.5 * (ul + ur), 0.5 * (vl + vr)
    half = max(1, round(sig))  # rows summed for the light: the stripe's core
    reach = max(half + 2, math.ceil(3.0 * sig))  # rows the centroid looks over: deeper light too
    line = _dark_line(image, uc, vc, sig, max(3.0, 0.5 * (ur - ul)))
    panel = _panel_light(image, panel_u, panel_v, panel_background, half)
    if line is None or not panel > 0:
        return BreakLight(math.nan, math.nan, 0)
    slope, ambient = line
    r0 = round(vc)
    r = np.arange(-reach, reach + 1, dtype=np.float64)  # image rows r0 + r
    # the light along the line, one profile per core offset along the stripe, less the
    # line's ambient: each one's sum over the stripe's core rows, and their mean profile
    inside, core_sums, mean_profile = kernels.core_profiles(
        image, float(uc), float(vc), float(slope), float(ambient), offsets, int(r0), r, int(half)
    )
    if not inside:
        return BreakLight(math.nan, math.nan, 0)
    fraction = median(core_sums) / panel
    c = _centre(mean_profile, r0 + r - vc, sig)
    if c is None:
        return BreakLight(float(fraction), math.nan, len(offsets))
    dv = c
    pts = head.pixel_to_plane(np.array([[uc, vc], [uc + slope * dv, vc + dv]]), laser)
    depth = float(pts[0, 2] - pts[1, 2])
    return BreakLight(float(fraction), depth if math.isfinite(depth) else math.nan, len(offsets))


def _centre(p: np.ndarray, r: np.ndarray, sig: float) -> float | None:
    """Where the light ``p`` over rows ``r`` peaks: a centroid weighted by a Gaussian of
    the stripe's width, iterated from the panels' row (the mark's stripe lies there; a
    groove's deeper light pulls it down)."""
    c = 0.0
    for _ in range(4):
        w = np.maximum(p, 0.0) * np.exp(-0.5 * ((r - c) / (1.5 * sig)) ** 2)
        if not w.sum() > 0:
            return None
        c = float(w @ r) / float(w.sum())
    return c


def _dark_line(img: np.ndarray, uc: float, vc: float, sig: float, max_slope: float) -> tuple[float, float] | None:
    """The dark line through the break at (uc, vc): its slope in the image (du/dv, px
    per row) and its own ambient level, read off the stripe (rows from
    :data:`_OFF_STRIPE_SIGMAS` stripe sigmas away, where its light is gone). Of the
    straight paths through the break the darkest is the line's (a mark or a groove is
    darker than the paint beside it); each side of the stripe is tried, and the
    darker kept (a mark may end just past the stripe)."""
    d0 = math.ceil(_OFF_STRIPE_SIGMAS * sig)
    drs = np.arange(d0, d0 + _OFF_ROWS, dtype=np.float64)
    slopes = np.linspace(-max_slope, max_slope, 2 * math.ceil(4 * max_slope) + 1)
    found, slope, mean = kernels.darkest_path(img, float(uc), float(vc), slopes, drs)
    return (float(slope), float(mean)) if found else None


def _panel_light(img: np.ndarray, u: np.ndarray, v: np.ndarray, background: np.ndarray, half: int) -> float:
    """The panels' laser light summed over the rows the core's is (median over columns)."""
    s = kernels.panel_light_sums(
        img, np.asarray(u, np.float64), np.asarray(v, np.float64), np.asarray(background, np.float64), int(half)
    )
    return median(s) if len(s) else math.nan
