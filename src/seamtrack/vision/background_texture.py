"""How much the ambient light's texture under a stripe moves its centres: a Type A
term of the flush read from the image itself (docs/uncertainty.md).

The stripe's background under its peak is not seen (the laser covers it): the
centre extractor (:mod:`seamtrack.vision.stripes`) takes it as the straight line
between the flanks a few rows either side. Painted skin under ambient light is
not that straight: the paint's grain and orange peel (fractions of a millimetre
to millimetres) curve the background within the stripe's window, and what the
line misses moves each column's centre. Under speckle the centre fit leans on
the line's flanks (its core's speckle weighs it down,
:mod:`seamtrack.vision.centre_fit`), where the background weighs most: the same
texture then moves the centres about four times as far as it moves a plain
centroid (0.11 px against 0.03 px under bright light on the simulator's paint).
The error belongs to the place, not the frame, and it runs along the stripe
with the paint's structure: the panels' fit of a flush (25 mm a side) takes
much of it up as level, slope and step, so its residuals do not show it, and
the fit's own uncertainty misses it (under bright ambient light on textured
paint by half).

The same texture lies beside the stripe. Rows :data:`_CLEAR` beyond the
stripe's flanks hold ambient light only; their departure from the straight
line between their own flanks, added to the stripe's window, moves the
centres as a background like it would under the stripe: the extractor's own
centre estimate run on the window with it, less the centres without, column by
column. The skin's texture is the same statistically under the stripe and
beside it, so the autocovariance of these moves along the stripe (white noise
taken off: the pixels' noise is in the fit's residuals already) is that of the
centres' error, and propagates to the step through the fit's own linear
weights (:func:`step_variance`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from seamtrack.vision import stripe_kernels as kernels
from seamtrack.vision.numeric import median

__all__ = ["background_autocovariance", "step_variance", "MAX_LAG"]

#: Lags (columns) of the autocovariance: the paint's orange peel (~2 mm, 14 px at
#: the reference head's 0.147 mm a pixel) is correlated over about this far; beyond
#: it the sum stops where the autocovariance first falls to nought.
MAX_LAG = 60
# The pseudo-window's centre lies 2 f1 + _CLEAR rows from the stripe's: its nearest
# flank row f1 + _CLEAR rows out, one row beyond the stripe's own outer flank
# (f1 >= 3 sigma + 2 rows out, where the stripe's light is gone).
_CLEAR = 2
# A pseudo-window column holding light that is not ambient (the other stripe, a
# glint) or an edge (a seam's dark line, a rivet's rim) moves the centre far more
# than the texture does: columns whose move lies beyond this many robust sigmas
# of the row's moves are left out.
_OUTLIER = 4.0
# A pseudo-window column whose background departs from its line by this fraction of
# the stripe's peak holds light other than the paint's texture (a few per cent of
# the ambient level, itself below the laser's): a stripe, a glint, a seam's edge.
_NOT_AMBIENT = 0.25


def background_autocovariance(
    image: np.ndarray,
    row0: np.ndarray,
    columns: np.ndarray,
    p: np.ndarray,
    c: np.ndarray,
    W: np.ndarray,
    valid: np.ndarray,
    half_w: int,
    f0: int,
    f1: int,
    albedo_correction: bool,
    centre_of: Callable[[np.ndarray, np.ndarray], np.ndarray],
) -> np.ndarray:
    """The autocovariance (px^2, lags 0..) along the stripe of the centres' error from
    the ambient background's curvature under the window, white noise taken off;
    empty where too few columns tell it.

    ``row0``/``columns``: the band's first rows and columns; ``p`` each column's
    integer peak (rows from ``row0``), ``c`` its centre (rows from ``p``) as
    ``centre_of(W, valid)`` gives it (the second argument: the columns to fit), ``W``
    the stripe's background-free window (rows ``-half_w - 1 .. half_w + 1``),
    ``valid`` the columns that hold the line; ``f0``/``f1`` the flank rows and
    ``albedo_correction`` the background's model the extractor used
    (:func:`seamtrack.vision.stripe_kernels.flanks`, ``window``): the pseudo-window's
    background is taken off exactly as the stripe's is.
    """
    H = image.shape[0]
    M = len(columns)
    shift = f1 + _CLEAR + f1  # the pseudo-window's centre: its flanks clear of the stripe's
    peak = W.max(axis=0)
    need = 0.5 * int(np.count_nonzero(valid))  # half the stripe's columns, at least
    at = np.full(M, f1, dtype=np.int64)  # the pseudo-window's centre row in its block
    for d in (-shift, shift):  # one side is enough (hundreds of columns); the other where it is not
        r = row0 + p + d
        ok = valid & (r - f1 >= 0) & (r + f1 <= H - 1)
        if np.count_nonzero(ok) < need:
            continue
        rr = np.clip(r, f1, H - 1 - f1)
        block = np.ascontiguousarray(image[rr[None, :] + np.arange(-f1, f1 + 1)[:, None], columns[None, :]], np.float32)
        fl, fr, slope = kernels.flanks(block, at, f0, f1, albedo_correction and M > 2)
        b = kernels.window(block, at, half_w, np.float32(0.5) * (fl + fr), slope, albedo_correction)
        # light that is no ambient texture (another stripe, a glint) is no sample of it
        ok &= np.abs(b).max(axis=0) < _NOT_AMBIENT * peak
        if np.count_nonzero(ok) < need:
            continue
        b = np.where(ok[None, :], b, np.float32(0.0))
        dc = np.where(ok, centre_of((W + b).astype(W.dtype), ok) - c, np.nan).astype(np.float64)
        fin = np.isfinite(dc)
        if np.count_nonzero(fin) <= 30:
            continue
        med = median(dc[fin])
        mad = 1.4826 * median(np.abs(dc[fin] - med))
        dc[fin & (np.abs(dc - med) > _OUTLIER * max(mad, 1e-6))] = np.nan
        return _autocovariance(dc - np.nanmean(dc), min(MAX_LAG, M - 1))
    return np.zeros(0)


def _autocovariance(field: np.ndarray, max_lag: int) -> np.ndarray:
    """Autocovariance of the NaN-gapped, zero-mean ``field``, lags 0..max_lag, cut where
    it first falls to nought, its lag-0 value without the white part (extrapolated
    from lags 1 and 2)."""
    if int(np.count_nonzero(np.isfinite(field))) < 60 or max_lag < 3:
        return np.zeros(0)
    gam = []
    for lag in range(max_lag + 1):
        a, b = (field, field) if lag == 0 else (field[lag:], field[:-lag])
        m = np.isfinite(a) & np.isfinite(b)
        n = int(np.count_nonzero(m))
        if n < 30:
            break
        v = float(a[m] @ b[m]) / n
        if lag > 0 and v <= 0:
            break
        gam.append(v)
    if len(gam) < 3:
        return np.zeros(0)
    out = np.array(gam)
    out[0] = min(out[0], max(2.0 * out[1] - out[2], out[1]))
    return out


def step_variance(weights: np.ndarray, index: np.ndarray, dz_dv: np.ndarray, acov_px2: np.ndarray) -> float:
    """The variance (mm^2) of a linear estimate ``sum_i weights_i z_i`` of the points at band
    columns ``index`` whose heights move ``dz_dv`` (mm a row) with their centres, under
    centre errors of autocovariance ``acov_px2`` along the stripe; NaN where unknown."""
    if len(acov_px2) == 0 or len(weights) == 0:
        return math.nan
    a = weights * np.where(np.isfinite(dz_dv), dz_dv, 0.0)
    lag = np.abs(index[:, None] - index[None, :])
    cov = np.where(lag < len(acov_px2), acov_px2[np.minimum(lag, len(acov_px2) - 1)], 0.0)
    return float(max(a @ cov @ a, 0.0))
