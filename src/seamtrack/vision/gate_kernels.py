"""Compiled kernels of the crossing gate's darkness test (:mod:`seamtrack.vision.gate`).

Pure functions over the image and the projected sample points, in the float64
arithmetic and order of the numpy expressions they replace (a sample linear
along its nearest row; the mean over three rows summed from the first; medians
of the finite samples, the two middle ones of an even count halved), so the
gate's figures are the same bit for bit. Compiled and cached as
:mod:`seamtrack.vision.jit` says.
"""

from __future__ import annotations

import math

import numpy as np

from seamtrack.vision.jit import kernel

__all__ = ["break_darkness_levels"]


@kernel
def _bilinear_row(image: np.ndarray, u: float, v: float) -> float:
    """The image at (``u``, ``v``): the nearest row, linear along it; NaN outside."""
    h, w = image.shape
    if not (np.isfinite(u) and np.isfinite(v)):
        return math.nan
    r = int(np.rint(v))
    u0 = int(math.floor(u))
    if not (r >= 0 and r < h and u0 >= 0 and u0 < w - 1):
        return math.nan
    f = u - u0
    return np.float64(image[r, u0]) * (1 - f) + np.float64(image[r, u0 + 1]) * f


@kernel
def _finite_median(x: np.ndarray, n: int) -> float:
    """The median of the finite values among ``x[:n]`` (NaN where none is)."""
    vals = np.empty(n, np.float64)
    m = 0
    for i in range(n):
        if np.isfinite(x[i]):
            vals[m] = x[i]
            m += 1
    if m == 0:
        return math.nan
    s = np.sort(vals[:m])
    k = m // 2
    if m % 2:
        return float(s[k])
    return float(0.5 * (s[k - 1] + s[k]))


@kernel
def break_darkness_levels(
    image: np.ndarray, u_mid: np.ndarray, v_mid: np.ndarray, u_line: np.ndarray, v_line: np.ndarray
) -> tuple[float, float]:
    """(the break's middle, the paint beside the stripe), DN: the median over the points
    (``u_mid``, ``v_mid``) of the mean of the finite samples on the row and the rows
    either side; the median of the finite samples 6-9 rows either side of the points
    (``u_line``, ``v_line``). See :func:`seamtrack.vision.gate.break_darkness`."""
    n = u_mid.shape[0]
    mid = np.empty(n, np.float64)
    for k in range(n):
        s = 0.0
        c = 0
        for dv in (-1.0, 0.0, 1.0):
            x = _bilinear_row(image, u_mid[k], v_mid[k] + dv)
            if np.isfinite(x):
                s += x
                c += 1
        mid[k] = s / c if c else math.nan
    L = u_line.shape[0]
    flank = np.empty(8 * L, np.float64)
    i = 0
    for side in (-1.0, 1.0):
        for dv in (6.0, 7.0, 8.0, 9.0):
            for k in range(L):
                flank[i] = _bilinear_row(image, u_line[k], v_line[k] + side * dv)
                i += 1
    return _finite_median(mid, n), _finite_median(flank, 8 * L)
