"""Compiled kernels of the dark-line trace (:mod:`seamtrack.vision.ambient_trace`).

Pure functions over arrays, one loop over the stations doing what the
whole-array numpy expressions they replace did, in the same arithmetic: the
samples are float32 and so is every figure numpy kept in float32 (its Python
constants cast to float32), the sub-pixel edges float64 where numpy promoted an
integer index plus a float32 fraction; a mean of three is summed from the first.
So the stations' centres and widths are the same bit for bit. Compiled and cached
as :mod:`seamtrack.vision.jit` says.
"""

from __future__ import annotations

import numpy as np

from seamtrack.vision.jit import kernel

__all__ = ["gap_across_profiles"]

_F0 = np.float32(0.0)
_F05 = np.float32(0.5)
_F1 = np.float32(1.0)
_F3 = np.float32(3.0)
_F4 = np.float32(4.0)


@kernel
def gap_across_profiles(
    P: np.ndarray, K: int, min_contrast: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per profile of ``P`` (S, 2K+1), float32, across the line: the dark run's centre
    (px from the middle) and width (px), float64; its darkness ``1 - floor / skin`` and
    edges' sharpness, float32; whether it shows a gap (finite samples, darker than
    ``min_contrast``, skin above 4 DN, both half-level edges found, wider than 0.8 px).
    See :func:`seamtrack.vision.ambient_trace._gap_across_profiles`."""
    S, n = P.shape
    centre = np.empty(S, np.float64)
    width = np.empty(S, np.float64)
    contrast = np.empty(S, np.float32)
    good = np.empty(S, np.bool_)
    edge_step = np.empty(S, np.float32)
    cmin = np.float32(min_contrast)
    p = np.empty(n, np.float32)
    for s in range(S):
        ok = True
        for i in range(n):
            x = P[s, i]
            if np.isfinite(x):
                p[i] = x
            else:
                p[i] = _F0
                ok = False
        lvl_l = ((_F0 + p[0]) + p[1]) + p[2]
        lvl_l = lvl_l / _F3
        lvl_r = ((_F0 + p[n - 3]) + p[n - 2]) + p[n - 1]
        lvl_r = lvl_r / _F3
        m = 3
        for i in range(4, n - 3):
            if p[i] < p[m]:
                m = i
        floor = p[m]
        lvl = min(lvl_l, lvl_r)
        c = _F1 - floor / lvl
        contrast[s] = c
        ok = ok and (c > cmin) and (lvl > _F4)
        tl = _F05 * (lvl_l + floor)
        tr = _F05 * (lvl_r + floor)
        jl = -1
        for i in range(m - 1, -1, -1):
            if p[i] >= tl:
                jl = i
                break
        jr = n
        for i in range(m + 1, n):
            if p[i] >= tr:
                jr = i
                break
        ok = ok and jl >= 0 and jr < n
        jl = min(max(jl, 0), n - 2)
        jr = min(max(jr, 1), n - 1)
        el = np.float64(jl) + np.float64((p[jl] - tl) / (p[jl] - p[jl + 1]))
        er = np.float64(jr) - np.float64((p[jr] - tr) / (p[jr] - p[jr - 1]))
        edge_step[s] = _F05 * ((p[jl] - p[jl + 1]) / (lvl_l - floor) + (p[jr] - p[jr - 1]) / (lvl_r - floor))
        w = er - el
        mid = 0.5 * (el + er) - K
        width[s] = w
        centre[s] = mid
        good[s] = ok and np.isfinite(mid) and w > 0.8
    return centre, width, contrast, good, edge_step
