"""Small numeric helpers the vision's stages share (pure functions over arrays)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["median"]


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
