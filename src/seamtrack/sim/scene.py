"""Pure functions of skin coordinates for the renderer: laser speckle and clutter.

Both are functions of where a point lies on the skin (world x, y, mm), never
redrawn per frame, so that what a real skin shows stays where it is as the
robot moves over it:

- :func:`speckle_field` — the laser's subjective speckle as a pixel integrates
  it (see the derivation in :mod:`seamtrack.sim.noise`): a random field of the
  skin coordinates with the grain's correlation length, which renews as the
  skin travels under the sensor (a new pattern every decorrelation length of
  travel, blended smoothly) and is frozen while it stands still;
- :func:`clutter_albedo` — marker-ink lines and scratches on the paint, drawn
  per 100 mm cell of the skin from the run's seed.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import ndtri

__all__ = ["speckle_field", "clutter_albedo", "CLUTTER_CELL_MM"]

_M1 = np.uint64(0x9E3779B97F4A7C15)
_M2 = np.uint64(0xBF58476D1CE4E5B9)
_M3 = np.uint64(0x94D049BB133111EB)


def _mix(h: np.ndarray) -> np.ndarray:
    """splitmix64 finaliser (uint64 -> well-mixed uint64)."""
    h = (h ^ (h >> np.uint64(30))) * _M2
    h = (h ^ (h >> np.uint64(27))) * _M3
    return h ^ (h >> np.uint64(31))


def _gauss_at(ix: np.ndarray, iy: np.ndarray, key: int) -> np.ndarray:
    """A unit normal value per integer lattice point (ix, iy), fixed by ``key``."""
    with np.errstate(over="ignore"):
        k = _mix(np.array([key & 0xFFFFFFFFFFFF], np.uint64) * _M3 + _M1)
        h = _mix(_mix(iy.astype(np.int64).view(np.uint64) ^ k) + ix.astype(np.int64).view(np.uint64) * _M1)
    u = ((h >> np.uint64(11)).astype(np.float64) + 0.5) * (1.0 / float(1 << 53))
    return ndtri(u).astype(np.float32)


def _value_noise(x: np.ndarray, y: np.ndarray, cell: float, key: int) -> np.ndarray:
    """Unit-variance Gaussian random field of (x, y): lattice values every ``cell``
    (mm) interpolated bilinearly and renormalised to unit variance everywhere."""
    fx = x / np.float32(cell)
    fy = y / np.float32(cell)
    ix = np.floor(fx)
    iy = np.floor(fy)
    tx = (fx - ix).astype(np.float32)
    ty = (fy - iy).astype(np.float32)
    ix = ix.astype(np.int64)
    iy = iy.astype(np.int64)
    w00, w10, w01, w11 = (1 - tx) * (1 - ty), tx * (1 - ty), (1 - tx) * ty, tx * ty
    g = (
        w00 * _gauss_at(ix, iy, key)
        + w10 * _gauss_at(ix + 1, iy, key)
        + w01 * _gauss_at(ix, iy + 1, key)
        + w11 * _gauss_at(ix + 1, iy + 1, key)
    )
    return g / np.sqrt(w00 * w00 + w10 * w10 + w01 * w01 + w11 * w11)


def speckle_field(
    x: np.ndarray,
    y: np.ndarray,
    *,
    grain_mm: float,
    contrast: float,
    travel_mm: float,
    decorrelation_mm: float,
    key: int,
) -> np.ndarray:
    """Multiplicative speckle (mean 1, std ``contrast``) at skin points (x, y).

    Parameters
    ----------
    x, y : ndarray
        World coordinates on the skin (mm), any shape.
    grain_mm : float
        The speckle grain on the skin: the field's correlation length.
    contrast : float
        std / mean of the intensity a pixel integrates.
    travel_mm : float
        How far the skin has moved under the sensor so far (mm): the pattern
        is the same for the same travel and renews over ``decorrelation_mm``.
    key : int
        Fixes the pattern (the run's seed and the laser).

    The intensity is log-normal (positive, skewed like partially developed
    speckle), ``exp(s g - s^2 / 2)`` with ``s^2 = ln(1 + C^2)``; ``g`` is
    ``cos(a) g_k + sin(a) g_(k+1)`` of the two patterns of the travel's epochs
    k = floor(travel / decorrelation), a = pi/2 times the fraction between
    them: unit variance at every travel, continuous in it.
    """
    if contrast <= 0:
        return np.ones(np.shape(x), np.float32)
    x = np.asarray(x, np.float32)
    y = np.asarray(y, np.float32)
    t = travel_mm / max(decorrelation_mm, 1e-6)
    k = math.floor(t)
    a = 0.5 * math.pi * (t - k)
    g = np.float32(math.cos(a)) * _value_noise(x, y, grain_mm, key * 1000003 + k)
    if a > 1e-6:
        g += np.float32(math.sin(a)) * _value_noise(x, y, grain_mm, key * 1000003 + k + 1)
    s = math.sqrt(math.log1p(contrast * contrast))
    return np.exp(np.float32(s) * g - np.float32(0.5 * s * s)).astype(np.float32)


CLUTTER_CELL_MM = 100.0


def _segments(cx: int, cy: int, seed: int, ink: float, scratches: float) -> list[tuple]:
    """The ink lines and scratches of one skin cell: (x0, y0, x1, y1, width_mm, albedo factor)."""
    rng = np.random.default_rng([seed & 0xFFFFFFFF, cx & 0xFFFFFFFF, cy & 0xFFFFFFFF, 0xC1A7])
    out = []
    for kind, rate in (("ink", ink), ("scratch", scratches)):
        for _ in range(int(rng.poisson(rate))):
            x0 = (cx + rng.random()) * CLUTTER_CELL_MM
            y0 = (cy + rng.random()) * CLUTTER_CELL_MM
            ang = rng.uniform(0, math.pi)
            if kind == "ink":  # a marker's line: 0.3-1 mm wide, dark, 5-40 mm long
                length, width, factor = rng.uniform(5, 40), rng.uniform(0.3, 1.0), rng.uniform(0.15, 0.45)
            else:  # a scratch: hairline, primer or bare metal showing
                length, width, factor = rng.uniform(3, 30), rng.uniform(0.04, 0.15), rng.uniform(0.5, 1.5)
            out.append((x0, y0, x0 + length * math.cos(ang), y0 + length * math.sin(ang), width, factor))
    return out


def clutter_albedo(
    x: np.ndarray,
    y: np.ndarray,
    near: tuple[float, float, float, float],
    *,
    seed: int,
    ink: float,
    scratches: float,
    footprint_mm: float,
) -> np.ndarray | None:
    """Albedo factor of the paint's clutter at skin points (x, y), or None where there is none.

    ``ink`` and ``scratches`` are mean counts per 100 x 100 mm cell; each line
    covers a pixel by its width over the pixel's footprint (lines narrower
    than a pixel darken it in proportion).
    """
    if ink <= 0 and scratches <= 0:
        return None
    c0x, c0y = math.floor((near[0] - 45) / CLUTTER_CELL_MM), math.floor((near[1] - 45) / CLUTTER_CELL_MM)
    c1x, c1y = math.floor((near[2] + 45) / CLUTTER_CELL_MM), math.floor((near[3] + 45) / CLUTTER_CELL_MM)
    segs = [
        s for cx in range(c0x, c1x + 1) for cy in range(c0y, c1y + 1) for s in _segments(cx, cy, seed, ink, scratches)
    ]
    segs = [
        s
        for s in segs
        if max(s[0], s[2]) > near[0] - 1
        and min(s[0], s[2]) < near[2] + 1
        and max(s[1], s[3]) > near[1] - 1
        and min(s[1], s[3]) < near[3] + 1
    ]
    if not segs:
        return None
    out = np.ones(np.shape(x), np.float32)
    fp = np.float32(max(footprint_mm, 1e-3))
    for x0, y0, x1, y1, w, f in segs:
        dx, dy = x1 - x0, y1 - y0
        L2 = dx * dx + dy * dy
        t = np.clip(
            ((x - np.float32(x0)) * np.float32(dx) + (y - np.float32(y0)) * np.float32(dy)) / np.float32(L2), 0.0, 1.0
        )
        d = np.hypot(x - (np.float32(x0) + t * np.float32(dx)), y - (np.float32(y0) + t * np.float32(dy)))
        # the fraction of the pixel the line covers
        cover = np.clip((np.float32(0.5 * w) + 0.5 * fp - d) / fp, 0.0, min(1.0, w / float(fp)))
        out *= 1.0 - cover * np.float32(1.0 - f)
    return out
