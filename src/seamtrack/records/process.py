"""Process charts of one run, where they mean something: the readings along the seam against the
tolerance band, each with its expanded uncertainty U, and the run's capability as Pp/Ppk.

Along a seam the gap varies by design (tens of mm to metres), so control
limits from neighbouring readings would flag everything, and there is no
rational subgroup whose spread is the short-term σ a Cp/Cpk needs. The
capability of one run's readings is therefore the *performance* index, from
their overall standard deviation s:

    Pp = (USL − LSL) / 6s,   Ppk = min(USL − x̄, x̄ − LSL) / 3s

labelled Pp/Ppk, never Cpk. Control charts (X̄–R) and Cp/Cpk belong to a
station measured across runs: the gauge study's report draws them.

A reading's U is the ``gap_U95_mm`` / ``flush_U95_mm`` field of its row (the
database's column: SQL names ignore case, so not ``gap_U_mm``), or
``gap_U_mm`` / ``flush_U_mm`` (the fused readings' JSON), when the records
carry one (the uncertainty budget's expanded uncertainty); without it the
points are drawn bare.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["U_FIELDS", "performance", "process_chart"]

#: The row fields that may hold each quantity's expanded uncertainty U (mm), the first present wins.
U_FIELDS = {"gap": ("gap_U95_mm", "gap_U_mm"), "flush": ("flush_U95_mm", "flush_U_mm")}


def _u_of(row: dict[str, Any], q: str) -> float:
    for key in U_FIELDS[q]:
        if row.get(key) is not None:
            return float(row[key])
    return math.nan


def performance(values: Sequence[float | None] | np.ndarray, lsl: float, usl: float) -> dict[str, Any]:
    """Pp and Ppk of ``values`` against [lsl, usl] (overall s, ddof = 1); None below 2 values."""
    v = np.asarray([x for x in values if x is not None], dtype=float)
    v = v[np.isfinite(v)]
    if v.size < 2:
        return {"n": int(v.size), "mean_mm": None, "s_mm": None, "pp": None, "ppk": None}
    mean, s = float(v.mean()), float(v.std(ddof=1))
    pp = (usl - lsl) / (6 * s) if s > 0 else math.inf
    ppk = min(usl - mean, mean - lsl) / (3 * s) if s > 0 else math.inf
    return {"n": int(v.size), "mean_mm": mean, "s_mm": s, "pp": pp, "ppk": ppk}


def process_chart(
    readings: Sequence[dict[str, Any]], *, gap_band_mm: tuple[float, float], flush_band_mm: tuple[float, float]
) -> Any:
    """Gap and flush along the seam with ±U error bars against the tolerance band, Pp/Ppk in the titles."""
    from seamtrack.charts import Chart, _plt

    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(9, 5.6), sharex=True)
    rows = sorted((r for r in readings if r.get("s_mm") is not None), key=lambda r: r["s_mm"])
    s = np.array([r["s_mm"] for r in rows], dtype=float)
    for ax, q, band in ((axes[0], "gap", gap_band_mm), (axes[1], "flush", flush_band_mm)):
        v = np.array([np.nan if r.get(f"{q}_mm") is None else r[f"{q}_mm"] for r in rows], dtype=float)
        u = np.array([_u_of(r, q) for r in rows], dtype=float)
        ax.axhspan(band[0], band[1], color="tab:green", alpha=0.10, lw=0, label="tolerance band")
        for b in band:
            ax.axhline(b, color="tab:green", lw=0.8, ls="--")
        if np.isfinite(u).any():
            ax.errorbar(
                s,
                v,
                yerr=np.where(np.isfinite(u), u, 0.0),
                fmt=".",
                ms=3,
                lw=0.5,
                capsize=0,
                color="tab:blue",
                ecolor="0.6",
                label="reading ± U (95 %)",
            )
        else:
            ax.plot(s, v, ".", ms=3, color="tab:blue", label="reading (no U recorded)")
        p = performance(v, *band)
        pp = "–" if p["pp"] is None else f"{p['pp']:.2f}"
        ppk = "–" if p["ppk"] is None else f"{p['ppk']:.2f}"
        ax.set_title(f"{q}: Pp {pp}, Ppk {ppk} (overall s of {p['n']} readings along the seam; not Cpk)", fontsize=9)
        ax.set_ylabel(f"{q}, mm")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    axes[1].set_xlabel("position along the seam s, mm")
    fig.tight_layout()
    return Chart(fig, "process")
