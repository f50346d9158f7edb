"""Compiled kernels of the crossing search (:mod:`seamtrack.vision.crossings`).

:func:`dark_holes` screens every hole of a stripe at once with the tests that
turn most of them away before their edges are read: too long, still shining,
a panel too short on either side, no darker than a gap in the image summed
across the stripe. It repeats :func:`~seamtrack.vision.crossings._crossing_at`'s
and :func:`~seamtrack.vision.crossings._break_edges`' arithmetic up to there
(float64 sums of the summed rows from the first, medians as
:func:`~seamtrack.vision.numeric.median` takes them, Python's ``min`` and
``round``), so it keeps exactly the holes those tests keep; the holes it keeps
are then read by the Python code in full, which tests them again. Compiled and
cached as :mod:`seamtrack.vision.jit` says.
"""

from __future__ import annotations

import math

import numpy as np

from seamtrack.vision.jit import kernel

__all__ = ["dark_holes", "running_median"]


@kernel
def _median(x: np.ndarray) -> float:
    """:func:`seamtrack.vision.numeric.median` of a float64 array (NaN for an empty one)."""
    n = x.shape[0]
    if n == 0:
        return math.nan
    s = np.sort(x)
    k = n // 2
    if n % 2:
        return float(s[k])
    return float(0.5 * (s[k - 1] + s[k]))


@kernel
def _py_min(x: float, y: float) -> float:
    """Python's ``min(x, y)``: ``x`` unless ``y < x`` (NaN included)."""
    return y if y < x else x


@kernel
def _min_above(peak: np.ndarray, a0: int, a1: int, bound: float) -> bool:
    """``float(np.min(peak[a0:a1])) > bound`` (NaN propagates, as ``np.min``'s does)."""
    m = math.inf
    for i in range(a0, a1):
        x = peak[i]
        if np.isnan(x):
            return False
        if x < m:
            m = x
    return m > bound


@kernel
def _bridged(peak: np.ndarray, starts: np.ndarray, stops: np.ndarray, lo: int, hi: int, half: float, px: int) -> bool:
    a0, a1 = stops[lo], starts[hi]
    return a1 - a0 <= 2 or (a1 - a0 <= px and _min_above(peak, a0, a1, half))


@kernel
def _lit_rows(lit: np.ndarray, v: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """The rows ``v`` of the lit columns in ``lo:hi``."""
    n = 0
    for i in range(lo, hi):
        if lit[i]:
            n += 1
    out = np.empty(n, np.float64)
    n = 0
    for i in range(lo, hi):
        if lit[i]:
            out[n] = v[i]
            n += 1
    return out


@kernel
def _summed(
    image: np.ndarray, cols: np.ndarray, s0: int, s1: int, i0: int, i1: int, vl: float, vr: float, half_rows: int
) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`~seamtrack.vision.break_signal.BreakBlock.summed` of the block
    :func:`~seamtrack.vision.break_signal.break_block` makes (its ambient reach of 24
    columns only moves where its columns start)."""
    H = image.shape[0]
    rl, rr = int(np.rint(vl)), int(np.rint(vr))
    e0 = max(s0 - 24, 0)
    c0 = cols[e0]
    j0, j1 = s0 - e0, s1 - e0
    jm = min(max(int(math.floor(0.5 * (i0 + i1))) - e0 + 1, j0), j1)
    L = s1 - s0
    R = np.empty(L, np.float64)
    C = np.empty(L, np.float64)
    for jj in range(L):
        row = rl if j0 + jj < jm else rr
        col = c0 + j0 + jj
        s = 0.0
        for q in range(-half_rows, half_rows + 1):
            s += np.float64(image[min(max(row + q, 0), H - 1), col])
        R[jj] = s
        C[jj] = np.float64(image[min(max(row, 0), H - 1), col])
    return R, C


@kernel
def dark_holes(
    image: np.ndarray,
    cols: np.ndarray,
    lit: np.ndarray,
    peak: np.ndarray,
    v: np.ndarray,
    starts: np.ndarray,
    stops: np.ndarray,
    level: float,
    mm_per_px: float,
    max_break_mm: float,
    min_side: int,
    bridge_px: int,
    dark_fraction: float,
    half_rows: int,
) -> np.ndarray:
    """The holes (``k``: the hole after lit run ``starts[k]:stops[k]``) that pass the
    crossing search's tests before its edges are read. ``lit``, ``peak`` and ``v``
    are the stripe's lit panel columns, peak heights and centre rows; ``level`` its
    median peak. See the module's docstring."""
    N = cols.shape[0]
    nr = starts.shape[0]
    out = np.empty(max(nr - 1, 0), np.int64)
    n_out = 0
    half = 0.5 * level
    for k in range(nr - 1):
        i0 = stops[k] - 1
        i1 = starts[k + 1]
        if (i1 - i0 - 1) * mm_per_px > max_break_mm:
            continue
        if _min_above(peak, i0 + 1, i1, half):
            continue
        j = k
        while j > 0 and _bridged(peak, starts, stops, j - 1, j, half, bridge_px):
            j -= 1
        left_lo = starts[j]
        j = k + 1
        while j < nr - 1 and _bridged(peak, starts, stops, j, j + 1, half, bridge_px):
            j += 1
        right_hi = stops[j]
        if np.count_nonzero(lit[left_lo : i0 + 1]) < min_side or np.count_nonzero(lit[i1:right_hi]) < min_side:
            continue
        vl = _median(_lit_rows(lit, v, max(left_lo, i0 - 10), i0 + 1))
        vr = _median(_lit_rows(lit, v, i1, min(right_hi, i1 + 11)))
        s0 = max(i0 - 12, 0)
        s1 = min(i1 + 13, N)
        R, C = _summed(image, cols, s0, s1, i0, i1, vl, vr, half_rows)
        a, b = i0 - s0, i1 - s0
        L = R.shape[0]
        level_l = _median(R[max(a - 10, 0) : max(a - 1, 1)])
        level_r = _median(R[b + 2 : b + 12]) if b + 2 < L else R[L - 1]
        m = a
        for i in range(a + 1, b + 1):
            if R[i] < R[m]:
                m = i
        cmin = C[a]
        for i in range(a + 1, b + 1):
            if C[i] < cmin:
                cmin = C[i]
        floor = _py_min(cmin * (2 * half_rows + 1), R[m])
        lvl = _py_min(level_l, level_r)
        if not (lvl > 0 and floor < dark_fraction * lvl):
            continue
        if b - a >= 4:
            dark = 0
            for i in range(a + 1, b):
                if R[i] < dark_fraction * lvl:
                    dark += 1
            if dark < min(max(2.0, 0.25 * (b - a - 1)), 3.0):
                continue
        out[n_out] = k
        n_out += 1
    return out[:n_out]


@kernel
def running_median(z: np.ndarray, size: int) -> np.ndarray:
    """The median of each value's window of ``size`` (odd) values centred on it, the
    ends repeated beyond the array (``scipy.ndimage.median_filter(z, size,
    mode="nearest")``: each result one of the values, so the same ones), finite ``z``.
    The window is kept sorted as it slides: one value out, one in."""
    n = z.shape[0]
    h = size // 2
    win = np.empty(size, np.float64)
    for k in range(size):
        win[k] = z[min(max(k - h, 0), n - 1)]
    win.sort()
    out = np.empty(n, np.float64)
    for i in range(n):
        out[i] = win[h]
        if i + 1 == n:
            break
        gone = z[min(max(i - h, 0), n - 1)]
        new = z[min(i + 1 + h, n - 1)]
        # take ``gone`` out (its first place), then put ``new`` in its sorted place
        k = np.searchsorted(win, gone)
        while k < size - 1:
            win[k] = win[k + 1]
            k += 1
        k = size - 1
        while k > 0 and win[k - 1] > new:
            win[k] = win[k - 1]
            k -= 1
        win[k] = new
    return out
