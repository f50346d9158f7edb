"""Compiled kernels of the break-light reading (:mod:`seamtrack.vision.break_light`).

Pure functions over the image and numbers, in the same float64 arithmetic and
order as the numpy expressions they replace (a row's mean over a few samples is
summed from the first, as numpy sums fewer than eight; rows are rounded half to
even, as ``np.round``), so the readings are the same bit for bit. Compiled and
cached as :mod:`seamtrack.vision.jit` says.
"""

from __future__ import annotations

import math

import numpy as np

from seamtrack.vision.jit import kernel

__all__ = ["darkest_path"]


@kernel
def darkest_path(
    img: np.ndarray, uc: float, vc: float, slopes: np.ndarray, drs: np.ndarray
) -> tuple[bool, float, float]:
    """Of the straight paths ``u = uc + slope (v - vc)`` through (``uc``, ``vc``), the
    darkest on the rows ``vc +- drs`` (the mean of its samples, linear along the row on
    the nearest row), each side of ``vc`` tried, a side skipped where any of its samples
    lies outside the image: (found, its slope, its mean). Of equal means the first
    slope, and the side above (``vc - drs``) before the one below."""
    H, W = img.shape
    found = False
    best_slope = math.nan
    best_mean = math.nan
    n = drs.shape[0]
    for sign in (-1.0, 1.0):
        inside = True
        for k in range(slopes.shape[0]):
            for i in range(n):
                rr = sign * drs[i]
                u = uc + slopes[k] * rr
                row = np.rint(vc + rr + 0.0 * slopes[k])
                if row < 0 or row >= H or u < 0 or u > W - 2:
                    inside = False
        if not inside:
            continue
        side_k = -1
        side_mean = math.nan
        for k in range(slopes.shape[0]):
            s = 0.0
            for i in range(n):
                rr = sign * drs[i]
                u = uc + slopes[k] * rr
                row = int(np.rint(vc + rr + 0.0 * slopes[k]))
                u0 = math.floor(u)
                t = u - u0
                s += (1.0 - t) * np.float64(img[row, int(u0)]) + t * np.float64(img[row, int(u0) + 1])
            mean = s / n
            if side_k < 0 or mean < side_mean:
                side_k = k
                side_mean = mean
        if not found or side_mean < best_mean:
            found = True
            best_slope = slopes[side_k]
            best_mean = side_mean
    return found, best_slope, best_mean
