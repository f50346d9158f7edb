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

__all__ = ["darkest_path", "core_profiles", "panel_light_sums"]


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


@kernel
def _row_sum(x: np.ndarray) -> float:
    """``np.sum`` of a short contiguous float64 row (up to 128 values), in numpy's order:
    under eight summed from the first, else eight running sums over blocks of eight,
    combined pairwise, and the rest added after."""
    n = x.shape[0]
    if n < 8:
        s = 0.0
        for i in range(n):
            s += x[i]
        return s
    r = x[:8].copy()
    i = 8
    while i < n - n % 8:
        for k in range(8):
            r[k] += x[i + k]
        i += 8
    s = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while i < n:
        s += x[i]
        i += 1
    return float(s)


@kernel
def core_profiles(
    img: np.ndarray,
    uc: float,
    vc: float,
    slope: float,
    ambient: float,
    offsets: np.ndarray,
    r0: int,
    r: np.ndarray,
    half: int,
) -> tuple[bool, np.ndarray, np.ndarray]:
    """The light along the dark line (slope ``slope``, du/dv) through the break at each
    core offset along the stripe, on the rows ``r0 + r``, less the line's ``ambient``:
    (all samples inside the image, each offset's sum over the rows within ``half + 0.5``
    of ``vc``, the mean profile over the offsets)."""
    H, W = img.shape
    no = offsets.shape[0]
    nr = r.shape[0]
    prof = np.empty((no, nr), np.float64)
    for i in range(no):
        for k in range(nr):
            dv = r0 + r[k] - vc
            u = uc + offsets[i] + slope * dv
            row = np.rint(r0 + r[k] + 0.0 * offsets[i])
            if row < 0 or row >= H or u < 0 or u > W - 2:
                return False, np.empty(0, np.float64), np.empty(0, np.float64)
            u0 = math.floor(u)
            t = u - u0
            x = (1.0 - t) * np.float64(img[int(row), int(u0)]) + t * np.float64(img[int(row), int(u0) + 1])
            prof[i, k] = x - ambient
    core = np.empty(nr, np.bool_)
    n_core = 0
    for k in range(nr):
        core[k] = abs(r0 + r[k] - vc) <= half + 0.5
        if core[k]:
            n_core += 1
    sums = np.empty(no, np.float64)
    row = np.empty(n_core, np.float64)
    for i in range(no):
        m = 0
        for k in range(nr):
            if core[k]:
                row[m] = prof[i, k]
                m += 1
        sums[i] = _row_sum(row)
    mean = np.zeros(nr, np.float64)
    for i in range(no):
        for k in range(nr):
            mean[k] += prof[i, k]
    for k in range(nr):
        mean[k] = mean[k] / no
    return True, sums, mean


@kernel
def panel_light_sums(img: np.ndarray, u: np.ndarray, v: np.ndarray, background: np.ndarray, half: int) -> np.ndarray:
    """Per panel column with its rows ``v +- half`` inside the image: the light summed
    over those rows (nearest row, column ``u`` truncated) less the background's share."""
    H = img.shape[0]
    n = 0
    for i in range(v.shape[0]):
        if np.isfinite(v[i]) and v[i] - half >= 0 and v[i] + half < H:
            n += 1
    out = np.empty(n, np.float64)
    m = 0
    for i in range(v.shape[0]):
        if np.isfinite(v[i]) and v[i] - half >= 0 and v[i] + half < H:
            r0 = int(np.rint(v[i]))
            uu = int(u[i])
            if r0 + half >= H:  # numpy's index error, as the gather it replaces raised
                raise IndexError("panel light: a row below the image")
            s = 0.0
            for k in range(-half, half + 1):
                s += np.float64(img[r0 + k, uu])
            out[m] = s - (2 * half + 1) * background[i]
            m += 1
    return out
