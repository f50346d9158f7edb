"""The gauge study's report: one self-contained HTML page (Jinja2 template ``study/templates``).

What a quality engineer qualifying a gauge reads, in this order: the verdict
per quantity (%GRR of the tolerance and of the total variation, ndc, against
AIAG's limits), the variance components and the ANOVA table with the
interaction test, bias and linearity against the truth (simulation), the
check of repeatability against the readings' Type A uncertainty, how well
each station was found again, then the charts of the study (range chart,
mean chart by operator, operator × part interaction, per-part spread) and,
for each station measured across runs, its X̄–R control chart and Cp/Cpk.
The charts are inline SVG (matplotlib); no script, font or picture is
fetched.
"""

from __future__ import annotations

import os
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from seamtrack.pages import page_environment
from seamtrack.study.charts import study_charts

__all__ = ["build_study_report", "write_study_report", "xbar_r_svg"]


@cache
def _environment() -> Any:
    return page_environment("seamtrack.study", decimals=3)


def xbar_r_svg(cap: dict, *, quantity: str, station: str, subgroups: list[str]) -> str:
    """The X̄–R control chart of one station across runs (subgroups: one operator's trials)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from seamtrack.charts import inline_svg

    pos = np.arange(len(cap["means"]))
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(5.2, 3.6), dpi=100, sharex=True)
    ax1.plot(pos, cap["means"], "o-", ms=4, lw=0.8)
    ax1.axhline(cap["grand_mean_mm"], color="k", lw=0.8)
    for v in cap["xbar_limits_mm"]:
        ax1.axhline(v, color="tab:red", ls="--", lw=0.8)
    ax1.set(ylabel="X̄ (mm)", title=f"{quantity} at station {station}: X̄–R across runs")
    ax2.plot(pos, cap["ranges"], "o-", ms=4, lw=0.8)
    ax2.axhline(cap["rbar_mm"], color="k", lw=0.8)
    ax2.axhline(cap["r_limits_mm"][1], color="tab:red", ls="--", lw=0.8)
    ax2.set(ylabel="R (mm)", xticks=pos, xticklabels=subgroups, xlabel="subgroup (one operator's trials)")
    return inline_svg(fig, f"xbar-r-{quantity}-{station}", tight=True)


def build_study_report(result) -> str:
    """The study report's HTML for a :class:`~seamtrack.study.runner.StudyResult`."""
    import markupsafe

    from seamtrack.study.grr import ACCEPTABLE_PERCENT, MARGINAL_PERCENT, MIN_NDC

    spec, a = result.spec, result.analysis
    parts = [s.name for s in spec.stations]
    quantities = []
    for q in ("gap", "flush"):
        d = a[q]
        x = np.array(d["readings_mm"], dtype=float)
        charts = {
            k: markupsafe.Markup(v)
            for k, v in study_charts(x, quantity=q, operators=list(spec.operator_names), parts=parts).items()
        }
        caps = []
        for name, cap in zip(parts, d["stations_capability"], strict=True):
            caps.append(
                {
                    **cap,
                    "station": name,
                    "svg": markupsafe.Markup(
                        xbar_r_svg(cap, quantity=q, station=name, subgroups=list(spec.operator_names))
                    ),
                }
            )
        components = [
            (k, d[f"{k}_mm"], 100.0 * d[f"{k}_mm"] / d["tv_mm"] if d["tv_mm"] > 0 else None)
            for k in ("ev", "av", "interaction", "grr", "pv", "tv")
        ]
        quantities.append(
            {"name": q, "d": d, "charts": charts, "caps": caps, "components": components, "ndc_ok": d["ndc"] >= MIN_NDC}
        )
    runs = [
        {
            "operator": ln["params"]["operator_name"],
            "trial": ln["params"]["trial"] + 1,
            "seed": ln["params"]["seed"],
            "ended": ln["summary"]["ended"],
            "images": ln["summary"]["images"],
            "head": os.path.basename(ln["params"]["vision_head"]),
            "sha": (ln.get("traceability") or {}).get("calibration_sha256", "")[:16],
            "wall_s": ln["wall_s"],
            "legs": ln.get("legs_found"),
        }
        for ln in result.lines
    ]
    page = (
        _environment()
        .get_template("study.html.j2")
        .render(
            title=f"Gauge study — {spec.name}",
            spec=spec,
            quantities=quantities,
            refind=a["refind"],
            runs=runs,
            kinds=a["kinds"],
            wall_s=result.wall_s,
            acceptable=ACCEPTABLE_PERCENT,
            marginal=MARGINAL_PERCENT,
            min_ndc=MIN_NDC,
            stations=spec.stations,
        )
    )
    return str(page)


def write_study_report(result, path: Path) -> Path:
    """Write the report whole or not at all (a temporary file renamed into place)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(build_study_report(result), encoding="utf-8")
    os.replace(tmp, path)
    return path
