"""A campaign's report: who succeeded where, and how large the errors were, by each dimension.

:func:`campaign_table` is pure (manifest lines in, a JSON-able table out):
the overall figures, then for each dimension with more than one value the
success rate and the distribution (median, p95, max over runs) of each run's
straight-run position error, angle error and coverage; the start envelope
(success over start offset x yaw, per controller and every other
dimension's value), straight-run error over speed and over noise profile.
:func:`write_report` writes it as ``report.json``, draws the envelope plots
(PNG, matplotlib) and renders ``report.html`` (Jinja2) — one self-contained
page, the pictures inlined.

A run's success is judged here, from its summary and the spec's
``[success]`` criteria, so that the criteria can change without running
anything again.
"""

from __future__ import annotations

import base64
import datetime as _dt
import itertools
import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from seamtrack.campaign.manifest import read_manifest
from seamtrack.campaign.spec import CampaignSpec, run_key
from seamtrack.pages import page_environment

__all__ = ["aggregate", "campaign_lines", "campaign_table", "judge", "write_report"]

_ENDED_OK = ("finished",)


def _pct(v: float | None) -> str:
    """A fraction as a percentage to one decimal, or an en dash where there is none."""
    return "–" if v is None else f"{100 * v:.1f} %"


def judge(line: dict, spec: CampaignSpec, criteria=None) -> tuple[bool, str]:
    """(success, why not) of one manifest line under the spec's criteria (see SuccessCriteria),
    or under ``criteria`` (a part's)."""
    if "error" in line:
        return False, "error"
    s = line["summary"]
    ok_ends = _ENDED_OK + (("limit",) if spec.partial else ())
    if s["ended"] not in ok_ends:
        return False, s["ended"] or "not ended"
    if (
        s["ended"] == "limit"
        and "max_seam_mm" in spec.run_settings
        and not str(s.get("reason", "")).startswith("partial lap")
    ):
        return False, "too slow"  # the time or image cap came before the partial lap's length
    st = s.get("straight") or {}
    crit = criteria if criteria is not None else spec.success
    straight_bounds = crit.position_error_max_mm is not None or crit.angle_error_max_deg is not None
    if straight_bounds and not st.get("images"):
        return False, "no straight run"
    pos = (st.get("position_error_mm") or {}).get("max")
    if crit.position_error_max_mm is not None and (pos is None or pos > crit.position_error_max_mm):
        return False, "position error"
    ang = (st.get("angle_error_deg") or {}).get("max")
    if crit.angle_error_max_deg is not None and (ang is None or ang > crit.angle_error_max_deg):
        return False, "angle error"
    fig = line.get("figures") or {}
    fpos, fang = fig.get("final_position_error_mm"), fig.get("final_angle_error_deg")
    if crit.final_position_error_max_mm is not None and (fpos is None or fpos > crit.final_position_error_max_mm):
        return False, "off the seam at the end"
    if crit.final_angle_error_max_deg is not None and (fang is None or fang > crit.final_angle_error_max_deg):
        return False, "askew at the end"
    acq = fig.get("acquired_at_mm")
    if crit.acquire_within_mm is not None and (acq is None or acq > crit.acquire_within_mm):
        return False, "never on the seam" if acq is None else "on the seam too late"
    cov = (s.get("coverage") or {}).get("fraction")
    if crit.coverage_min is not None and (cov is None or cov < crit.coverage_min):
        return False, "coverage"
    corners = s.get("corners") or {}
    if crit.all_corners and corners.get("passed") != corners.get("total"):
        return False, "corners"
    return True, ""


def campaign_lines(spec: CampaignSpec, out_dir: Path) -> list[dict]:
    """The manifest's lines for the spec's runs, in the spec's order (the last line of a run wins)."""
    by_key = {ln["key"]: ln for ln in read_manifest(Path(out_dir) / "manifest.jsonl")}
    return [by_key[k] for k in (run_key(p) for p in spec.runs()) if k in by_key]


def _figures(line: dict) -> dict:
    if "error" in line:
        return {}
    s = line["summary"]
    st = s.get("straight") or {}
    return {
        "position_error_max_mm": (st.get("position_error_mm") or {}).get("max"),
        "position_error_rms_mm": (st.get("position_error_mm") or {}).get("rms"),
        "angle_error_max_deg": (st.get("angle_error_deg") or {}).get("max"),
        "coverage": (s.get("coverage") or {}).get("fraction"),
        "sim_time_s": s.get("sim_time_s"),
    }


def _dist(values) -> dict:
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], float)
    if v.size == 0:
        return {"n": 0, "median": None, "p95": None, "max": None}
    return {"n": int(v.size), "median": float(np.median(v)), "p95": float(np.percentile(v, 95)), "max": float(v.max())}


def _group(rows: list[dict]) -> dict:
    n = len(rows)
    ok = sum(r["success"] for r in rows)
    why: defaultdict[str, int] = defaultdict(int)
    for r in rows:
        if not r["success"]:
            why[r["why"]] += 1
    return {
        "runs": n,
        "success": ok,
        "success_rate": ok / n if n else None,
        "errors": sum(r["why"] == "error" for r in rows),
        "failures": dict(sorted(why.items())),
        **{
            k: _dist(r["figures"].get(k) for r in rows)
            for k in ("position_error_max_mm", "position_error_rms_mm", "angle_error_max_deg", "coverage", "sim_time_s")
        },
    }


def _rows(spec: CampaignSpec, lines: list[dict]) -> list[dict]:
    out = []
    for ln in lines:
        ok, why = judge(ln, spec)
        out.append(
            {
                "key": ln["key"],
                "params": ln["params"],
                "success": ok,
                "why": why,
                "figures": _figures(ln),
                "wall_s": ln.get("wall_s"),
            }
        )
    return out


def _envelope(spec: CampaignSpec, rows: list[dict]) -> list[dict]:
    """Success over start offset x yaw, one grid per value of every other dimension (controller first)."""
    dims = spec.dimensions
    if "start_offset_mm" not in dims or "start_yaw_deg" not in dims:
        return []
    offsets = sorted(dims["start_offset_mm"])
    yaws = sorted(dims["start_yaw_deg"])
    others = [d for d in dims if d not in ("start_offset_mm", "start_yaw_deg", "seed") and len(dims[d]) > 1]
    if "controller" in others:
        others.remove("controller")
        others.insert(0, "controller")
    groups: dict = defaultdict(list)
    for r in rows:
        groups[tuple(r["params"].get(d) for d in others)].append(r)
    out = []
    for gkey in sorted(groups, key=lambda k: tuple(str(v) for v in k)):
        cells = defaultdict(list)
        for r in groups[gkey]:
            cells[(r["params"]["start_offset_mm"], r["params"]["start_yaw_deg"])].append(r["success"])
        grid = [
            [(sum(cells[(o, y)]) / len(cells[(o, y)])) if cells.get((o, y)) else None for o in offsets] for y in yaws
        ]
        out.append(
            {
                "group": dict(zip(others, gkey, strict=False)),
                "start_offset_mm": offsets,
                "start_yaw_deg": yaws,
                "success_rate": grid,
                "runs": sum(len(v) for v in cells.values()),
                "success": sum(sum(v) for v in cells.values()),
            }
        )
    return out


def _over(spec: CampaignSpec, rows: list[dict], dim: str) -> list[dict]:
    """Straight-run position error over one dimension's values, per controller."""
    if dim not in spec.dimensions:
        return []
    out = []
    for c in spec.dimensions["controller"]:
        for v in spec.dimensions[dim]:
            sel = [r for r in rows if r["params"].get("controller") == c and r["params"].get(dim) == v]
            if sel:
                out.append({"controller": c, dim: v, **_group(sel)})
    return out


def _pooled(lines: list[dict], key: str) -> dict:
    """Max over runs and the RMS pooled over all their straight-run images: sqrt(sum(n rms^2) / sum(n))."""
    maxes, num, den = [], 0.0, 0
    for ln in lines:
        st = ln["summary"]["straight"]
        n, v = st.get("images") or 0, st[key]
        if n and v["rms"] is not None:
            maxes.append(v["max"])
            num += n * v["rms"] ** 2
            den += n
    return {"max": max(maxes) if maxes else None, "rms": math.sqrt(num / den) if den else None, "images": den}


def aggregate(lines: list[dict]) -> dict:
    """One controller's runs pooled, as the tracking comparison reports them."""
    ok = [ln for ln in lines if "error" not in ln]
    sums = [ln["summary"] for ln in ok]
    times = [s["sim_time_s"] for s in sums]
    cov = [s["coverage"]["fraction"] for s in sums if s.get("coverage") and s["coverage"].get("fraction") is not None]
    corners = [s["corners"] for s in sums if s.get("corners")]
    p95 = [ln["figures"]["frame_ms_p95"] for ln in ok if ln["figures"].get("frame_ms_p95") is not None]
    return {
        "runs": len(lines),
        "errors": [{"params": ln["params"], "error": ln["error"]} for ln in lines if "error" in ln],
        "completed": sum(s["completed"] for s in sums),
        "lost": sum(s["lost"] for s in sums),
        "not_completed": [
            {"seed": s["seed"], "world": s["world"], "ended": s["ended"], "reason": s["reason"]}
            for s in sums
            if not s["completed"]
        ],
        "corners": {"passed": sum(c["passed"] for c in corners), "total": sum(c["total"] for c in corners)},
        "straight": {k: _pooled(ok, k) for k in ("position_error_mm", "position_error_at_o_mm", "angle_error_deg")},
        "sim_time_s": {
            "mean": float(np.mean(times)) if times else None,
            "min": min(times, default=None),
            "max": max(times, default=None),
        },
        "coverage_fraction": {"min": min(cov, default=None), "mean": float(np.mean(cov)) if cov else None},
        "searches": sum(s["searches"] for s in sums),
        "searches_at_corners": sum(ln["figures"]["searches_at_corners"] for ln in ok),
        "images": sum(s["images"] for s in sums),
        # each run's own p95 of vision + control per frame (not a p95 pooled over all frames)
        "frame_ms_p95": {
            "median_over_runs": float(np.median(p95)) if p95 else None,
            "max_over_runs": max(p95, default=None),
        },
    }


def _part_table(spec: CampaignSpec, part, by_key: dict) -> dict:
    lines = [by_key[k] for k in (run_key(p) for p in spec.part_runs(part)) if k in by_key]
    rows = [
        {"success": ok, "why": why, "figures": _figures(ln), "wall_s": ln.get("wall_s")}
        for ln in lines
        for ok, why in [judge(ln, spec, part.success)]
    ]
    out = {
        "description": part.description,
        "runs_in_part": len(spec.part_runs(part)),
        "runs_reported": len(lines),
        "success_criteria": part.success.model_dump(),
        "overall": _group(rows),
        "by_controller": {},
    }
    for c in part.dimensions["controller"]:
        sel = [ln for ln in lines if ln["params"]["controller"] == c]
        out["by_controller"][c] = aggregate(sel)
    by_c = out["by_controller"]
    if "stepwise" in by_c and len(by_c) > 1:
        # each controller's mean simulated time over the stepwise method's, and the worst pair
        # (runs alike but for the controller)
        t_s = by_c["stepwise"]["sim_time_s"]["mean"]
        step = {
            run_key({k: v for k, v in ln["params"].items() if k not in ("controller", "max_time_s")}): ln
            for ln in lines
            if ln["params"]["controller"] == "stepwise" and "error" not in ln
        }
        for c, agg in by_c.items():
            if c == "stepwise":
                continue
            agg["sim_time_ratio_to_stepwise"] = (
                agg["sim_time_s"]["mean"] / t_s if t_s and agg["sim_time_s"]["mean"] else None
            )
            pairs = []
            for ln in lines:
                if ln["params"]["controller"] != c or "error" in ln:
                    continue
                twin = step.get(
                    run_key({k: v for k, v in ln["params"].items() if k not in ("controller", "max_time_s")})
                )
                if twin is not None and twin["summary"]["sim_time_s"]:
                    pairs.append(ln["summary"]["sim_time_s"] / twin["summary"]["sim_time_s"])
            agg["sim_time_ratio_to_stepwise_worst_pair"] = max(pairs, default=None)
    return out


def campaign_table(spec: CampaignSpec, lines: list[dict]) -> dict:
    """The report's table (JSON-able); ``lines`` as :func:`campaign_lines` gives them."""
    rows = _rows(spec, lines)
    by_dim = {}
    for d, vals in spec.dimensions.items():
        if len(vals) > 1:
            by_dim[d] = [{"value": v, **_group([r for r in rows if r["params"].get(d) == v])} for v in vals]
    walls = [r["wall_s"] for r in rows if r["wall_s"] is not None]
    return {
        "campaign": spec.name,
        "description": spec.description,
        "runs_in_spec": len(spec.runs()),
        "runs_reported": len(rows),
        "dimensions": {
            d: list(v) if not hasattr(v[0], "low") else [{"uniform": [v[0].low, v[0].high]}]
            for d, v in spec.dimensions.items()
        },
        "run_settings": spec.run_settings,
        "draws": spec.draws,
        "success_criteria": spec.success.model_dump(),
        "overall": {**_group(rows), "run_wall_s_total": round(float(sum(walls)), 1)},
        "by_controller": {
            c: _group([r for r in rows if r["params"].get("controller") == c]) for c in spec.dimensions["controller"]
        },
        "by_dimension": by_dim,
        "envelope": _envelope(spec, rows),
        "error_over_speed": _over(spec, rows, "max_speed_mm_s"),
        "error_over_noise": _over(spec, rows, "noise") if len(spec.dimensions["noise"]) > 1 else [],
        "parts": {p.name: _part_table(spec, p, {ln["key"]: ln for ln in lines}) for p in spec.parts},
        "runs": rows,
    }


# --- pictures --------------------------------------------------------------------------------


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _label(group: dict) -> str:
    return ", ".join(f"{v}" if k == "controller" else f"{k}={v}" for k, v in group.items()) or "all runs"


def _plot_envelope(env: list[dict], path: Path) -> Path:
    plt = _plt()
    n = len(env)
    cols = min(n, 2)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.4 * cols, 4.4 * rows), dpi=110, squeeze=False, layout="constrained")
    im = None
    for ax, e in zip(axes.flat, env, strict=False):
        grid = np.array([[np.nan if v is None else v for v in row] for row in e["success_rate"]], float)
        offs, yaws = e["start_offset_mm"], e["start_yaw_deg"]
        im = ax.imshow(
            grid,
            origin="lower",
            cmap="RdYlGn",
            vmin=0,
            vmax=1,
            aspect="auto",
            extent=(_edges(offs)[0], _edges(offs)[-1], _edges(yaws)[0], _edges(yaws)[-1]),
        )
        for i, y in enumerate(yaws):
            for j, o in enumerate(offs):
                if not np.isnan(grid[i, j]) and 0 < grid[i, j] < 1:
                    ax.text(o, y, f"{grid[i, j]:.1f}", ha="center", va="center", fontsize=7)
        ax.set_title(f"{_label(e['group'])}: {e['success']}/{e['runs']} succeed", fontsize=10)
        ax.set_xlabel("start offset (mm, + = left of the seam)")
        ax.set_ylabel("start yaw (deg, + = CCW of the seam)")
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    if im is not None:
        fig.colorbar(im, ax=axes.ravel().tolist(), shrink=0.8, label="success rate")
    fig.savefig(path)
    plt.close(fig)
    return path


def _edges(v) -> list[float]:
    v = list(map(float, v))
    if len(v) == 1:
        return [v[0] - 0.5, v[0] + 0.5]
    mids = [(a + b) / 2 for a, b in itertools.pairwise(v)]
    return [v[0] - (mids[0] - v[0])] + mids + [v[-1] + (v[-1] - mids[-1])]


def _plot_over(table: list[dict], rows: list[dict], dim: str, xlabel: str, path: Path) -> Path:
    """Box plots of each run's straight-run max position error over a dimension, per controller."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.2), dpi=110)
    controllers = sorted({t["controller"] for t in table})
    values = sorted({t[dim] for t in table}, key=str)
    width = 0.8 / max(1, len(controllers))
    for k, c in enumerate(controllers):
        data, pos = [], []
        for i, v in enumerate(values):
            errs = [
                r["figures"].get("position_error_max_mm")
                for r in rows
                if r["params"].get("controller") == c and r["params"].get(dim) == v
            ]
            errs = [e for e in errs if e is not None]
            if errs:
                data.append(errs)
                pos.append(i + (k - (len(controllers) - 1) / 2) * width)
        if data:
            bp = ax.boxplot(data, positions=pos, widths=width * 0.9, patch_artist=True, manage_ticks=False)
            for b in bp["boxes"]:
                b.set_facecolor(f"C{k}")
                b.set_alpha(0.6)
            ax.plot([], [], color=f"C{k}", lw=6, alpha=0.6, label=c)
    ax.set_xticks(range(len(values)), [str(v) for v in values])
    ax.set_xlabel(xlabel)
    ax.set_ylabel("straight-run position error, max per run (mm)")
    ax.set_yscale("log")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _png_data(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def write_report(spec: CampaignSpec, out_dir: Path) -> dict:
    """report.json, the envelope plots (PNG) and report.html in ``out_dir``; returns the table."""

    from seamtrack import __version__

    out_dir = Path(out_dir)
    table = campaign_table(spec, campaign_lines(spec, out_dir))
    pictures = []
    if table["envelope"]:
        pictures.append(
            (
                "Start envelope: success over start offset × yaw",
                _plot_envelope(table["envelope"], out_dir / "envelope-start.png"),
            )
        )
    if table["error_over_speed"]:
        pictures.append(
            (
                "Straight-run error over speed",
                _plot_over(
                    table["error_over_speed"],
                    table["runs"],
                    "max_speed_mm_s",
                    "speed limit (mm/s)",
                    out_dir / "envelope-speed.png",
                ),
            )
        )
    if table["error_over_noise"]:
        pictures.append(
            (
                "Straight-run error over noise profile",
                _plot_over(
                    table["error_over_noise"], table["runs"], "noise", "noise profile", out_dir / "envelope-noise.png"
                ),
            )
        )
    tmp = out_dir / ".report.json.tmp"
    tmp.write_text(json.dumps(table, indent=1) + "\n", encoding="utf-8")
    tmp.replace(out_dir / "report.json")
    env = page_environment("seamtrack.campaign", filters={"pct": _pct})
    html = env.get_template("report.html.j2").render(
        t=table,
        pictures=[(title, _png_data(p)) for title, p in pictures],
        spec_text=spec.text,
        version=__version__,
        generated=_dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
    )
    tmp = out_dir / ".report.html.tmp"
    tmp.write_text(html, encoding="utf-8")
    tmp.replace(out_dir / "report.html")
    return table
