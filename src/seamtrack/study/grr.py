"""Crossed gage R&R by the ANOVA method (AIAG MSA, 4th edition, chapter III).

A crossed study measures every *part* (here: a station on a seam) by every
*operator* (what a user varies: a robot, a sensor head's calibration, a start
pose) in several *trials*. The two-way ANOVA with interaction splits the
readings' variance into

- repeatability (EV, equipment variation): the spread of one operator's
  repeated readings of one part;
- reproducibility (AV, appraiser variation): how far operators' means differ;
- the operator × part interaction: an operator reading some parts high and
  others low;
- part variation (PV): what the parts really differ by.

GRR = sqrt(EV² + AV² + INT²) and TV = sqrt(GRR² + PV²), all as standard
deviations (the 4th edition no longer multiplies them by 5.15). The figures a
quality engineer judges a gauge by:

- %GRR of total variation, 100·GRR/TV, and of the tolerance,
  100·6·GRR/(USL − LSL) (the gauge's 6σ spread against the tolerance width);
  ≤ 10 % acceptable, 10–30 % marginal, > 30 % not acceptable;
- ndc, the number of distinct categories, ⌊1.41·PV/GRR⌋, at least 5.

The interaction term is tested (F = MS_int / MS_equipment); where it is not
significant at ``alpha_interaction`` (0.25 by AIAG's and Minitab's
convention, deliberately lenient so that a real interaction is not pooled
away), it is pooled into the repeatability and the other terms are tested
against the pooled mean square, as the manual does.

The design here is always balanced (each cell has the same number of trials),
for which the ANOVA has the closed form below; it is checked against
statsmodels' general linear-model ANOVA in the tests. statsmodels is not a
runtime dependency: it would bring pandas and patsy onto the robot's computer
for twenty lines of sums of squares.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

__all__ = [
    "AnovaRow",
    "GageRR",
    "gage_rr",
    "BiasLinearity",
    "bias_linearity",
    "ACCEPTABLE_PERCENT",
    "MARGINAL_PERCENT",
    "MIN_NDC",
]

#: %GRR at or below which a gauge is acceptable (AIAG MSA).
ACCEPTABLE_PERCENT = 10.0
#: %GRR above which a gauge is not acceptable (between the two: marginal, by application).
MARGINAL_PERCENT = 30.0
#: The least number of distinct categories a gauge must resolve (AIAG MSA).
MIN_NDC = 5


@dataclass(frozen=True)
class AnovaRow:
    """One source of variation in the ANOVA table."""

    source: str
    df: int
    ss: float
    ms: float
    f: float | None = None
    p: float | None = None


@dataclass(frozen=True)
class GageRR:
    """The result of a crossed gage R&R study (standard deviations in the readings' unit, mm).

    ``tolerance_mm`` is the tolerance width USL − LSL the percentages of
    tolerance are taken against (None: not judged against a tolerance).
    """

    n_parts: int
    n_operators: int
    n_trials: int
    anova: tuple[AnovaRow, ...]
    interaction_pooled: bool
    ev: float
    av: float
    interaction: float
    grr: float
    pv: float
    tv: float
    tolerance_mm: float | None

    @property
    def grr_percent_tv(self) -> float:
        return 100.0 * self.grr / self.tv if self.tv > 0 else math.nan

    @property
    def grr_percent_tolerance(self) -> float | None:
        if self.tolerance_mm is None:
            return None
        return 100.0 * 6.0 * self.grr / self.tolerance_mm

    @property
    def ndc(self) -> int:
        """Number of distinct categories, ⌊1.41·PV/GRR⌋ (AIAG truncates to a whole number)."""
        if self.grr <= 0:
            return 0 if self.pv <= 0 else 10**6
        return int(math.floor(1.41 * self.pv / self.grr))

    def percent_tv(self, component: str) -> float:
        """A component's share of the total variation, 100·σ/TV."""
        return 100.0 * float(getattr(self, component)) / self.tv if self.tv > 0 else math.nan

    def rating(self, percent: float | None = None) -> str:
        """'acceptable', 'marginal' or 'not acceptable' for a %GRR (by default of the tolerance, else of TV)."""
        if percent is None:
            of_tolerance = self.grr_percent_tolerance  # None without a tolerance
            percent = of_tolerance if of_tolerance is not None else self.grr_percent_tv
        if percent <= ACCEPTABLE_PERCENT:
            return "acceptable"
        return "marginal" if percent <= MARGINAL_PERCENT else "not acceptable"

    def to_dict(self) -> dict:
        return {
            "n_parts": self.n_parts,
            "n_operators": self.n_operators,
            "n_trials": self.n_trials,
            "ev_mm": self.ev,
            "av_mm": self.av,
            "interaction_mm": self.interaction,
            "grr_mm": self.grr,
            "pv_mm": self.pv,
            "tv_mm": self.tv,
            "tolerance_mm": self.tolerance_mm,
            "grr_percent_tv": self.grr_percent_tv,
            "grr_percent_tolerance": self.grr_percent_tolerance,
            "ndc": self.ndc,
            "rating": self.rating(),
            "interaction_pooled": self.interaction_pooled,
            "anova": [{"source": r.source, "df": r.df, "ss": r.ss, "ms": r.ms, "f": r.f, "p": r.p} for r in self.anova],
        }


def _f_test(ms_num: float, ms_den: float, df_num: int, df_den: int) -> tuple[float | None, float | None]:
    if ms_den <= 0 or df_den <= 0:
        return None, None
    f = ms_num / ms_den
    return f, float(stats.f.sf(f, df_num, df_den))


def gage_rr(readings, *, tolerance_mm: float | None = None, alpha_interaction: float = 0.25) -> GageRR:
    """Crossed gage R&R of ``readings``, shape (parts, operators, trials), by the ANOVA method.

    Parameters
    ----------
    readings : array_like, shape (P, O, R)
        Every part measured by every operator ``R`` times; finite values only
        (a missing reading makes the design unbalanced: re-measure, or drop the part).
    tolerance_mm : float, optional
        The tolerance width USL − LSL, for %GRR of the tolerance.
    alpha_interaction : float
        The significance level at which the operator × part interaction is kept.

    Raises
    ------
    ValueError
        For fewer than 2 parts, 2 operators or 2 trials, or non-finite readings.
    """
    x = np.asarray(readings, dtype=float)
    if x.ndim != 3:
        raise ValueError(f"readings must have shape (parts, operators, trials), got {x.shape}")
    p, o, r = x.shape
    if p < 2 or o < 2 or r < 2:
        raise ValueError(f"a crossed study needs at least 2 parts, 2 operators and 2 trials, got {p}, {o}, {r}")
    if not np.all(np.isfinite(x)):
        raise ValueError("every part needs a finite reading by every operator in every trial")
    if tolerance_mm is not None and not (math.isfinite(tolerance_mm) and tolerance_mm > 0):
        raise ValueError(f"the tolerance width must be positive, got {tolerance_mm}")
    grand = x.mean()
    part_mean = x.mean(axis=(1, 2))
    op_mean = x.mean(axis=(0, 2))
    cell_mean = x.mean(axis=2)
    ss_part = o * r * float(np.sum((part_mean - grand) ** 2))
    ss_op = p * r * float(np.sum((op_mean - grand) ** 2))
    ss_int = r * float(np.sum((cell_mean - part_mean[:, None] - op_mean[None, :] + grand) ** 2))
    ss_eq = float(np.sum((x - cell_mean[:, :, None]) ** 2))
    ss_total = float(np.sum((x - grand) ** 2))
    df_part, df_op, df_int, df_eq = p - 1, o - 1, (p - 1) * (o - 1), p * o * (r - 1)
    ms_part, ms_op, ms_int, ms_eq = ss_part / df_part, ss_op / df_op, ss_int / df_int, ss_eq / df_eq
    f_int, p_int = _f_test(ms_int, ms_eq, df_int, df_eq)
    pooled = p_int is not None and p_int > alpha_interaction
    if pooled:
        ms_err = (ss_int + ss_eq) / (df_int + df_eq)
        df_err = df_int + df_eq
        var_int = 0.0
    else:
        ms_err, df_err = ms_int, df_int
        var_int = max(0.0, (ms_int - ms_eq) / r)
    f_part, p_part = _f_test(ms_part, ms_err, df_part, df_err)
    f_op, p_op = _f_test(ms_op, ms_err, df_op, df_err)
    var_repeat = ms_err if pooled else ms_eq
    var_op = max(0.0, (ms_op - ms_err) / (p * r))
    var_part = max(0.0, (ms_part - ms_err) / (o * r))
    rows = [
        AnovaRow("part", df_part, ss_part, ms_part, f_part, p_part),
        AnovaRow("operator", df_op, ss_op, ms_op, f_op, p_op),
    ]
    if pooled:
        rows.append(AnovaRow("repeatability (pooled with interaction)", df_err, ss_int + ss_eq, ms_err))
    else:
        rows += [
            AnovaRow("operator x part", df_int, ss_int, ms_int, f_int, p_int),
            AnovaRow("repeatability", df_eq, ss_eq, ms_eq),
        ]
    rows.append(AnovaRow("total", p * o * r - 1, ss_total, ss_total / (p * o * r - 1)))
    ev, av, inter, pv = (math.sqrt(v) for v in (var_repeat, var_op, var_int, var_part))
    grr = math.sqrt(ev * ev + av * av + inter * inter)
    return GageRR(p, o, r, tuple(rows), pooled, ev, av, inter, grr, pv, math.sqrt(grr * grr + pv * pv), tolerance_mm)


@dataclass(frozen=True)
class BiasLinearity:
    """Bias and linearity against reference values (simulation: the truth).

    ``bias_mm`` is the mean of all readings minus the reference, over all
    parts; the linearity is the straight line bias = intercept + slope ·
    reference fitted through every reading's bias (AIAG MSA, III-B), with its
    p-values (a slope or intercept with p < 0.05 is significant).
    """

    bias_mm: float
    bias_p: float
    slope: float
    intercept_mm: float
    slope_p: float
    intercept_p: float
    r_squared: float

    def to_dict(self) -> dict:
        return {
            "bias_mm": self.bias_mm,
            "bias_p": self.bias_p,
            "slope": self.slope,
            "intercept_mm": self.intercept_mm,
            "slope_p": self.slope_p,
            "intercept_p": self.intercept_p,
            "r_squared": self.r_squared,
        }


def bias_linearity(readings, reference) -> BiasLinearity:
    """Bias and linearity of ``readings`` (shape (P, ...)) against ``reference`` (shape (P,))."""
    x = np.asarray(readings, dtype=float)
    ref = np.asarray(reference, dtype=float).reshape(-1)
    if x.shape[0] != ref.size or ref.size < 2:
        raise ValueError("one reference value is needed for each of at least 2 parts")
    per = x.reshape(ref.size, -1)
    bias = (per - ref[:, None]).ravel()
    refs = np.repeat(ref, per.shape[1])
    ok = np.isfinite(bias)
    bias, refs = bias[ok], refs[ok]
    if bias.size < 3:
        raise ValueError("bias and linearity need at least 3 finite readings")
    t = stats.ttest_1samp(bias, 0.0)
    if np.ptp(refs) > 0:
        fit = stats.linregress(refs, bias)
        n = bias.size
        resid = bias - (fit.intercept + fit.slope * refs)
        s = math.sqrt(float(np.sum(resid**2)) / (n - 2)) if n > 2 else math.nan
        se_int = s * math.sqrt(1.0 / n + refs.mean() ** 2 / float(np.sum((refs - refs.mean()) ** 2)))
        p_int = float(2 * stats.t.sf(abs(fit.intercept / se_int), n - 2)) if se_int > 0 else math.nan
        slope, intercept, slope_p, r2 = float(fit.slope), float(fit.intercept), float(fit.pvalue), fit.rvalue**2
    else:
        slope, intercept, slope_p, p_int, r2 = math.nan, float(bias.mean()), math.nan, math.nan, math.nan
    return BiasLinearity(float(bias.mean()), float(t.pvalue), slope, intercept, slope_p, p_int, float(r2))
