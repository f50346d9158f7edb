"""A measurement-system study's readings turned into its verdict.

The readings of a crossed study arrive as one array per quantity (gap,
flush) of shape (stations, operators, trials) — the stations are the study's
*parts* — with, in simulation, the true value of each station. This module
judges them: gage R&R by ANOVA against the tolerance width and the total
variation, bias and linearity against the truth, and the check that the
study's repeatability agrees with what the readings' own (Type A)
uncertainty predicts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from seamtrack.study.grr import BiasLinearity, GageRR, bias_linearity, gage_rr

__all__ = ["QuantityStudy", "analyse_quantity", "repeatability_agreement"]


@dataclass(frozen=True)
class QuantityStudy:
    """The study of one quantity (gap or flush)."""

    quantity: str
    grr: GageRR
    bias: BiasLinearity | None = None
    repeatability_check: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        out = self.grr.to_dict()
        out["bias"] = None if self.bias is None else self.bias.to_dict()
        out["repeatability_check"] = self.repeatability_check
        return out


def repeatability_agreement(ev_mm: float, dof: int, type_a_u_mm) -> dict:
    """Does the study's repeatability EV agree with the readings' Type A standard uncertainty?

    EV² is a variance estimate with ``dof`` degrees of freedom, so
    dof·EV²/σ² follows χ²(dof) if the readings scatter as their Type A
    uncertainty σ says. The check reports the ratio EV/σ (σ the root mean
    square of the readings' Type A u) and its 95 % interval under that
    hypothesis; ``agrees`` is whether the ratio lies inside it.
    """
    u = np.asarray(type_a_u_mm, dtype=float)
    u = u[np.isfinite(u)]
    if u.size == 0 or dof < 1:
        return {"type_a_u_mm": None, "ev_mm": ev_mm, "ratio": None, "interval": None, "agrees": None}
    sigma = float(np.sqrt(np.mean(u**2)))
    lo, hi = (math.sqrt(stats.chi2.ppf(q, dof) / dof) for q in (0.025, 0.975))
    ratio = ev_mm / sigma if sigma > 0 else math.inf
    return {
        "type_a_u_mm": sigma,
        "ev_mm": ev_mm,
        "ratio": ratio,
        "interval": [lo, hi],
        "agrees": bool(lo <= ratio <= hi),
    }


def analyse_quantity(
    quantity: str, readings, *, tolerance_mm: float | None, truth=None, type_a_u_mm=None
) -> QuantityStudy:
    """Gage R&R (and, with ``truth`` of shape (stations,), bias and linearity) of one quantity."""
    x = np.asarray(readings, dtype=float)
    g = gage_rr(x, tolerance_mm=tolerance_mm)
    bl = bias_linearity(x, truth) if truth is not None else None
    dof = next(r.df for r in g.anova if r.source.startswith("repeatability"))
    check = repeatability_agreement(g.ev, dof, type_a_u_mm) if type_a_u_mm is not None else {}
    return QuantityStudy(quantity, g, bl, check)
