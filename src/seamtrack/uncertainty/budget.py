"""Combining an uncertainty budget's components, and the coverage factor of its distribution.

The GUM's way: standard uncertainties add in quadrature (the components are
independent; correlated ones are combined before they come here, as the
calibration's covariance is in :mod:`.calibration`); the coverage factor is
the one that makes ``U = k u`` cover 95 % of the combined distribution, which
here is a normal part (Type A, with its degrees of freedom, and the
calibration's Type B) convolved with a uniform part (the declared edge
break's tolerance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
from scipy import special, stats

__all__ = ["Component", "ReadingUncertainty", "combine", "coverage_factor", "COVERAGE_PROBABILITY"]

#: The share of readings whose error the expanded uncertainty is to cover.
COVERAGE_PROBABILITY = 0.95


@dataclass(frozen=True)
class Component:
    """One line of a budget: a standard uncertainty (mm) and its distribution.

    ``kind`` is ``"A"`` (evaluated from the data of this reading: ``dof`` its
    degrees of freedom) or ``"B"`` (from other knowledge: infinite dof);
    ``distribution`` ``"normal"`` or ``"uniform"`` (then ``u_mm`` is the
    half-width over sqrt(3)).
    """

    name: str
    kind: str
    u_mm: float
    distribution: str = "normal"
    dof: float = math.inf


@dataclass(frozen=True)
class ReadingUncertainty:
    """A reading's combined standard uncertainty ``u_mm``, its coverage factor ``k`` and
    expanded uncertainty ``U_mm = k u_mm`` (95 % coverage), with the budget behind it."""

    u_mm: float
    k: float
    U_mm: float
    dof: float
    components: tuple[Component, ...]

    def part(self, kind: str, distribution: str | None = None) -> float:
        """Root-sum-square of the components of one kind (and distribution)."""
        return math.sqrt(
            sum(
                c.u_mm**2
                for c in self.components
                if c.kind == kind and (distribution is None or c.distribution == distribution)
            )
        )

    def to_json(self) -> dict:
        return {
            "u_mm": round(self.u_mm, 5),
            "U_mm": round(self.U_mm, 5),
            "k": round(self.k, 3),
            "components": {c.name: round(c.u_mm, 5) for c in self.components},
        }


def _normal_uniform_coverage(c: float, sigma: float, a: float) -> float:
    """P(|N(0, sigma) + U(-a, a)| <= c), in closed form (the uniform's mean of the
    normal's CDF: with G(x) = x Phi(x) + phi(x), int Phi = sigma G)."""
    if a <= 0:
        return float(special.erf(c / (sigma * math.sqrt(2.0))))
    if sigma <= 0:
        return min(c / a, 1.0)

    def G(x: float) -> float:
        return x * special.ndtr(x) + math.exp(-0.5 * x * x) / math.sqrt(2 * math.pi)

    s = sigma
    # int_{-a}^{a} [Phi((c - t)/s) - Phi((-c - t)/s)] dt / (2a)
    upper = s * (G((c + a) / s) - G((c - a) / s))
    lower = s * (G((-c + a) / s) - G((-c - a) / s))
    return float((upper - lower) / (2 * a))


@cache  # at most 1001 shares: every one kept (a miss is a 60-step bisection)
def _k_conv(share_q: int) -> float:
    """Coverage factor of a normal convolved with a uniform, by the uniform's share of
    the variance (in thousandths): 1.96 for the normal alone, 1.65 for the uniform alone."""
    w = share_q / 1000.0
    sigma, a = math.sqrt(1.0 - w), math.sqrt(3.0 * w)
    lo, hi = 0.0, 3.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if _normal_uniform_coverage(mid, sigma, a) < COVERAGE_PROBABILITY:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@cache  # integer dof: few distinct values a run
def _t_ratio(dof_q: int) -> float:
    """t_{0.975}(dof) / z_{0.975}: how much a normal part's factor grows for its finite dof."""
    if dof_q >= 10_000:
        return 1.0
    return float(stats.t.ppf(0.5 + COVERAGE_PROBABILITY / 2, dof_q) / stats.norm.ppf(0.5 + COVERAGE_PROBABILITY / 2))


def coverage_factor(u_normal: float, u_uniform: float, dof: float = math.inf) -> float:
    """k such that k u covers 95 % of N(0, u_normal) (t with ``dof``) + U(-a, a), a = sqrt(3) u_uniform.

    The normal part's factor is widened by t_{0.975}(dof) / 1.96 (Welch–Satterthwaite
    dof) and the result interpolated by the parts' shares of the variance (GUM
    annex G's practice; exact at both ends).
    """
    var = u_normal**2 + u_uniform**2
    if not var > 0:
        return float(stats.norm.ppf(0.5 + COVERAGE_PROBABILITY / 2))
    w = u_uniform**2 / var
    k = _k_conv(int(round(w * 1000)))
    d = 10_000 if not math.isfinite(dof) else max(1, int(round(dof)))
    return k * ((1.0 - w) * _t_ratio(d) + w)


def combine(components: tuple[Component, ...] | list[Component]) -> ReadingUncertainty:
    """The combined standard uncertainty, its Welch–Satterthwaite dof, k and U."""
    comps = tuple(c for c in components if c.u_mm is not None and math.isfinite(c.u_mm))
    un2 = sum(c.u_mm**2 for c in comps if c.distribution == "normal")
    uu2 = sum(c.u_mm**2 for c in comps if c.distribution == "uniform")
    denom = sum(c.u_mm**4 / c.dof for c in comps if c.distribution == "normal" and math.isfinite(c.dof) and c.dof > 0)
    dof = un2**2 / denom if denom > 0 else math.inf
    u = math.sqrt(un2 + uu2)
    k = coverage_factor(math.sqrt(un2), math.sqrt(uu2), dof)
    return ReadingUncertainty(u, k, k * u, dof, comps)


def rss(values: np.ndarray) -> float:
    return float(np.sqrt(np.sum(np.square(values))))
