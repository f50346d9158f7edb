"""The compiled kernels give what the numpy and scipy calls they replace give, bit for bit.

Each kernel claims the same arithmetic in the same order as a library call (a
sum's order, a filter's running sum, a median's choice of values); these
check that claim on seeded random data with ties, NaN and short inputs, where
an order or a tie-break would show. Exact equality is the tolerance: the
readings downstream are compared bit for bit (bench_vision_outputs).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.ndimage import median_filter, uniform_filter1d

from seamtrack.vision import break_light_kernels, crossing_kernels, stripe_kernels
from seamtrack.vision.numeric import median


def _partition_median(x: np.ndarray) -> float:
    """The median as numeric.median took it before its kernel: one partial sort."""
    n = len(x)
    k = n // 2
    part = np.partition(x, (k - 1, k) if n % 2 == 0 and n > 1 else k)
    return float(part[k]) if n % 2 else 0.5 * float(part[k - 1] + part[k])


@pytest.mark.parametrize("seed", range(4))
def test_median_is_the_partition_median(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(300):
        n = int(rng.integers(1, 80))
        x = (rng.normal(size=n) * 100).astype(rng.choice([np.float32, np.float64]))
        if rng.random() < 0.3:
            x = np.round(x / 10)  # ties
        if rng.random() < 0.2:
            x[rng.integers(n)] = np.nan
        a, b = median(x), _partition_median(x)
        assert a == b or (math.isnan(a) and math.isnan(b))


@pytest.mark.parametrize("seed", range(4))
def test_running_median_is_scipys_median_filter(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(100):
        n = int(rng.integers(41, 600))
        z = np.round(rng.normal(size=n) * 4) / 4 if rng.random() < 0.5 else rng.normal(size=n)
        assert np.array_equal(crossing_kernels.running_median(z, 41), median_filter(z, size=41, mode="nearest"))


@pytest.mark.parametrize("seed", range(4))
def test_running_mean_is_scipys_uniform_filter(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(200):
        n = int(rng.integers(1, 400))
        size = min(int(rng.integers(1, 30)), n)
        x = (rng.normal(size=n) * 10 ** rng.uniform(0, 4)).astype(np.float32)
        got = stripe_kernels._running_mean_nearest(x, size)
        assert np.array_equal(got, uniform_filter1d(x, size=size, mode="nearest"))


def test_row_sum_is_numpys_sum() -> None:
    # numpy sums a contiguous row pairwise: under 8 values from the first, up to 128 in
    # eight running sums; the kernel must pick the same order at every length
    rng = np.random.default_rng(0)
    for n in range(129):
        for _ in range(20):
            x = rng.normal(size=n) * 10 ** rng.uniform(-3, 3, n)
            assert break_light_kernels._row_sum(x) == float(np.sum(x))


def test_py_min_keeps_pythons_order_with_nan() -> None:
    for x, y in [(1.0, 2.0), (2.0, 1.0), (math.nan, 1.0), (1.0, math.nan), (math.nan, math.nan), (-0.0, 0.0)]:
        got, want = crossing_kernels._py_min(x, y), min(x, y)
        assert (math.isnan(got) and math.isnan(want)) or (
            got == want and math.copysign(1, got) == math.copysign(1, want)
        )
