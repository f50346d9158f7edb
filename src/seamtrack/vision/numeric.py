"""Small numeric helpers the vision's stages share (pure functions over arrays)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Generic, TypeVar

import numpy as np

from seamtrack.vision.jit import kernel

__all__ = ["median", "integrated_autocorrelation", "Deferred"]

T = TypeVar("T")


class Deferred(Generic[T]):
    """A value worked out the first time it is asked for, then kept: per-frame work
    that only some frames need (what only a crossing uses, in a frame with none)."""

    __slots__ = ("_make", "_value")

    def __init__(self, make: Callable[[], T]) -> None:
        self._make: Callable[[], T] | None = make
        self._value: T | None = None

    def get(self) -> T:
        if self._make is not None:
            self._value = self._make()
            self._make = None  # what it closed over (the frame) is let go
        return self._value  # type: ignore[return-value]


def median(x: np.ndarray) -> float:
    """Median of a 1-D array, NaN for an empty one.

    The vision takes medians of a few tens of values many times a frame
    (panel levels, robust sigmas, stripe rows), where ``np.median``'s own
    overhead is most of its cost: one partial sort around the middle does it.
    The two middle values of an even count are summed in the array's dtype,
    then halved. Up to :data:`_SORTED_MAX` floats are sorted by a compiled kernel
    (the same values: the k-th of the sorted array is the partition's k-th, NaN
    last in both), a few times cheaper than the partition's call.
    """
    n = len(x)
    if n == 0:
        return math.nan
    if n <= _SORTED_MAX and x.ndim == 1 and (x.dtype == np.float64 or x.dtype == np.float32):
        return float(_sorted_median(np.ascontiguousarray(x)))
    k = n // 2
    part = np.partition(x, (k - 1, k) if n % 2 == 0 and n > 1 else k)
    return float(part[k]) if n % 2 else 0.5 * float(part[k - 1] + part[k])


# The longest array the median sorts in its kernel: a sort of n values costs n log n
# against the partition's n, and the partition's call overhead (a few microseconds)
# is what the kernel saves on the tens of values most medians here take.
_SORTED_MAX = 64


@kernel
def _sorted_median(x: np.ndarray) -> float:
    """The median of a non-empty 1-D float array by a sort (the two middle values of an
    even count summed in the array's dtype, then halved)."""
    s = np.sort(x)
    n = s.shape[0]
    k = n // 2
    if n % 2:
        return np.float64(s[k])
    return 0.5 * np.float64(s[k - 1] + s[k])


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
