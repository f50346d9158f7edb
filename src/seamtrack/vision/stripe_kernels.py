"""Compiled per-column kernels of the stripe centres (:mod:`seamtrack.vision.stripes`).

Each is a pure function over arrays, a loop over a band's columns doing what
:mod:`~seamtrack.vision.stripes` describes, in the same float32 arithmetic and
the same order as the whole-band numpy expressions it replaces: sums over a
column's rows are taken row by row from the first (as numpy reduces the rows of
a C-ordered array), every constant is float32 where numpy would cast a Python
scalar to the array's float32, and there is no fused multiply-add (numba's
default). So the centres are the ones the numpy expressions gave, bit for bit.
The exponential of the Gaussian weights is left to numpy (``np.exp`` on float32
has its own SIMD rounding, which a compiled ``exp`` does not reproduce).

Compiled and cached as :mod:`seamtrack.vision.jit` says.
"""

from __future__ import annotations

import numpy as np

from seamtrack.vision.jit import kernel

__all__ = [
    "band_pixels",
    "peak_rows",
    "flanks",
    "averaged_half_widths",
    "window",
    "first_centroid",
    "gauss_arg",
    "centroid_step",
    "rms_width",
]

_F0 = np.float32(0.0)
_F05 = np.float32(0.5)
_F1 = np.float32(1.0)
_F2 = np.float32(2.0)
_F025 = np.float32(0.25)


@kernel
def band_pixels(image: np.ndarray, row0: np.ndarray, columns: np.ndarray, rows: int) -> np.ndarray:
    """The band's pixels as float32, shape (rows, M): ``image[row0[j] + k, columns[j]]``."""
    M = columns.shape[0]
    out = np.empty((rows, M), np.float32)
    for j in range(M):
        c = columns[j]
        r0 = row0[j]
        for k in range(rows):
            out[k, j] = np.float32(image[r0 + k, c])
    return out


@kernel
def peak_rows(B: np.ndarray, edge: int) -> np.ndarray:
    """Per column the row of the largest 1-2-1 sum ``B[r-1] + 2 B[r] + B[r+1]`` over rows
    ``edge .. n-edge-1`` (the first of equal ones)."""
    n, M = B.shape
    out = np.empty(M, np.int64)
    for j in range(M):
        best = -np.inf
        arg = edge
        for r in range(edge, n - edge):
            s = (B[r - 1, j] + _F2 * B[r, j]) + B[r + 1, j]
            if s > best:
                best = s
                arg = r
        out[j] = arg
    return out


@kernel
def flanks(B: np.ndarray, p: np.ndarray, f0: int, f1: int, smooth: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The left and right flanks (the mean of rows ``p - f0``, ``p - f1`` and of
    ``p + f0``, ``p + f1``, clipped to the band) and their slope per row; with
    ``smooth`` the slope is the mean of three columns (the ends repeated), as
    ``np.convolve`` of the edge-padded slopes with three thirds sums them."""
    n, M = B.shape
    fl = np.empty(M, np.float32)
    fr = np.empty(M, np.float32)
    slope = np.empty(M, np.float32)
    span = np.float32(2.0 * (f0 + 0.5))
    for j in range(M):
        q = p[j]
        a = _F05 * (B[max(q - f0, 0), j] + B[max(q - f1, 0), j])
        b = _F05 * (B[min(q + f0, n - 1), j] + B[min(q + f1, n - 1), j])
        fl[j] = a
        fr[j] = b
        slope[j] = (b - a) / span
    if not smooth:
        return fl, fr, slope
    third = np.float32(1.0 / 3.0)
    out = np.empty(M, np.float32)
    for j in range(M):
        left = slope[max(j - 1, 0)]
        right = slope[min(j + 1, M - 1)]
        out[j] = (left * third + slope[j] * third) + right * third
    return fl, fr, out


@kernel
def window(
    B: np.ndarray, p: np.ndarray, half_w: int, bg_mid: np.ndarray, bg_slope: np.ndarray, albedo: bool
) -> np.ndarray:
    """The background-free window of rows ``p - half_w - 1 .. p + half_w + 1`` (clipped
    to the band) of each column, shape (2 half_w + 3, M), divided by the relative
    background where ``albedo``."""
    n, M = B.shape
    no = 2 * half_w + 3
    W = np.empty((no, M), np.float32)
    for j in range(M):
        for i in range(no):
            o = i - half_w - 1
            r = min(max(p[j] + o, 0), n - 1)
            bg = bg_mid[j] + bg_slope[j] * np.float32(o)
            w = B[r, j] - bg
            if albedo:
                w = w * (bg_mid[j] / max(bg, _F025 * bg_mid[j] + _F1))
            W[i, j] = w
    return W


@kernel
def _clip_nan_to_zero(x: np.float32, bound: np.float32) -> np.float32:
    if np.isnan(x):
        return _F0
    return min(max(x, -bound), bound)


@kernel
def first_centroid(W: np.ndarray, o: np.ndarray) -> np.ndarray:
    """The centroid (rows from the peak) of each column's inner window ``W[1:-1]``, NaN
    to nought and clipped to +-0.9."""
    no, M = W.shape
    c = np.empty(M, np.float32)
    bound = np.float32(0.9)
    for j in range(M):
        s0 = _F0
        s1 = _F0
        for i in range(1, no - 1):
            s0 += W[i, j]
        for i in range(1, no - 1):
            s1 += W[i, j] * o[i]
        c[j] = _clip_nan_to_zero(s1 / s0, bound)
    return c


@kernel
def gauss_arg(o: np.ndarray, c: np.ndarray, inv2s2: np.float32) -> np.ndarray:
    """``-inv2s2 * (o - c)**2``, shape (len(o), M): the exponent of the Gaussian weights."""
    no = o.shape[0]
    M = c.shape[0]
    A = np.empty((no, M), np.float32)
    neg = -inv2s2
    for i in range(no):
        for j in range(M):
            d = o[i] - c[j]
            A[i, j] = neg * (d * d)
    return A


@kernel
def centroid_step(W: np.ndarray, g: np.ndarray, o: np.ndarray, c: np.ndarray) -> np.ndarray:
    """One step of the Gaussian-weighted centroid: ``c + 2 (mu - c)`` with ``mu`` the
    centroid of ``W g``, NaN to nought and clipped to +-1.5."""
    no, M = W.shape
    out = np.empty(M, np.float32)
    bound = np.float32(1.5)
    for j in range(M):
        sw = _F0
        sm = _F0
        for i in range(no):
            sw += W[i, j] * g[i, j]
        for i in range(no):
            sm += (W[i, j] * g[i, j]) * o[i]
        mu = sm / sw
        out[j] = _clip_nan_to_zero(c[j] + _F2 * (mu - c[j]), bound)
    return out


@kernel
def rms_width(W: np.ndarray, o: np.ndarray, c: np.ndarray, half_w: int) -> tuple[np.ndarray, np.ndarray]:
    """The window's RMS width around the centre ``c`` (rows within +-(half_w + 0.5) of
    it, the end rows weighted by the part inside) and its sum, per column."""
    no, M = W.shape
    width = np.empty(M, np.float32)
    s1 = np.empty(M, np.float32)
    for j in range(M):
        lo = (c[j] - np.float32(half_w)) - _F05
        hi = (c[j] + np.float32(half_w)) + _F05
        s = _F0
        for i in range(no):
            wt = min(max(min((o[i] + _F05) - lo, hi - (o[i] - _F05)), _F0), _F1)
            s += W[i, j] * wt
        v = _F0
        for i in range(no):
            wt = min(max(min((o[i] + _F05) - lo, hi - (o[i] - _F05)), _F0), _F1)
            d = o[i] - c[j]
            v += (W[i, j] * wt) * (d * d)
        var = v / s
        s1[j] = s
        width[j] = np.sqrt(var if not var < _F0 else _F0)  # NaN stays NaN, as np.maximum keeps it
    return width, s1


@kernel
def _running_mean_nearest(x: np.ndarray, size: int) -> np.ndarray:
    """``scipy.ndimage.uniform_filter1d(x, size, mode="nearest")`` of a float32 row, in
    its arithmetic: the row in float64, the ends repeated, one running sum (the first
    window summed from the first, then each step adding the new value less the old),
    over ``size``, back to float32."""
    K = x.shape[0]
    s1 = size // 2
    s2 = size - s1 - 1
    ext = np.empty(K + s1 + s2, np.float64)
    for i in range(K + s1 + s2):
        ext[i] = np.float64(x[min(max(i - s1, 0), K - 1)])
    out = np.empty(K, np.float32)
    tmp = 0.0
    for i in range(size):
        tmp += ext[i]
    out[0] = np.float32(tmp / size)
    for i in range(1, K):
        tmp += ext[i + size - 1] - ext[i - 1]
        out[i] = np.float32(tmp / size)
    return out


@kernel
def averaged_half_widths(B: np.ndarray, reach: int, min_peak: float, columns: int) -> tuple[int, np.ndarray]:
    """The half-maximum widths (px) of the stripe's profile averaged along it, as
    :func:`seamtrack.vision.stripes._sigma_of` reads them on the band's pixels ``B``
    (rows, columns), float32: (the columns with a clear peak, each one's width, NaN
    where unread). ``columns``: how many (at most) each average takes."""
    n, M = B.shape
    p = peak_rows(B, reach)
    bg = np.empty(M, np.float32)
    ok = np.empty(M, np.bool_)
    floor = np.float32(min_peak)
    K = 0
    for j in range(M):
        b = min(B[p[j] - reach, j], B[min(p[j] + reach, n - 1), j])
        bg[j] = b
        ok[j] = (B[p[j], j] - b) > floor
        if ok[j]:
            K += 1
    if K < 10:
        return K, np.empty(0, np.float32)
    no = 2 * reach - 1
    R = np.empty((no, K), np.float32)
    k = 0
    for j in range(M):
        if not ok[j]:
            continue
        # the column laid at its own centroid's row (the centroid of its light, clipped at 0)
        num = 0.0
        den = _F0
        for i in range(no):
            o = i - (reach - 1)
            x = B[min(max(p[j] + o, 0), n - 1), j] - bg[j]
            x = max(x, _F0)
            num += np.float64(x) * np.float64(o)
        for i in range(no):
            o = i - (reach - 1)
            x = B[min(max(p[j] + o, 0), n - 1), j] - bg[j]
            den += max(x, _F0)
        shift = num / np.float64(den)
        if np.isnan(shift):
            shift = np.float64(0.0)
        at = p[j] + int(np.rint(shift))
        for i in range(no):
            o = i - (reach - 1)
            R[i, k] = B[min(max(at + o, 0), n - 1), j] - bg[j]
        k += 1
    size = min(columns, K)
    for i in range(no):
        R[i, :] = _running_mean_nearest(R[i, :].copy(), size)
    fwhm = np.empty(K, np.float32)
    for k in range(K):
        centre = 0
        for i in range(1, no):
            if R[i, k] > R[centre, k]:
                centre = i
        top = R[centre, k]
        half = _F05 * top
        acc = _F0
        for sign in (1, -1):  # from the peak outwards, each way
            d = 0
            found = False
            for step in range(1, no):
                i = centre + sign * step
                v = R[i, k] if 0 <= i < no else np.float32(-np.inf)
                if v < half:
                    d = step - 1
                    found = True
                    break
            i = centre + sign * (d + 1)
            cur = R[i, k] if 0 <= i < no else np.float32(-np.inf)
            if d > 0:
                i = centre + sign * d
                prev = R[i, k] if 0 <= i < no else np.float32(-np.inf)
            else:
                prev = top
            if found and np.isfinite(cur):
                edge = np.float64(d) + np.float64((prev - half) / (prev - cur))
            else:
                edge = np.float64(np.nan)
            acc = np.float32(np.float64(acc) + edge)
        fwhm[k] = acc
    return K, fwhm
