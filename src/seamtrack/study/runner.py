"""Running a gauge study: every operator's trials through the run assembly, on a campaign engine,
then each station's readings into the crossed gage R&R (study.analysis).

Each trial is one run (``seamtrack.assembly.run``) once along the seam; the
worker (:func:`execute_trial`, shipped to a campaign engine like a campaign's
runs) finds every station again from the run's own readings
(study.stations) and returns plain data: per station the reading, its Type A
standard uncertainty and, in simulation, where on the true seam it lay and
the truth there. The study's folder keeps the operators' head files (each
calibration drawn), ``trials.jsonl`` (one line per run) and ``study.json``.
"""

from __future__ import annotations

import json
import math
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from seamtrack.study.spec import StudySpec

__all__ = ["StudyError", "StudyResult", "execute_trial", "plan_trials", "run_study", "analyse"]


class StudyError(Exception):
    """The study cannot be completed as asked (one line, for the user)."""


def _write_head(path: Path, head, comment: str) -> str:
    from seamtrack.sensor.head_file import head_toml

    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(head_toml(head, comment=comment), encoding="utf-8")
    return str(path)


def operator_heads(spec: StudySpec, out_dir: Path) -> list[str]:
    """The head file each operator's vision measures with, written into ``out_dir/heads``.

    Calibration operators: the spec's head (the physical one) off by the noise profile's
    calibration residuals drawn with each operator's seed (sim.noise.perturb_head: what a
    careful calibration leaves). Other operators share one such draw (the study's seed).
    """
    from seamtrack.sensor.config import load_sensor_config
    from seamtrack.sim.noise import perturb_head, realize

    nominal = load_sensor_config(spec.sensor_path)
    draws = spec.operators if spec.vary == "calibration" else (spec.seed,) * len(spec.operators)
    out = []
    for name, draw in zip(spec.operator_names, draws, strict=True):
        head = perturb_head(nominal, realize(spec.noise, int(draw)), int(draw))
        fname = f"calibration-{draw}.toml"
        out.append(
            _write_head(
                out_dir / "heads" / fname,
                head,
                f"{name}: the head {spec.sensor_path or 'reference'} as a calibration would leave it:\n"
                f"off by the {spec.noise} profile's calibration residuals, draw {draw} "
                "(seamtrack study).",
            )
        )
    return out


def plan_trials(spec: StudySpec, heads: list[str]) -> list[dict]:
    """One params mapping per run (trial-major), what :func:`execute_trial` takes.

    Every run renders with the same head, the spec's file exactly (``true_head``: the physical head
    of the study); were it left to the run, each run would draw its own calibration error and the
    operators' calibrations would not be what differs between them.
    """
    from seamtrack.sensor.config import default_sensor_path

    true_head = spec.sensor_path if spec.sensor_path is not None else str(default_sensor_path())
    stations = [
        {"name": s.name, "corner": s.corner, "after_mm": s.after_mm, "s_mm": s.s_mm, "true_s_mm": s.true_s_mm}
        for s in spec.stations
    ]
    runs = []
    # trial-major: a study stopped part way has whole trials of every operator (a smaller balanced study)
    for t in range(spec.trials):
        for j, name in enumerate(spec.operator_names):
            p = {
                "operator": j,
                "operator_name": name,
                "trial": t,
                "world": spec.world,
                "controller": spec.controller,
                "noise": spec.noise,
                "seed": spec.run_seed(j, t),
                "vision_head": heads[j],
                "true_head": true_head,
                "tolerances": spec.tolerances_path,
                "max_time_s": spec.max_time_s,
                "max_seam_mm": spec.max_seam_mm,
                "window_mm": spec.window_mm,
                "stations": stations,
                "study": spec.name,
            }
            if spec.vary == "start":
                p["start_offset_mm"], p["start_yaw_deg"] = (float(v) for v in spec.operators[j])
            if spec.vary == "robot":
                p["robot"] = spec.operators[j]
            runs.append(p)
    return runs


def _member_truth(members, truths) -> dict:
    ts = [truths[i] for i in members if truths[i] is not None]
    if not ts:
        return {"true_s_mm": None, "reading_true_gap_mm": None, "reading_true_flush_mm": None}
    return {
        "true_s_mm": float(np.mean([t[0] for t in ts])),
        "reading_true_gap_mm": float(np.mean([t[1] for t in ts])),
        "reading_true_flush_mm": float(np.mean([t[2] for t in ts])),
    }


def station_readings(params: dict, result, world) -> tuple[list[dict], int]:
    """Every station's reading in one run's result (and the number of legs the robot found)."""
    from seamtrack.study.stations import locate_station, split_legs, station_point
    from seamtrack.summary import raw_readings, raw_truths
    from seamtrack.vision.fusion import fuse_readings

    raw = raw_readings(result)
    fused = fuse_readings(raw)
    truths = raw_truths(result, world) if world is not None else [None] * len(raw)
    xy = np.array([[r.x_mm, r.y_mm] for r in raw], dtype=float).reshape(-1, 2)
    legs = split_legs(xy, [r.direction for r in raw])
    start_xy = result.records[0].odometry.pose.xy if result.records else (0.0, 0.0)
    out = []
    for st in params["stations"]:
        row: dict = {"station": st["name"]}
        if st["s_mm"] is not None:  # simulation: the point on the true seam, found by the truth
            seam = world.seams[0]
            length = seam.length
            best = None
            for f in fused:
                tr = _member_truth(f.members, truths)["true_s_mm"]
                if tr is None:
                    continue
                d = abs(tr - st["s_mm"])
                d = min(d, length - d) if seam.closed else d
                if d <= params["window_mm"] and (best is None or d < best[0]):
                    best = (d, f)
            from seamtrack.study.stations import StationReading, type_a_u

            reading = (
                StationReading(
                    "fused",
                    best[1].gap_mm,
                    best[1].flush_mm,
                    type_a_u(best[1], "gap"),
                    type_a_u(best[1], "flush"),
                    best[1].n,
                    None,
                    best[0],
                    tuple(best[1].members),
                )
                if best is not None
                else StationReading("none", None, None, None, None, 0, None, None, ())
            )
        else:
            found = station_point(legs, st["corner"], st["after_mm"], start_xy)
            if found is None:
                reading = locate_station((math.inf, math.inf), (), raw, [], params["window_mm"])
            else:
                point, k = found
                reading = locate_station(point, legs[k].members, raw, fused, params["window_mm"])
        row.update(
            {
                "kind": reading.kind,
                "gap_mm": reading.gap_mm,
                "flush_mm": reading.flush_mm,
                "gap_u_mm": reading.gap_u_mm,
                "flush_u_mm": reading.flush_u_mm,
                "n": reading.n,
                "point_odom_xy": reading.point_xy,
                "distance_mm": reading.distance_mm,
            }
        )
        if world is not None:
            row.update(_member_truth(reading.members, truths))
        out.append(row)
    return out, len(legs)


def execute_trial(params: dict, base_dir: str) -> dict:
    """One study run: its line (``params``, ``stations``, ``summary``, or ``error``). Module-level, so
    that a campaign engine's workers can take it."""
    from seamtrack.assembly import RunSpec, run
    from seamtrack.campaign.execute import Interrupted

    t0 = time.perf_counter()
    line: dict = {"params": {k: v for k, v in params.items() if k != "stations"}}
    try:
        spec = RunSpec(
            world=params["world"],
            controller=params["controller"],
            noise=params["noise"],
            seed=int(params["seed"]),
            sensor_path=params["vision_head"],
            true_sensor_path=params.get("true_head"),
            robot_path=params.get("robot"),
            start_offset_mm=params.get("start_offset_mm"),
            start_yaw_deg=params.get("start_yaw_deg"),
            max_time_s=params.get("max_time_s"),
            max_seam_mm=params.get("max_seam_mm"),
            tolerances_path=params.get("tolerances"),
            write_folder=False,
            record=False,
            write_log=False,
            operator=params["operator_name"],
            part=params.get("study"),
        )
        outcome = run(spec)
        result: Any = outcome.result
        if result.ended == "interrupted":  # Ctrl-C reached the run: no result (as a campaign's run)
            raise Interrupted(result.reason)
        s = outcome.summary
        line["summary"] = {k: s.get(k) for k in ("ended", "reason", "completed", "images", "sim_time_s", "corners")}
        line["traceability"] = s.get("traceability")
        line["stations"], line["legs_found"] = station_readings(params, result, outcome.world)
    except Interrupted:
        raise
    except Exception as exc:  # noqa: BLE001 - one broken run is reported, not hidden
        line["error"] = f"{type(exc).__name__}: {exc}"
        line["traceback"] = traceback.format_exc(limit=6)
    line["wall_s"] = round(time.perf_counter() - t0, 3)
    return line


@dataclass
class StudyResult:
    spec: StudySpec
    lines: list[dict]
    analysis: dict
    wall_s: float
    out_dir: Path


def _arrays(spec: StudySpec, lines: list[dict], key: str) -> np.ndarray:
    p, o, r = len(spec.stations), len(spec.operators), spec.trials
    x = np.full((p, o, r), np.nan)
    for ln in lines:
        j, t = ln["params"]["operator"], ln["params"]["trial"]
        for i, st in enumerate(ln.get("stations") or []):
            v = st.get(key)
            x[i, j, t] = np.nan if v is None else float(v)
    return x


def capability(values, subgroups_axis_last, lsl: float, usl: float) -> dict:
    """X̄–R limits and Cp/Cpk of one station's readings across runs, shape (subgroups, n):
    σ within from R̄/d2 (the short-term spread of repeated runs), the mean from all."""
    from seamtrack.study.charts import CONTROL_CONSTANTS, D2

    x = np.asarray(values, dtype=float)
    n = x.shape[-1]
    a2, d3, d4 = CONTROL_CONSTANTS[n]
    means = x.mean(axis=-1)
    ranges = x.max(axis=-1) - x.min(axis=-1)
    rbar, grand = float(ranges.mean()), float(means.mean())
    sigma = rbar / D2[n]
    cp = (usl - lsl) / (6 * sigma) if sigma > 0 else math.inf
    cpk = min(usl - grand, grand - lsl) / (3 * sigma) if sigma > 0 else math.inf
    return {
        "means": means.tolist(),
        "ranges": ranges.tolist(),
        "grand_mean_mm": grand,
        "rbar_mm": rbar,
        "xbar_limits_mm": [grand - a2 * rbar, grand + a2 * rbar],
        "r_limits_mm": [d3 * rbar, d4 * rbar],
        "sigma_within_mm": sigma,
        "cp": cp,
        "cpk": cpk,
        "lsl_mm": lsl,
        "usl_mm": usl,
    }


def _spread(name: str, dev: np.ndarray) -> dict:
    d = dev[np.isfinite(dev)]
    return {
        "station": name,
        "sd_mm": float(np.std(d, ddof=1)) if d.size > 1 else None,
        "max_abs_mm": float(np.max(np.abs(d))) if d.size else None,
        "mean_mm": float(np.mean(d)) if d.size else None,
    }


def _gauge_alone(err: np.ndarray, u: np.ndarray) -> dict:
    """The repeatability check on the readings' errors against the truth where each was taken
    (stations x operators x trials), in simulation: the trials' spread of a reading less the
    part's own variation over how far from the station it was read (a station is found again
    within a few mm, and the gap varies along the seam), which is no scatter of the gauge but
    is in the study's EV. ``{}`` where the truth is missing."""
    from seamtrack.study.analysis import repeatability_agreement

    if not np.all(np.isfinite(err)):
        return {}
    within = err - err.mean(axis=2, keepdims=True)
    dof = err.shape[0] * err.shape[1] * (err.shape[2] - 1)
    ev = float(np.sqrt((within**2).sum() / dof)) if dof > 0 else math.nan
    return repeatability_agreement(ev, dof, u[np.isfinite(u)])


def analyse(spec: StudySpec, lines: list[dict]) -> dict:
    """The study's figures, per quantity: gage R&R, bias and linearity, the repeatability check,
    how well each station was found again, and each station's X̄–R and Cp/Cpk across runs."""
    from seamtrack.records.tolerances import load_tolerances
    from seamtrack.study.analysis import analyse_quantity

    errors = [ln for ln in lines if "error" in ln]
    if errors:
        ln = errors[0]
        raise StudyError(
            f"run of {ln['params']['operator_name']}, trial {ln['params']['trial'] + 1} failed: {ln['error']}"
        )
    missing = []
    for ln in lines:
        for st in ln["stations"]:
            if st["gap_mm"] is None or st["flush_mm"] is None:
                missing.append(f"{st['station']} ({ln['params']['operator_name']}, trial {ln['params']['trial'] + 1})")
    if missing:
        raise StudyError(
            f"{len(missing)} station readings missing (no reading within {spec.window_mm:g} mm), "
            f"the first: {missing[0]}; the design must be complete: move the station or widen window_mm"
        )
    tol = load_tolerances(spec.tolerances_path)
    bands = {"gap": (tol.gap_min_mm, tol.gap_max_mm), "flush": (-tol.flush_max_abs_mm, tol.flush_max_abs_mm)}
    truth_s = np.array([s.true_s_mm for s in spec.stations], dtype=float)
    out: dict = {}
    from seamtrack.sim.world_file import load_world

    world = load_world(spec.world)
    seam = world.seams[0]
    true_s_read = _arrays(spec, lines, "true_s_mm")
    for q in ("gap", "flush"):
        x = _arrays(spec, lines, f"{q}_mm")
        u = _arrays(spec, lines, f"{q}_u_mm")
        fn = seam.gap if q == "gap" else seam.flush
        ref = np.array([float(fn(s)) for s in truth_s])
        lo, hi = bands[q]
        study = analyse_quantity(q, x, tolerance_mm=hi - lo, truth=ref, type_a_u_mm=u[np.isfinite(u)])
        d = study.to_dict()
        d["repeatability_check"]["gauge_alone"] = _gauge_alone(x - _arrays(spec, lines, f"reading_true_{q}_mm"), u)
        d["reference_mm"] = ref.tolist()
        d["readings_mm"] = x.tolist()
        d["type_a_u_source"] = (
            "what changes from trial to trial in the fused reading's budget (docs/uncertainty.md): its "
            "Type A part (its members' averaged down, or its stretch's observed spread / sqrt(n) where "
            "that shows more) and the pixels' phase against the dark line's edges"
        )
        d["stations_capability"] = [capability(x[i], None, lo, hi) for i in range(x.shape[0])]
        out[q] = d
    dev = true_s_read - truth_s[:, None, None]
    length = seam.length
    if seam.closed:
        dev = (dev + length / 2) % length - length / 2
    out["refind"] = {
        "what": "the true arc length of the reading taken for each station minus the station's own, over every run",
        "per_station": [_spread(s.name, dev[i]) for i, s in enumerate(spec.stations)],
        "sd_mm": float(np.nanstd(dev - np.nanmean(dev, axis=(1, 2), keepdims=True), ddof=1)),
        "max_abs_mm": float(np.nanmax(np.abs(dev))),
    }
    out["kinds"] = {k: sum(st["kind"] == k for ln in lines for st in ln["stations"]) for k in ("fused", "raw")}
    return out


def _done_before(spec: StudySpec, out_dir: Path) -> list[dict]:
    """The finished runs (no error) of this very spec already in ``out_dir/trials.jsonl``."""
    path = out_dir / "trials.jsonl"
    if not path.exists():
        return []
    old = out_dir / "spec.toml"
    if old.exists() and old.read_text(encoding="utf-8") != spec.text:
        raise StudyError(f"{out_dir} holds another study's runs (its spec.toml differs): --out another folder")
    lines = []
    for text in path.read_text(encoding="utf-8").splitlines():
        try:
            ln = json.loads(text)
        except json.JSONDecodeError:
            continue  # the line a kill cut short: that run is run again
        if "error" not in ln:
            lines.append(ln)
    return lines


def run_study(
    spec: StudySpec,
    out_dir: Path,
    engine_factory: Callable[[], Any],
    *,
    resume: bool = False,
    on_line: Callable[[dict, int, int], None] | None = None,
) -> StudyResult:
    """Run every trial of ``spec`` on the engine (``resume``: only those ``out_dir/trials.jsonl``
    lacks), append each run's line as it finishes, write ``study.json``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    before = _done_before(spec, out_dir) if resume else []
    if not resume and (out_dir / "trials.jsonl").exists():
        raise StudyError(
            f"{out_dir} already holds a study's runs: --resume to go on with them, or --out another folder"
        )
    (out_dir / "spec.toml").write_text(spec.text, encoding="utf-8")
    heads = operator_heads(spec, out_dir)
    done = {(ln["params"]["operator"], ln["params"]["trial"]) for ln in before}
    todo = [p for p in plan_trials(spec, heads) if (p["operator"], p["trial"]) not in done]
    t0 = time.perf_counter()
    lines: list[dict] = list({(ln["params"]["operator"], ln["params"]["trial"]): ln for ln in before}.values())
    if todo:
        engine = engine_factory()
        try:
            with (out_dir / "trials.jsonl").open("a", encoding="utf-8") as fh:
                for line in engine.map_unordered(todo, spec.base_dir, fn=execute_trial):
                    fh.write(json.dumps(line) + "\n")
                    fh.flush()
                    lines.append(line)
                    if on_line is not None:
                        on_line(line, len(lines) - len(before), len(todo))
        finally:
            engine.close(kill=isinstance(sys.exc_info()[1], KeyboardInterrupt))
    wall = time.perf_counter() - t0
    lines.sort(key=lambda ln: (ln["params"]["operator"], ln["params"]["trial"]))
    analysis = analyse(spec, lines)
    result = StudyResult(spec, lines, analysis, wall, out_dir)
    (out_dir / "study.json").write_text(json.dumps(study_json(result), indent=1) + "\n", encoding="utf-8")
    return result


def study_json(result: StudyResult) -> dict:
    """What ``seamtrack study --json`` prints: per quantity the gage R&R's figures, and how the study ran."""
    a = result.analysis
    out = {q: a[q] for q in ("gap", "flush")}
    out["refind"] = a["refind"]
    out["study"] = {
        "name": result.spec.name,
        "stations": len(result.spec.stations),
        "operators": list(result.spec.operator_names),
        "vary": result.spec.vary,
        "trials": result.spec.trials,
        "runs": len(result.lines),
        "wall_s": round(result.wall_s, 1),
        "run_wall_s": round(sum(float(ln.get("wall_s") or 0.0) for ln in result.lines), 1),
        "readings": a["kinds"],
        "out": str(result.out_dir),
    }
    return out
