"""Combining a budget and its coverage factor: checked against sampling the distribution itself."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seamtrack.uncertainty import Component, combine, coverage_factor, fused_uncertainty


def test_a_normal_budget_has_the_normal_factor():
    assert coverage_factor(1.0, 0.0) == pytest.approx(1.95996, abs=1e-4)


def test_a_uniform_budget_covers_95_percent_of_its_width():
    # 95 % of U(-a, a) lies within 0.95 a = 0.95 sqrt(3) u
    assert coverage_factor(0.0, 1.0) == pytest.approx(0.95 * math.sqrt(3.0), abs=2e-3)


@pytest.mark.parametrize("un, uu", [(1.0, 0.5), (0.6, 1.0), (1.0, 1.0)])
def test_the_factor_covers_95_percent_of_a_normal_plus_uniform(un, uu):
    rng = np.random.default_rng(7)
    n = 400_000
    x = rng.normal(0, un, n) + rng.uniform(-math.sqrt(3) * uu, math.sqrt(3) * uu, n)
    k = coverage_factor(un, uu)
    # the binomial's sigma at 400k samples is 0.00034: 0.002 is six of them
    assert np.mean(np.abs(x) <= k * math.hypot(un, uu)) == pytest.approx(0.95, abs=0.002)


def test_few_degrees_of_freedom_widen_the_factor_as_students_t():
    assert coverage_factor(1.0, 0.0, dof=5) == pytest.approx(2.5706, abs=1e-3)


def test_combined_uncertainty_is_the_root_sum_of_squares_with_welch_satterthwaite_dof():
    r = combine([Component("a", "A", 0.03, "normal", 10), Component("b", "B", 0.04)])
    assert r.u_mm == pytest.approx(0.05)
    assert r.dof == pytest.approx(0.05**4 / (0.03**4 / 10))
    assert r.U_mm == pytest.approx(r.k * r.u_mm)


def test_the_systematic_part_does_not_average_down_in_a_fused_reading():
    one = combine([Component("fit", "A", 0.03, "normal", 1e6), Component("calibration", "B", 0.02)])
    fused = fused_uncertainty([one] * 4, 0.0, 4)
    assert fused is not None
    assert fused.u_mm == pytest.approx(math.sqrt(0.03**2 / 4 + 0.02**2), rel=1e-6)


def test_the_dark_lines_part_of_a_gap_does_not_average_down_in_a_fused_reading():
    # frames of one stretch read the same 12 mm of the ambient image's dark line: its error
    # is common to them, the stripe's own edges' is not
    from seamtrack.uncertainty.readings import DARK_LINE

    line = combine([Component(DARK_LINE, "A", 0.004, "normal"), Component("calibration", "B", 0.001)])
    fused = fused_uncertainty([line] * 4, 0.0, 4)
    assert fused is not None and fused.part("A") == pytest.approx(0.004, rel=1e-6)
    edges = combine([Component("edges", "A", 0.004, "normal", 8.0)])
    fused = fused_uncertainty([edges] * 4, 0.0, 4)
    assert fused is not None and fused.part("A") == pytest.approx(0.002, rel=1e-6)


def test_a_fused_reading_takes_the_observed_spread_where_it_exceeds_the_model():
    one = combine([Component("fit", "A", 0.01, "normal", 1e6)])
    fused = fused_uncertainty([one] * 9, 0.1, 9)
    assert fused is not None and fused.part("A") == pytest.approx(0.1 / 3)
    # a spread of too few readings does not overrule the model
    few = fused_uncertainty([one] * 2, 0.1, 2)
    assert few is not None and few.part("A") == pytest.approx(0.01 / 2**0.5)
