"""A run's figures: the summary object, the per-image table and the charts.

With simulation truth (each record's :class:`~seamtrack.messages.Truth`) the truth-based
figures are computed through :mod:`seamtrack.evaluate`; without it (hardware,
replay) those fields are ``None``.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from seamtrack.mission import RunResult

__all__ = ["RunMeta", "summarize", "write_run_folder", "image_rows"]


@dataclass(frozen=True)
class RunMeta:
    world: str
    controller: str
    noise: str | None
    seed: int | None
    #: the image centre's x ahead of O (the head's front stripe: SensorHead.image_centre_x_mm), where the
    #: position error is judged; no default, it is the head's, never a number of its own
    b_mm: float


def _deg_stats(st: dict) -> dict:
    return {k: (None if v is None else math.degrees(v)) for k, v in st.items()}


def _evaluations(result: RunResult, world, b_mm: float):
    from seamtrack.evaluate import evaluate_pose

    return [evaluate_pose(world, r.truth.pose, b_mm) if r.truth is not None else None for r in result.records]


def _counted(evals) -> list[bool]:
    """Per record: past the approach (see evaluate.following); False without truth."""
    from seamtrack.evaluate import following

    on = iter(following([e for e in evals if e is not None]))
    return [next(on) if e is not None else False for e in evals]


def _readings(result: RunResult, world):
    """(arc length, measured gap, flush, true gap, flush) of every crossing with a reading."""
    out = []
    for r in result.records:
        if r.truth is None:
            continue
        truth = r.truth
        pose = truth.pose
        for line in r.measurement.seams:
            for c in line.crossings:
                if c.gap_mm is None or c.flush_mm is None:
                    continue
                t = truth.crossing_near(c.stripe, c.y_mm)
                p = pose.apply([c.x_mm, c.y_mm])
                f = world.seam_field(np.array([p[0]], np.float32), np.array([p[1]], np.float32))
                if f.seam[0] < 0 or abs(f.distance[0]) > 5.0:
                    continue
                out.append(
                    (
                        float(f.s[0]),
                        c.gap_mm,
                        c.flush_mm,
                        None if t is None else t.gap_mm,
                        None if t is None else t.flush_mm,
                    )
                )
    return out


def raw_readings(result: RunResult) -> list:
    """Every single-frame crossing reading of a run, placed by the robot's odometry
    (what fusion along the seam takes; no truth needed). The flush is relative to the
    seam's direction of travel (records.travel), as the records store it."""
    from seamtrack.records.travel import travel_signs
    from seamtrack.vision.fusion import RawReading

    out = []
    for r in result.records:
        pose = r.odometry.pose
        signs = travel_signs(r.measurement, r.decision.travel_headings_at(pose))
        for line, sign in zip(r.measurement.seams, signs, strict=True):
            d = None if line.theta is None else math.atan2(math.cos(line.theta), math.sin(line.theta)) + pose.yaw
            for c in line.crossings:
                if c.gap_mm is None or c.flush_mm is None:
                    continue
                p = pose.apply([c.x_mm, c.y_mm])
                out.append(
                    RawReading(
                        r.index, c.stripe, float(p[0]), float(p[1]), c.gap_mm, sign * c.flush_mm, d, c.gap_u, c.flush_u
                    )
                )
    return out


def _fused_section(result: RunResult, world) -> dict:
    """Fused readings of the run (docs/readings.md) and, with truth, their errors."""
    from seamtrack.evaluate import coverage
    from seamtrack.vision.fusion import WINDOW_MM, fuse_readings

    raw = raw_readings(result)
    fused = fuse_readings(raw)
    out = {
        "window_mm": WINDOW_MM,
        "raw_readings": len(raw),
        "fused_readings": len(fused),
        "readings_per_fused": _p95_max([f.n for f in fused])
        | {"mean": float(np.mean([f.n for f in fused])) if fused else None},
        "gap_spread_mm": _p95_max([f.gap_spread_mm for f in fused if f.n > 1]),
        "flush_spread_mm": _p95_max([f.flush_spread_mm for f in fused if f.n > 1]),
    }
    truths = raw_truths(result, world) if world is not None else None
    out["uncertainty"] = uncertainty_section(raw, fused, truths)
    if truths is not None and any(t is not None for t in truths):
        g_err, f_err, s_all = [], [], []
        for f in fused:
            ts = [truths[i] for i in f.members if truths[i] is not None]
            if not ts:
                continue
            g_err.append(f.gap_mm - float(np.mean([t[1] for t in ts])))
            f_err.append(f.flush_mm - float(np.mean([t[2] for t in ts])))
            s_all += [t[0] for t in ts]
        out["gap_error_mm"] = _p95_max(g_err)
        out["flush_error_mm"] = _p95_max(f_err)
        out["coverage"] = coverage(world, s_all) if world.seams else None
    return out


def uncertainty_section(raw: list, fused: list, truths: list | None) -> dict:
    """``summary.json``'s ``uncertainty``: per quantity, the share of readings whose true
    error lies within +-U (``coverage``; None without truth: on the robot), the median U,
    the 95th percentile of |error| (U is not to exceed twice it by much), raw and fused."""
    out: dict = {}
    for q, col in (("gap", 1), ("flush", 2)):

        def figures(pairs: list[tuple[float, float | None]]) -> dict:
            Us = [U for U, _ in pairs]
            errs = [abs(e) for _, e in pairs if e is not None]
            covered = [abs(e) <= U for U, e in pairs if e is not None]
            return {
                "coverage": float(np.mean(covered)) if covered else None,
                "median_U_mm": float(np.median(Us)) if Us else None,
                "p95_abs_error_mm": float(np.percentile(errs, 95)) if errs else None,
                "n": len(Us),
            }

        raw_pairs = []
        for i, r in enumerate(raw):
            u, value = (r.gap_u, r.gap_mm) if q == "gap" else (r.flush_u, r.flush_mm)
            if u is None:
                continue
            t = truths[i] if truths is not None else None
            raw_pairs.append((u.U_mm, None if t is None else value - t[col]))
        fused_pairs = []
        for f in fused:
            U, fvalue = (f.gap_U, f.gap_mm) if q == "gap" else (f.flush_U, f.flush_mm)
            if U is None:
                continue
            ts = [truths[i] for i in f.members if truths[i] is not None] if truths is not None else []
            e = fvalue - float(np.mean([t[col] for t in ts])) if ts else None
            fused_pairs.append((U.U_mm, e))
        out[q] = figures(raw_pairs) | {"fused": figures(fused_pairs)}
    return out


def raw_truths(result: RunResult, world) -> list:
    """Per raw reading (in :func:`raw_readings`' order): (arc length, true gap, true flush) or None;
    the flush relative to the seam's direction of travel, as :func:`raw_readings` gives it."""
    out: list[tuple[float, float | None, float | None] | None] = []
    for r in result.records:
        truth = r.truth
        for line in r.measurement.seams:
            for c in line.crossings:
                if c.gap_mm is None or c.flush_mm is None:
                    continue
                t = truth.crossing_near(c.stripe, c.y_mm) if truth is not None else None
                if truth is None or t is None:
                    out.append(None)
                    continue
                p = truth.pose.apply([c.x_mm, c.y_mm])
                fld = world.seam_field(np.array([p[0]], np.float32), np.array([p[1]], np.float32))
                ok = fld.seam[0] >= 0 and abs(fld.distance[0]) <= 5.0
                flush = t.travel_flush_mm if t.travel_flush_mm is not None else t.flush_mm
                out.append((float(fld.s[0]), t.gap_mm, flush) if ok else None)
    return out


def summarize(result: RunResult, meta: RunMeta, world=None) -> dict:
    """A run's summary: how it ended, its straight-run errors, gap and flush
    errors, coverage and corners (truth-based fields None without a world)."""
    from seamtrack.evaluate import corners_passed, coverage, stats

    cases = [r.measurement.case for r in result.records]
    summary: dict[str, Any] = {
        "world": meta.world,
        "controller": meta.controller,
        "noise": meta.noise,
        "seed": meta.seed,
        "completed": result.completed,
        "lost": result.lost,
        "ended": result.ended,
        "reason": result.reason,
        "images": len(result.records),
        "sim_time_s": result.sim_time_s,
        "wall_time_s": result.wall_time_s,
        "path_mm": result.odometry_path_mm,
        "searches": sum(1 for r in result.records if r.decision.search),
        "cases": cases,
    }
    truth_ok = world is not None and any(r.truth is not None for r in result.records)
    empty3 = {"max": None, "rms": None, "mean": None}
    if truth_ok:
        evals = _evaluations(result, world, meta.b_mm)
        straight = [(r, e) for r, e, c in zip(result.records, evals, _counted(evals), strict=True) if c and e.straight]
        true_xy = np.array([r.truth.pose.xy for r in result.records if r.truth is not None])
        summary["path_mm"] = float(np.linalg.norm(np.diff(true_xy, axis=0), axis=1).sum()) if len(true_xy) > 1 else 0.0
        summary["straight"] = {
            "images": len(straight),
            "position_error_mm": stats(e.position_error_mm for _, e in straight),
            "position_error_at_o_mm": stats(e.position_error_at_o_mm for _, e in straight),
            "angle_error_deg": _deg_stats(stats(e.angle_error for _, e in straight)),
        }
        meas_l, meas_t = [], []
        for r, _ in straight:
            seams = r.measurement.seams
            if seams:
                meas_l.append(seams[0].offset_mm)
                if seams[0].theta is not None:
                    meas_t.append(seams[0].theta - math.pi / 2)
        summary["measured"] = {"position_mm": stats(meas_l), "angle_deg": _deg_stats(stats(meas_t))}
        readings = _readings(result, world)
        gap_err = [m - t for _, m, _, t, _ in readings if t is not None]
        flush_err = [m - t for _, _, m, _, t in readings if t is not None]
        summary["gap_error_mm"] = _p95_max(gap_err)
        summary["flush_error_mm"] = _p95_max(flush_err)
        summary["coverage"] = coverage(world, [s for s, *_ in readings]) if world.seams else None
        summary["corners"] = corners_passed(world, [e for e in evals if e is not None])
        summary["fused"] = _fused_section(result, world)
        summary["uncertainty"] = summary["fused"].pop("uncertainty")
    else:
        summary["straight"] = {
            "images": None,
            "position_error_mm": empty3,
            "position_error_at_o_mm": empty3,
            "angle_error_deg": empty3,
        }
        summary["measured"] = {"position_mm": empty3, "angle_deg": empty3}
        summary["gap_error_mm"] = {"p95": None, "max": None}
        summary["flush_error_mm"] = {"p95": None, "max": None}
        summary["coverage"] = None
        summary["corners"] = None
        summary["fused"] = _fused_section(result, None)
        summary["uncertainty"] = summary["fused"].pop("uncertainty")
    return summary


def _p95_max(values) -> dict:
    v = np.abs(np.asarray(values, dtype=float))
    if v.size == 0:
        return {"p95": None, "max": None}
    return {"p95": float(np.percentile(v, 95)), "max": float(v.max())}


def image_rows(result: RunResult, world=None, *, b_mm: float) -> list[dict]:
    """One row per image: what was measured and done, and (simulation) the truth.

    The fields carry the names and units of the database's images table
    (docs/records.md: one vocabulary for images.csv, the database and the log).
    """
    evals = _evaluations(result, world, b_mm) if world is not None else [None] * len(result.records)
    counted = _counted(evals)
    rows = []
    for r, e, c in zip(result.records, evals, counted, strict=True):
        m = r.measurement
        first = m.seams[0] if m.seams else None
        row = {
            "image_idx": r.index,
            "t_s": round(r.t_s, 4),
            "case": m.case,
            "theta_rad": None if first is None else first.theta,
            "offset_mm": None if first is None else first.offset_mm,
            "offset_at_o_mm": None if first is None else first.offset_at_o_mm,
            "odom_x_mm": r.odometry.pose.x,
            "odom_y_mm": r.odometry.pose.y,
            "odom_yaw_rad": r.odometry.pose.yaw,
            "search": r.decision.search,
            "note": r.decision.note,
            "vision_ms": round(r.vision_ms, 3),
            "control_ms": round(r.control_ms, 3),
        }
        if r.truth is not None:
            pose = r.truth.pose
            row.update({"true_x_mm": pose.x, "true_y_mm": pose.y, "true_yaw_rad": pose.yaw})
        if e is not None:
            row.update(
                {
                    "position_error_mm": e.position_error_mm,
                    "position_error_at_o_mm": e.position_error_at_o_mm,
                    "angle_error_rad": e.angle_error,
                    "straight": e.straight,
                    "following": c,
                    "true_s_mm": e.s_mm,
                }
            )
        rows.append(row)
    return rows


def write_run_folder(
    folder: Path, result: RunResult, summary: dict, world=None, *, b_mm: float, start_pose=None, charts: bool = True
) -> list[Path]:
    """summary.json, images.csv and (``charts``) the charts; returns the files written."""
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    p = folder / "summary.json"
    p.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    written.append(p)
    rows = image_rows(result, world, b_mm=b_mm)
    p = folder / "images.csv"
    keys: list[str] = []
    for row in rows:
        for k in row:
            if k not in keys:
                keys.append(k)
    with p.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    written.append(p)
    p = folder / "fused.csv"  # the fused readings along the seam (docs/readings.md)
    from seamtrack.vision.fusion import fuse_readings

    with p.open("w", newline="", encoding="utf-8") as fh:
        fw = csv.writer(fh)
        fw.writerow(
            [
                "x_odom_mm",
                "y_odom_mm",
                "length_mm",
                "gap_mm",
                "flush_mm",
                "gap_spread_mm",
                "flush_spread_mm",
                "n",
                "frames",
            ]
        )
        raw = raw_readings(result)
        for f in fuse_readings(raw):
            fw.writerow(
                [
                    round(f.x_mm, 3),
                    round(f.y_mm, 3),
                    round(f.length_mm, 3),
                    round(f.gap_mm, 4),
                    round(f.flush_mm, 4),
                    round(f.gap_spread_mm, 4),
                    round(f.flush_spread_mm, 4),
                    f.n,
                    " ".join(str(raw[i].frame) for i in f.members),
                ]
            )
    written.append(p)
    if not charts:
        return written
    written += _draw_charts(folder, result, rows, world, start_pose)
    return written


def _seam_xy(seam, step_mm: float = 2.0) -> np.ndarray:
    s = np.arange(0.0, seam.length + step_mm, step_mm)
    return np.array([seam.point_at(min(v, seam.length)) for v in s])


def _draw_charts(folder: Path, result: RunResult, rows: list[dict], world, start_pose) -> list[Path]:
    """map.png, errors.png (tracking, per image) and gap_flush.png: the charts the report embeds too."""
    from seamtrack import charts

    seams = [_seam_xy(seam) for seam in world.seams] if world is not None else []
    corners = [c for seam in world.seams for _, c, _ in seam.corners] if world is not None else []
    readings = [
        {"s_mm": s, "gap_mm": g, "flush_mm": f, "true_gap_mm": tg, "true_flush_mm": tf}
        for s, g, f, tg, tf in (_readings(result, world) if world is not None else [])
    ]
    drawn = [
        (
            "map.png",
            charts.seam_map(
                rows,
                seams=seams,
                corners=corners,
                start_pose=start_pose,
                title=f"{result.controller}: {len(rows)} images, ended {result.ended}",
            ),
        ),
        ("errors.png", charts.tracking(rows)),
    ]
    if readings:
        drawn.append(("gap_flush.png", charts.gap_flush(readings)))
    return [chart.save_png(folder / name) for name, chart in drawn]
