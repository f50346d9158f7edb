"""Gage R&R by the ANOVA method: checked against statsmodels' linear-model ANOVA and on data of known components."""

import math

import numpy as np
import pytest

from seamtrack.study.grr import bias_linearity, gage_rr


def _study(rng, p=10, o=3, r=3, *, sd_part=0.2, sd_op=0.0, sd_int=0.0, sd_rep=0.01, mean=1.0):
    part = rng.normal(0, sd_part, p)[:, None, None]
    op = rng.normal(0, sd_op, o)[None, :, None]
    inter = rng.normal(0, sd_int, (p, o))[:, :, None]
    return mean + part + op + inter + rng.normal(0, sd_rep, (p, o, r))


def test_sums_of_squares_and_f_tests_match_statsmodels():
    sm = pytest.importorskip("statsmodels.formula.api")
    anova_lm = pytest.importorskip("statsmodels.stats.anova").anova_lm
    pd = pytest.importorskip("pandas")
    rng = np.random.default_rng(7)
    x = _study(rng, sd_op=0.01, sd_int=0.01)
    p, o, r = x.shape
    idx = np.indices(x.shape).reshape(3, -1)
    df = pd.DataFrame({"y": x.ravel(), "part": idx[0], "op": idx[1]})
    table = anova_lm(sm.ols("y ~ C(part) * C(op)", df).fit(), typ=2)
    res = gage_rr(x, alpha_interaction=1.0)  # never pool: keep the interaction term, as the full model does
    rows = {row.source: row for row in res.anova}
    assert rows["part"].ss == pytest.approx(table.loc["C(part)", "sum_sq"], rel=1e-9)
    assert rows["operator"].ss == pytest.approx(table.loc["C(op)", "sum_sq"], rel=1e-9)
    assert rows["operator x part"].ss == pytest.approx(table.loc["C(part):C(op)", "sum_sq"], rel=1e-9)
    assert rows["repeatability"].ss == pytest.approx(table.loc["Residual", "sum_sq"], rel=1e-9)
    # statsmodels tests every term against the residual; the interaction's F is the one both share
    assert rows["operator x part"].f == pytest.approx(table.loc["C(part):C(op)", "F"], rel=1e-9)
    assert rows["operator x part"].p == pytest.approx(table.loc["C(part):C(op)", "PR(>F)"], rel=1e-6)


def test_components_of_known_size_are_recovered():
    # 30 studies of 10 x 3 x 3 with repeatability 0.01, reproducibility 0.02 and part spread 0.2:
    # the mean estimate lies within a few standard errors (EV has 60 degrees of freedom a study).
    rng = np.random.default_rng(11)
    res = [gage_rr(_study(rng, sd_op=0.02, sd_rep=0.01)) for _ in range(30)]
    ev = np.array([g.ev for g in res])
    pv = np.array([g.pv for g in res])
    assert abs(ev.mean() - 0.01) < 4 * 0.01 / math.sqrt(2 * 60 * 30)
    assert abs(pv.mean() - 0.2) < 0.2 * 0.15  # PV from 9 degrees of freedom: ±24 % a study, ~4 % over 30
    assert all(g.grr >= g.ev for g in res)


def test_gauge_of_pure_repeat_noise_has_grr_equal_to_ev_and_many_categories():
    rng = np.random.default_rng(3)
    g = gage_rr(_study(rng, sd_rep=0.005), tolerance_mm=1.0)
    assert g.interaction_pooled  # no interaction in the data: not significant, pooled
    assert g.grr == pytest.approx(g.ev, rel=0.5)
    assert g.grr_percent_tolerance == pytest.approx(100 * 6 * g.grr / 1.0)
    assert g.ndc >= 5 and g.rating() == "acceptable"


def test_a_gauge_as_noisy_as_the_parts_is_not_acceptable():
    rng = np.random.default_rng(5)
    g = gage_rr(_study(rng, sd_part=0.05, sd_rep=0.05))
    assert g.grr_percent_tv > 30 and g.rating() == "not acceptable" and g.ndc < 5


def test_a_strong_interaction_is_kept_and_counted():
    rng = np.random.default_rng(9)
    g = gage_rr(_study(rng, sd_int=0.05, sd_rep=0.005))
    assert not g.interaction_pooled
    assert g.interaction > 0.02


@pytest.mark.parametrize("shape", [(1, 3, 3), (10, 1, 3), (10, 3, 1), (10, 3)])
def test_too_small_or_malformed_designs_are_refused(shape):
    with pytest.raises(ValueError):
        gage_rr(np.ones(shape))


def test_a_missing_reading_is_refused():
    x = np.ones((5, 2, 2))
    x[2, 1, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        gage_rr(x)


def test_bias_and_linearity_find_a_slope_put_in():
    rng = np.random.default_rng(2)
    ref = np.linspace(0.5, 1.5, 10)
    readings = ref[:, None] * 1.02 + 0.01 + rng.normal(0, 0.002, (10, 9))
    bl = bias_linearity(readings, ref)
    assert bl.slope == pytest.approx(0.02, abs=0.003)
    assert bl.intercept_mm == pytest.approx(0.01, abs=0.003)
    assert bl.slope_p < 0.05


def test_an_unbiased_linear_gauge_shows_no_significant_bias():
    rng = np.random.default_rng(4)
    ref = np.linspace(0.5, 1.5, 10)
    bl = bias_linearity(ref[:, None] + rng.normal(0, 0.002, (10, 9)), ref)
    assert abs(bl.bias_mm) < 4 * 0.002 / math.sqrt(90)


def test_range_and_mean_limits_follow_the_control_chart_constants():
    from seamtrack.study.charts import mean_limits, range_limits

    x = np.zeros((4, 2, 3))
    x[:, :, 1] = 0.3  # every subgroup's range is 0.3
    ranges, rbar, lcl, ucl = range_limits(x)
    assert np.allclose(ranges, 0.3) and rbar == pytest.approx(0.3)
    assert ucl == pytest.approx(2.574 * 0.3) and lcl == 0.0  # D4, D3 for subgroups of 3
    _, grand, mlcl, mucl = mean_limits(x)
    assert grand == pytest.approx(0.1) and mucl - grand == pytest.approx(1.023 * 0.3)  # A2 for 3


def test_study_charts_are_inline_svg():
    from seamtrack.study.charts import study_charts

    rng = np.random.default_rng(1)
    charts = study_charts(_study(rng, p=5, o=2, r=2), quantity="gap")
    assert set(charts) == {"range", "mean", "interaction", "spread"}
    assert all(svg.startswith("<svg") and svg.rstrip().endswith("</svg>") for svg in charts.values())


def test_repeatability_agrees_with_the_type_a_uncertainty_that_made_it():
    from seamtrack.study.analysis import analyse_quantity

    rng = np.random.default_rng(8)
    q = analyse_quantity("gap", _study(rng, sd_rep=0.01), tolerance_mm=1.0, type_a_u_mm=np.full(90, 0.01))
    assert q.repeatability_check["agrees"]
    q = analyse_quantity("gap", _study(rng, sd_rep=0.01), tolerance_mm=1.0, type_a_u_mm=np.full(90, 0.003))
    assert not q.repeatability_check["agrees"]  # readings that claim a third of their real scatter


def test_the_gauge_alone_check_takes_the_trials_scatter_of_the_errors_not_of_the_readings():
    # readings that move with where the station was read (the part's own variation) but whose
    # errors against the truth there scatter by sigma: the check sees sigma, not the readings' spread
    import numpy as np

    from seamtrack.study.runner import _gauge_alone

    rng = np.random.default_rng(3)
    sigma = 0.01
    err = rng.normal(0.0, sigma, (10, 3, 3)) + rng.normal(0.0, 0.05, (10, 3, 1))  # an offset per cell does not count
    check = _gauge_alone(err, np.full((10, 3, 3), sigma))
    lo, hi = check["interval"]
    assert lo <= check["ratio"] <= hi  # 60 dof: the interval holds it 95 % of the time; this seed is fixed
    assert check["agrees"] is True
    assert _gauge_alone(np.full((10, 3, 3), np.nan), np.full((10, 3, 3), sigma)) == {}
