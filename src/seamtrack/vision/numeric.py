"""Small numeric helpers the vision's stages share (pure functions over arrays)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["median", "integrated_autocorrelation"]


def median(x: np.ndarray) -> float:
    """Median of a 1-D array, NaN for an empty one.

    The vision takes medians of a few tens of values many times a frame
    (panel levels, robust sigmas, stripe rows), where ``np.median``'s own
    overhead is most of its cost: one partial sort around the middle does it.
    The two middle values of an even count are summed in the array's dtype,
    then halved.
    """
    n = len(x)
    if n == 0:
        return math.nan
    k = n // 2
    part = np.partition(x, (k - 1, k) if n % 2 == 0 and n > 1 else k)
    return float(part[k]) if n % 2 else 0.5 * float(part[k - 1] + part[k])


def integrated_autocorrelation(series: list[np.ndarray] | tuple[np.ndarray, ...], max_lag: int) -> float:
    """1 + 2 sum_k rho_k of zero-mean residual ``series`` (each in its own order; their
    lagged products pooled), summed up to ``max_lag`` while rho_k stays positive.

    How many times fewer independent values correlated residuals are worth: the
    variance of a mean (or of a least-squares coefficient) of n of them is
    sigma^2 tau / n rather than sigma^2 / n.
    """
    c0 = sum(float(r @ r) for r in series)
    tau = 1.0
    if not c0 > 0:
        return tau
    for lag in range(1, max_lag + 1):
        c = sum(float(r[lag:] @ r[:-lag]) for r in series if len(r) > lag)
        rho = c / c0
        if rho <= 0:
            break
        tau += 2.0 * rho
    return tau
