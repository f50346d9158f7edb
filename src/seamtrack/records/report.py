"""The inspection report of one run: a single self-contained HTML file.

The page comes from Jinja2 templates (package data, ``records/templates``:
``report.html.j2`` and its ``report.css``); the charts are the run's own
(:mod:`seamtrack.charts`, the same that the run folder saves as PNG), inline
as SVG (hover an out-of-tolerance reading for its values). No scripts, fonts
or pictures are fetched and the styles are inline, so the file opens
offline, prints as it looks, and can be mailed or archived alone. The
verdict comes first, then the seam map with the out-of-tolerance spots, gap
and flush along the seam against their tolerance bands, the worst readings,
the tracking errors and the run's metadata.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from functools import cache
from typing import Any

import numpy as np

from seamtrack.pages import num, page_environment
from seamtrack.records.fused import judged_readings
from seamtrack.records.tolerances import Tolerances, leg_verdicts, reading_verdict, run_verdict

__all__ = ["build_report", "judge", "worst_readings"]

Row = dict[str, Any]


def _span(values: Sequence[Any], nd: int) -> str:
    """``min–max`` of the values that are there."""
    v = [x for x in values if x is not None]
    return f"{num(min(v, default=None), nd)}–{num(max(v, default=None), nd)}"


def judge(run: Row, readings: list[Row], tol: Tolerances) -> Row:
    """Verdicts of a run: per leg and overall on the fused readings where there are any
    and the raw ones where a stretch has none (docs/readings.md; ``judged``: those
    rows, each with its ``verdict``); every raw reading gets its own ``verdict`` too
    (the CSV export's, for traceability)."""
    for r in readings:
        r["verdict"] = reading_verdict(tol, r["gap_mm"], r["flush_mm"])
    judged = judged_readings(readings)
    for r in judged:
        r["verdict"] = reading_verdict(tol, r["gap_mm"], r["flush_mm"])
    legs = leg_verdicts(tol, judged)
    completed = run.get("ended") == "finished"
    return {
        "verdict": run_verdict(legs, completed=completed),
        "legs": legs,
        "completed": completed,
        "readings": len(judged),
        "raw_readings": len(readings),
        "fused": sum(r["kind"] == "fused" for r in judged),
        "out": sum(r["verdict"] == "out" for r in judged),
        "unknown": sum(r["verdict"] == "unknown" for r in judged),
        "judged": judged,
    }


def _exceed(tol: Tolerances, r: Row) -> float:
    """How far a reading is beyond its tolerance, in units of the tolerance (>0 out)."""
    half_gap = 0.5 * (tol.gap_max_mm - tol.gap_min_mm)
    e = -math.inf
    if r["gap_mm"] is not None:
        e = max(e, (tol.gap_min_mm - r["gap_mm"]) / half_gap, (r["gap_mm"] - tol.gap_max_mm) / half_gap)
    if r["flush_mm"] is not None:
        e = max(e, (abs(r["flush_mm"]) - tol.flush_max_abs_mm) / tol.flush_max_abs_mm)
    return e


def worst_readings(tol: Tolerances, readings: list[Row], n: int = 15) -> list[Row]:
    """The ``n`` readings nearest to (or furthest beyond) their tolerance."""
    return sorted(readings, key=lambda r: -_exceed(tol, r))[:n]


def leg_label(key: tuple[int | None, int | None]) -> str:
    seam, leg = key
    if leg is None:
        return "off seam"
    return f"leg {leg}" if seam in (None, 0) else f"seam {seam} leg {leg}"


@cache
def _environment() -> Any:
    return page_environment("seamtrack.records", filters={"fmt": _span})


def _stats(summary: Row) -> Row | None:
    st = summary.get("straight") or {}
    meas = summary.get("measured") or {}
    rows = [
        {"name": name, "max": d["max"], "rms": d.get("rms"), "mean": d.get("mean"), "unit": unit}
        for name, d, unit in (
            ("true position error at the image centre (x = b)", st.get("position_error_mm"), "mm"),
            ("true position error at O", st.get("position_error_at_o_mm"), "mm"),
            ("true angle error", st.get("angle_error_deg"), "°"),
            ("measured |l|", meas.get("position_mm"), "mm"),
            ("measured |θ − 90°|", meas.get("angle_deg"), "°"),
        )
        if d and d.get("max") is not None
    ]
    return {"images": st.get("images"), "of": summary.get("images"), "rows": rows} if rows else None


def _charts(run: Row, images: list[Row], readings: list[Row], tol: Tolerances) -> dict[str, Any]:
    import markupsafe

    from seamtrack import charts
    from seamtrack.records.process import process_chart

    drawn = (
        charts.seam_map(images, readings, seams=run.get("seam_polylines") or ()),
        charts.gap_flush(
            readings,
            gap_band_mm=(tol.gap_min_mm, tol.gap_max_mm),
            flush_band_mm=(-tol.flush_max_abs_mm, tol.flush_max_abs_mm),
        ),
        charts.tracking(images),
        process_chart(
            readings,
            gap_band_mm=(tol.gap_min_mm, tol.gap_max_mm),
            flush_band_mm=(-tol.flush_max_abs_mm, tol.flush_max_abs_mm),
        ),
    )
    # the SVG is matplotlib's own, made safe by construction (no text of ours but escaped titles)
    return {c.name: markupsafe.Markup(c.svg()) for c in drawn}


def trace_rows(run: Row) -> list[tuple[str, str, bool]]:
    """The run's traceability (seamtrack.traceability) as (label, value, warn) rows; runs recorded
    before it was kept show "not recorded"."""

    def v(key: str) -> str:
        return "–" if run.get(key) is None else str(run[key])

    expired = run.get("calibration_expired")
    sha = run.get("calibration_sha256")
    cal = (
        "not recorded"
        if sha is None
        else f"head file SHA-256 {sha}; calibrated {v('calibration_date')}, valid until {v('calibration_valid_until')}"
        + (" — EXPIRED when the run was made" if expired else "" if expired is not None else " (no expiry stated)")
    )
    return [
        ("part", v("part_id"), False),
        ("seam", v("seam_id"), False),
        ("operator", v("operator"), False),
        ("robot", f"{run.get('robot') or '–'}, serial {v('robot_serial')}", False),
        ("sensor head", f"{run.get('sensor_name') or '–'}, serial {v('sensor_serial')}", False),
        ("calibration", cal, bool(expired)),
        ("software", f"seamtrack {run['software_version']}", False),
    ]


def _performance(readings: list[Row], tol: Tolerances) -> list[Row]:
    """Pp/Ppk of the run's gap and flush readings along the seam (records.process)."""
    from seamtrack.records.process import performance

    return [
        {"name": q, **performance([r[f"{q}_mm"] for r in readings], lo, hi), "lsl": lo, "usl": hi}
        for q, lo, hi in (
            ("gap", tol.gap_min_mm, tol.gap_max_mm),
            ("flush", -tol.flush_max_abs_mm, tol.flush_max_abs_mm),
        )
    ]


def build_report(run: Row, images: list[Row], readings: list[Row], tol: Tolerances, *, db_path: str = "") -> str:
    """The report's HTML (one self-contained document)."""
    j = judge(run, readings, tol)
    verdict = j["verdict"]
    legs = j["legs"]
    n_fail = sum(d["verdict"] == "fail" for d in legs.values())
    summary = run.get("summary") or {}
    why = {
        "pass": "every leg measured and within tolerance, and the run went once round",
        "fail": f"{j['out']} reading{'s' if j['out'] != 1 else ''} out of tolerance on {n_fail} "
        f"leg{'s' if n_fail != 1 else ''}",
        "incomplete": "no reading out of tolerance, but "
        + (
            f"the run did not finish ({run.get('state')}: {run.get('reason') or 'no reason recorded'})"
            if not j["completed"]
            else "some legs have too few readings to vouch for them"
        ),
    }[verdict]
    leg_rows = []
    judged = j["judged"]
    for key, d in legs.items():
        rs = [r for r in judged if (r.get("seam"), r["leg"]) == key]
        leg_rows.append(
            {
                **d,
                "label": leg_label(key),
                "gap": [r["gap_mm"] for r in rs],
                "flush": [r["flush_mm"] for r in rs],
                "s": [r["s_mm"] for r in rs],
            }
        )
    worst = [
        {
            **r,
            "leg_label": leg_label((r.get("seam"), r["leg"])),
            "x_mm": r["world_x_mm"] if r["world_x_mm"] is not None else r["odom_x_mm"],
            "y_mm": r["world_y_mm"] if r["world_y_mm"] is not None else r["odom_y_mm"],
        }
        for r in worst_readings(tol, judged)
    ]
    cases: dict[str, int] = {}
    for i in images:
        cases[i["case"]] = cases.get(i["case"], 0) + 1
    vis = [i["vision_ms"] for i in images if i["vision_ms"] is not None]
    meta = [
        ("run id", run["id"]),
        ("started (UTC)", run["started_utc"]),
        ("ended (UTC)", run["ended_utc"] or "–"),
        ("how it ended", f"{run['state']}: {run.get('reason') or ''}"),
        ("world / site", run.get("world") or run.get("site")),
        ("robot", run.get("robot")),
        ("controller", run["controller"]),
        ("simulation", f"noise {run['noise']}, seed {run['seed']}" if run["simulated"] else "no (hardware)"),
        ("sensor head", run.get("sensor_name")),
        ("software", f"seamtrack {run['software_version']}"),
        ("host", run.get("host")),
        ("tolerances", tol.describe()),
        ("database", db_path),
        ("log (MCAP)", run.get("mcap_path") or "–"),
        ("images / readings", f"{run['n_images']} / {run['n_readings']}"),
    ]
    cover = summary.get("coverage") or None
    page = (
        _environment()
        .get_template("report.html.j2")
        .render(
            title=f"Seam inspection — run {run['id']} — {run.get('world') or run.get('site') or 'robot'}",
            run=run,
            verdict=verdict,
            why=why,
            judged=j,
            legs=leg_rows,
            tolerances=tol.describe(),
            coverage=cover if cover and cover.get("fraction") is not None else None,
            odom_legs=bool(readings) and readings[0]["leg_source"] == "odom",
            charts=_charts(run, images, readings, tol),
            worst=worst,
            stats=_stats(summary),
            images={
                "count": len(images),
                "cases": ", ".join(f"{v} {k}" for k, v in sorted(cases.items())),
                "searches": sum(i["search"] for i in images),
                "vision_ms": float(np.median(vis)) if vis else None,
            },
            corners=summary.get("corners"),
            meta=meta,
            trace=trace_rows(run),
            performance=_performance(readings, tol),
            robot_config=json.dumps(run["robot_config"], indent=1) if run.get("robot_config") else None,
        )
    )
    return str(page)
