"""The charts a quality engineer reads a gage R&R study by (matplotlib, drawn to inline SVG).

- the **range chart**: each operator's range of trials per part, against
  R̄ and the upper control limit D4·R̄ — a point above it is a reading the
  gauge did not repeat (AIAG MSA, III-B);
- the **mean chart** by operator: each operator's mean per part against
  x̿ ± A2·R̄ — here the limits are the gauge's own noise, so a good gauge has
  most points *outside* them (it tells the parts apart);
- the **operator × part interaction** plot: one line per operator over the
  parts; parallel lines mean no interaction;
- the **per-part spread**: every reading of each part, by operator.

The control-chart constants are the standard ones for subgroups of n
trials (ASTM STP 15D / AIAG SPC manual).
"""

from __future__ import annotations

import numpy as np

__all__ = ["CONTROL_CONSTANTS", "D2", "range_limits", "mean_limits", "study_charts"]

#: n -> (A2, D3, D4) for subgroups of n readings.
CONTROL_CONSTANTS: dict[int, tuple[float, float, float]] = {
    2: (1.880, 0.0, 3.267),
    3: (1.023, 0.0, 2.574),
    4: (0.729, 0.0, 2.282),
    5: (0.577, 0.0, 2.114),
    6: (0.483, 0.0, 2.004),
    7: (0.419, 0.076, 1.924),
    8: (0.373, 0.136, 1.864),
    9: (0.337, 0.184, 1.816),
    10: (0.308, 0.223, 1.777),
}

#: n -> d2, the mean range of n normal readings in units of their σ (σ = R̄/d2).
D2: dict[int, float] = {2: 1.128, 3: 1.693, 4: 2.059, 5: 2.326, 6: 2.534, 7: 2.704, 8: 2.847, 9: 2.970, 10: 3.078}


def _constants(n_trials: int) -> tuple[float, float, float]:
    if n_trials not in CONTROL_CONSTANTS:
        raise ValueError(f"control-chart constants are tabulated for 2 to 10 trials, got {n_trials}")
    return CONTROL_CONSTANTS[n_trials]


def range_limits(readings) -> tuple[np.ndarray, float, float, float]:
    """(ranges (P, O), R̄, LCL, UCL) of a study's readings, shape (P, O, R)."""
    x = np.asarray(readings, dtype=float)
    _, d3, d4 = _constants(x.shape[2])
    ranges = x.max(axis=2) - x.min(axis=2)
    rbar = float(ranges.mean())
    return ranges, rbar, d3 * rbar, d4 * rbar


def mean_limits(readings) -> tuple[np.ndarray, float, float, float]:
    """(means (P, O), x̿, LCL, UCL) of a study's readings, shape (P, O, R)."""
    x = np.asarray(readings, dtype=float)
    a2, _, _ = _constants(x.shape[2])
    means = x.mean(axis=2)
    rbar = float((x.max(axis=2) - x.min(axis=2)).mean())
    grand = float(means.mean())
    return means, grand, grand - a2 * rbar, grand + a2 * rbar


def _svg(fig, name: str) -> str:
    from seamtrack.charts import inline_svg

    return inline_svg(fig, f"study-{name}", tight=True)


def study_charts(readings, *, quantity: str, unit: str = "mm", operators=None, parts=None) -> dict[str, str]:
    """The four charts of a study of one quantity, as inline SVG strings keyed by name."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.asarray(readings, dtype=float)
    p, o, _ = x.shape
    operators = list(operators) if operators is not None else [f"operator {j + 1}" for j in range(o)]
    parts = list(parts) if parts is not None else [str(i + 1) for i in range(p)]
    pos = np.arange(p)
    width = 0.8 / o
    out: dict[str, str] = {}

    ranges, rbar, lcl, ucl = range_limits(x)
    fig, ax = plt.subplots(figsize=(7, 2.6), dpi=100)
    for j in range(o):
        ax.plot(pos + (j - (o - 1) / 2) * width, ranges[:, j], "o-", ms=4, lw=0.8, label=operators[j])
    ax.axhline(rbar, color="k", lw=0.8, label="R̄")
    ax.axhline(ucl, color="tab:red", ls="--", lw=0.8, label="UCL = D4·R̄")
    if lcl > 0:
        ax.axhline(lcl, color="tab:red", ls="--", lw=0.8)
    ax.set(
        xticks=pos,
        xticklabels=parts,
        xlabel="part (station)",
        ylabel=f"range of trials ({unit})",
        title=f"{quantity}: range chart",
    )
    ax.legend(fontsize=7, ncol=o + 2)
    out["range"] = _svg(fig, "range")

    means, grand, mlcl, mucl = mean_limits(x)
    fig, ax = plt.subplots(figsize=(7, 2.6), dpi=100)
    for j in range(o):
        ax.plot(pos, means[:, j], "o-", ms=4, lw=0.8, label=operators[j])
    ax.axhline(grand, color="k", lw=0.8, label="x̿")
    ax.axhspan(mlcl, mucl, color="tab:red", alpha=0.12, label="x̿ ± A2·R̄ (the gauge's noise)")
    ax.set(
        xticks=pos,
        xticklabels=parts,
        xlabel="part (station)",
        ylabel=f"mean of trials ({unit})",
        title=f"{quantity}: mean chart by operator",
    )
    ax.legend(fontsize=7, ncol=o + 2)
    out["mean"] = _svg(fig, "mean")

    fig, ax = plt.subplots(figsize=(7, 2.6), dpi=100)
    dev = means - means.mean(axis=1, keepdims=True)
    for j in range(o):
        ax.plot(pos, dev[:, j], "o-", ms=4, lw=0.8, label=operators[j])
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set(
        xticks=pos,
        xticklabels=parts,
        xlabel="part (station)",
        ylabel=f"operator mean − part mean ({unit})",
        title=f"{quantity}: operator × part interaction",
    )
    ax.legend(fontsize=7, ncol=o)
    out["interaction"] = _svg(fig, "interaction")

    fig, ax = plt.subplots(figsize=(7, 2.6), dpi=100)
    for j in range(o):
        xs = np.repeat(pos + (j - (o - 1) / 2) * width, x.shape[2])
        ax.plot(xs, x[:, j, :].ravel(), "o", ms=3, alpha=0.8, label=operators[j])
    ax.set(
        xticks=pos,
        xticklabels=parts,
        xlabel="part (station)",
        ylabel=f"{quantity} ({unit})",
        title=f"{quantity}: every reading of each part",
    )
    ax.legend(fontsize=7, ncol=o)
    out["spread"] = _svg(fig, "spread")
    return out
