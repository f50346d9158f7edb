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


def test_every_gap_carries_the_edge_models_term_and_its_fused_reading_keeps_it():
    # the method's own error at a place (bench_gap_model): the same in every frame of a
    # stretch, so four frames' mean keeps all of it while their edges' Type A halves
    from types import SimpleNamespace

    from seamtrack.messages.measurement import CrossingQuality
    from seamtrack.sensor import reference_head
    from seamtrack.uncertainty.calibration import calibration_sensitivity
    from seamtrack.uncertainty.readings import GAP_MODEL, GAP_MODEL_U_MM, crossing_uncertainty

    q = CrossingQuality(1.0, 100, 100, 0.01, 1.0, flush_u_mm=0.005, edge_u_mm=(0.01, 0.01))
    c = SimpleNamespace(quality=q, gap_mm=1.0, flush_mm=0.1, width_along_mm=1.0, stripe="a", y_mm=0.0)
    gap, _ = crossing_uncertainty(c, math.pi / 2, calibration_sensitivity(reference_head()))
    assert gap is not None
    model = [x for x in gap.components if x.name == GAP_MODEL]
    assert len(model) == 1 and model[0].kind == "B" and model[0].u_mm == GAP_MODEL_U_MM
    fused = fused_uncertainty([gap] * 4, 0.0, 4)
    assert fused is not None
    assert next(x.u_mm for x in fused.components if x.name == GAP_MODEL) == pytest.approx(GAP_MODEL_U_MM)
    assert fused.part("A") == pytest.approx(0.5 * gap.part("A"), rel=1e-6)
