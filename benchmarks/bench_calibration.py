"""Calibration from simulated ChArUco sets against the true head that rendered them.

Usage::

    python benchmarks/bench_calibration.py [--seeds 1-10] [--noise realistic] [--work DIR]
                                           [--vision-frames N] [--missions 1-5]

Prints one JSON object. For each seed, ``seamtrack calibrate simulate`` makes a
complete set (a head built off the drawing by the build tolerances of
sim/targets.py, the plate rendered by ray casting at 3x3 sub-pixels with the
renderer's optics and noise, the mount moves made by the simulated slipping
base), and the set is calibrated as ``seamtrack calibrate all`` does it. The
result is judged against the TRUE head expressed in the frame whose x axis is
the direction that robot drives in when told to go straight (its rollers'
creep, ``SlipPlant.drive_direction``; ``true_head_drive_frame.toml``): what
tracking works in, what a mission's truth turns by, and what the calibration
defines the yaw against. The set's own drives scatter about that direction by
their random slip; that scatter is an error of the calibration here, to be
covered by its stated uncertainty:

- ``mapping_mm``: the pixel -> skin mapping of each stripe over the whole
  image and the +-2.5 mm height window (seamtrack.calibration.compare), p95
  and max; bounds 0.02 mm (p95) and 0.04 mm (max), per seed. Beside it
  ``mapping_yaw_removed_mm``: the same with the calibrated head turned about O
  by its own yaw error (the sensor's geometry alone: the yaw has its own bound);
- ``yaw_vs_drive_deg``: the mount's yaw against the robot's driving direction;
  bound 0.05 deg; beside it the set's own drive direction (``set_drive_...``:
  the body-frame path of its true poses, and the chord of the path, which a
  heading that wanders while driving turns);
- every parameter's error beside its reported standard deviation, and the
  fraction of (seed, parameter) pairs the 2-sigma interval covers (about
  95 % is what a true uncertainty gives), overall and per group (camera,
  mount, lasers). Parameters the set does not fit (k3, held at the drawing's
  value) are left out of the coverage.

``--vision-frames`` N > 0: on each seed, N single-seam frames of the built-in
``straight`` and ``curve`` worlds rendered with the TRUE head are measured with
the calibrated, the true and the drawing's (nominal) head: offset at x = b,
gap and flush errors against the truth, p95 of each.

``--missions`` SEEDS: ``seamtrack run``'s continuous tracker on paper-sawtooth,
with the calibrated head of that seed as --sensor, the simulated robot the
same one the set was made with (same seed: same wheel slip), rendered with the
true head: the straight-run figures (at b, at O, angle), corners and coverage
against the README's bounds (slow: a few minutes a run). The calibrated head
says ``frame = "driving"``, so the run's truth is in the frame turned about O
by that robot's creep (seamtrack.evaluate's docstring says why).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from seamtrack.calibration.compare import compare_heads
from seamtrack.calibration.dataset import load_set
from seamtrack.calibration.pipeline import calibrate, head_parameters, measure_set
from seamtrack.robot.config import load_robot_config
from seamtrack.sensor import reference_head
from seamtrack.sensor.config import load_sensor_config
from seamtrack.sim.calibration_set import simulate_set
from seamtrack.sim.truth import head_in_drive_frame

MAPPING_P95_MM, MAPPING_MAX_MM = 0.02, 0.04
#: The README's straight-run bounds for the continuous tracker on the reference piece.
README_TRACKING_BOUNDS = {
    "position_max_mm": 1.0,
    "position_rms_mm": 0.3,
    "angle_max_deg": 0.5,
    "angle_rms_deg": 0.2,
    "coverage": 0.97,
}
YAW_MAX_DEG = 0.05
NOT_FITTED = ("camera.dist[4]",)  # k3: held at the drawing's value


def _seeds(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


#: Parameter groups for the coverage table (head-file name prefixes).
GROUPS = {"camera": ("camera.",), "mount": ("mount.",), "lasers": ("laser.",)}


def coverage_by_group(per_param: dict) -> dict:
    """Of the (seed, parameter) pairs of each group, how many the 2-sigma interval covers."""
    out = {}
    for g, prefixes in GROUPS.items():
        rows = [v for k, v in per_param.items() if k.startswith(prefixes)]
        hit, n = sum(r["covered_2sigma"] for r in rows), sum(r["n"] for r in rows)
        out[g] = {"covered": hit, "n": n, "fraction": hit / n if n else None}
    return out


def calibrate_seed(seed: int, noise: str, work: Path) -> dict:
    folder = work / f"set-{noise}-s{seed}"
    t0 = time.perf_counter()
    if not (folder / "set.toml").is_file():
        simulate_set(folder, nominal=reference_head(), robot=load_robot_config(None), seed=seed, noise=noise)
    t_sim = time.perf_counter() - t0
    t0 = time.perf_counter()
    m = measure_set(load_set(folder), reference_head())
    cal = calibrate(m)
    t_cal = time.perf_counter() - t0
    truth = json.loads((folder / "truth.json").read_text())
    true_drive = load_sensor_config(folder / "true_head_drive_frame.toml")
    diff = compare_heads(cal.head, true_drive)
    # the sensor's geometry alone: the calibrated head turned about O by its own yaw error
    yaw_err = math.radians(head_parameters(cal.head)["mount.yaw_deg"] - head_parameters(true_drive)["mount.yaw_deg"])
    geometry_only = compare_heads(replace(head_in_drive_frame(cal.head, yaw_err), base_frame="driving"), true_drive)
    tp = head_parameters(true_drive)
    params = {k: {"value": v, "error": v - tp[k], "std": cal.std.get(k)} for k, v in cal.params.items()}
    covered = [
        abs(p["error"]) <= 2 * p["std"] for k, p in params.items() if k not in NOT_FITTED and p["std"] is not None
    ]
    return {
        "seed": seed,
        "folder": str(folder),
        "calibrated_head": cal.head,
        "true_head": true_drive,
        "result": {
            "seed": seed,
            "mapping_mm": diff.to_json()["mapping_mm"],
            "mapping_yaw_removed_mm": geometry_only.to_json()["mapping_mm"],
            "by_laser_mm": diff.by_laser,
            "theta_max_deg": diff.theta_max_deg,
            "offset_max_mm": diff.offset_max_mm,
            # against the robot's own driving direction (its rollers' creep; what a mission's
            # truth turns by): the set's drives scatter about it by their random slip
            "yaw_vs_drive_deg": params["mount.yaw_deg"]["error"],
            "drive_direction_deg": truth["drive_direction_deg"],
            "set_drive_direction_deg": truth["set_drive_direction_deg"],
            "set_drive_chord_deg": truth["set_drive_chord_deg"],
            "yaw_std_deg": params["mount.yaw_deg"]["std"],
            "nominal_mapping_mm": compare_heads(reference_head(), true_drive).to_json()["mapping_mm"],
            "params": params,
            "covered_2sigma": int(sum(covered)),
            "n_params": len(covered),
            "views_rejected": len(cal.camera.rejected),
            "intrinsic_rms_px": cal.camera.rms_px,
            "jackknife_replicates": cal.n_replicates,
            "wall_s": {"simulate": round(t_sim, 1), "calibrate": round(t_cal, 1)},
        },
    }


def vision_section(runs: list[dict], frames: int, noise: str) -> dict:
    """Offset / gap / flush errors measured with the calibrated, true and nominal heads."""
    sys.path.insert(0, str(Path(__file__).parent))
    from bench_vision import declared_edge_break, match, single_poses
    from seamtrack.sim.render import Renderer
    from seamtrack.sim.truth import truth_at
    from seamtrack.sim.world_file import load_world
    from seamtrack.vision import measure

    worlds = {n: load_world(n) for n in ("straight", "curve")}
    errs = {h: {"offset": [], "gap": [], "flush": []} for h in ("calibrated", "true", "nominal")}
    for run in runs:
        rng = np.random.default_rng([run["seed"], 0x715])
        heads = {"calibrated": run["calibrated_head"], "true": run["true_head"], "nominal": reference_head()}
        true = run["true_head"]
        for _wname, world in worlds.items():
            edge = declared_edge_break(world)
            for k, pose in enumerate(single_poses(world, rng, frames)):
                img = Renderer(world, true, noise, seed=run["seed"] * 1000 + k, true_head=true).render(pose)
                tr = truth_at(world, true, pose)
                if tr.case != "single" or len(tr.seams) != 1:
                    continue
                ts = tr.seams[0]
                for name, head in heads.items():
                    ms = match(measure(img, head, edge_break=edge), ts)
                    if ms is None:
                        continue
                    if ms.theta is not None:
                        errs[name]["offset"].append(ms.offset_at(true.image_centre_x_mm) - ts.offset_mm)
                    for tc in ts.crossings:
                        cs = [c for c in ms.crossings if c.stripe == tc.stripe]
                        if cs:
                            c = min(cs, key=lambda c: abs(c.y_mm - tc.y_mm))
                            errs[name]["flush"].append(c.flush_mm - tc.flush_mm)
                            if c.gap_mm is not None:
                                errs[name]["gap"].append(c.gap_mm - tc.gap_mm)

    def p95(a):
        return round(float(np.percentile(np.abs(a), 95)), 4) if a else None

    out = {h: {k: {"p95": p95(v), "n": len(v)} for k, v in e.items()} for h, e in errs.items()}
    ratio = {}
    for k in ("offset", "gap", "flush"):
        c, t, n = out["calibrated"][k]["p95"], out["true"][k]["p95"], out["nominal"][k]["p95"]
        ratio[k] = {
            "calibrated_over_true": round(c / t, 3) if c and t else None,
            "nominal_over_calibrated": round(n / c, 1) if c and n else None,
            "within_10_percent": bool(c is not None and t is not None and c <= 1.1 * t),
        }
    out["ratios"] = ratio
    return out


def mission_section(runs: list[dict], seeds: list[int], noise: str, work: Path) -> dict:
    import functools

    from seamtrack.assembly import RunSpec, declared_edge_break, make_controller, mission_params
    from seamtrack.mission import run_mission
    from seamtrack.sensor.head_file import head_toml
    from seamtrack.sim.rig import build_sim_rig
    from seamtrack.sim.world_file import load_world
    from seamtrack.summary import RunMeta, summarize
    from seamtrack.vision.measure import measure

    world = load_world("paper-sawtooth")
    robot = load_robot_config(None)
    out = []
    by_seed = {r["seed"]: r for r in runs}
    for seed in seeds:
        run = by_seed.get(seed)
        if run is None:
            continue
        folder = Path(run["folder"])
        head_path = folder / "calibrated_head.toml"
        head_path.write_text(head_toml(run["calibrated_head"]), encoding="utf-8")
        head = load_sensor_config(head_path)  # exactly what `seamtrack run --sensor` reads
        true_body = load_sensor_config(folder / "true_head.toml")
        t0 = time.perf_counter()
        # as `seamtrack run --sensor HEAD.toml --controller continuous` runs it (assembly.run), but
        # rendered through this robot's TRUE head instead of the profile's residuals about HEAD
        spec = RunSpec(world=world.name, controller="continuous", noise=noise, seed=seed)
        measure_fn = functools.partial(measure, edge_break=declared_edge_break(world))
        with build_sim_rig(world, head, robot, noise=noise, seed=seed, link="direct", true_head=true_body) as rig:
            ctl = make_controller("continuous", head, True, robot.limits, odometry=robot.odometry)
            result = run_mission(
                rig.camera,
                rig.base,
                ctl,
                head,
                params=mission_params(spec),
                observer=rig.observer,
                measure_fn=measure_fn,
            )
        s = summarize(result, RunMeta(world.name, "continuous", noise, seed, head.image_centre_x_mm), world)
        st = s["straight"]
        out.append(
            {
                "seed": seed,
                "completed": s["completed"],
                "ended": s["ended"],
                "head_frame": head.base_frame,
                "corners": s.get("corners"),
                "coverage": (s.get("coverage") or {}).get("fraction"),
                "position_error_mm": st["position_error_mm"],
                "position_error_at_o_mm": st["position_error_at_o_mm"],
                "angle_error_deg": st["angle_error_deg"],
                "gap_error_p95_mm": s.get("gap_error_mm", {}).get("p95"),
                "flush_error_p95_mm": s.get("flush_error_mm", {}).get("p95"),
                "wall_s": round(time.perf_counter() - t0, 1),
            }
        )
        print(json.dumps({"mission": out[-1]}, default=float), file=sys.stderr, flush=True)
    b = README_TRACKING_BOUNDS

    def within(r: dict) -> bool:
        pe, po, ae = r["position_error_mm"], r["position_error_at_o_mm"], r["angle_error_deg"]
        c = r["corners"] or {}
        return bool(
            r["completed"]
            and c.get("passed") == c.get("total")
            and (r["coverage"] or 0.0) >= b["coverage"]
            and all(v is not None for v in (pe["max"], po["max"], ae["max"]))
            and pe["max"] <= b["position_max_mm"]
            and pe["rms"] <= b["position_rms_mm"]
            and po["max"] <= b["position_max_mm"]
            and po["rms"] <= b["position_rms_mm"]
            and ae["max"] <= b["angle_max_deg"]
            and ae["rms"] <= b["angle_rms_deg"]
        )

    for r in out:
        r["within_readme_bounds"] = within(r)
    return {"bounds": b, "runs": out, "all_within": all(r["within_readme_bounds"] for r in out)}


def summarize(res: list[dict], noise: str) -> dict:
    """The benchmark's JSON from the per-seed results (``calibrate_seed(...)["result"]``)."""
    p95s = [r["mapping_mm"]["p95"] for r in res]
    maxes = [r["mapping_mm"]["max"] for r in res]
    yaws = [abs(r["yaw_vs_drive_deg"]) for r in res]
    covered = sum(r["covered_2sigma"] for r in res)
    n_par = sum(r["n_params"] for r in res)
    per_param = {}
    for k in res[0]["params"]:
        if k in NOT_FITTED:
            continue
        e = np.array([r["params"][k]["error"] for r in res])
        sd = np.array([r["params"][k]["std"] or np.nan for r in res])
        per_param[k] = {
            "rms_error": float(np.sqrt(np.mean(e**2))),
            "mean_std": float(np.nanmean(sd)),
            "covered_2sigma": int(np.sum(np.abs(e) <= 2 * sd)),
            "n": len(e),
        }
    out = {
        "benchmark": "calibration",
        "noise": noise,
        "seeds": [r["seed"] for r in res],
        "bounds": {"mapping_p95_mm": MAPPING_P95_MM, "mapping_max_mm": MAPPING_MAX_MM, "yaw_vs_drive_deg": YAW_MAX_DEG},
        "summary": {
            "mapping_p95_mm": {"worst": max(p95s), "median": float(np.median(p95s))},
            "mapping_max_mm": {"worst": max(maxes), "median": float(np.median(maxes))},
            "yaw_vs_drive_deg": {"worst": max(yaws), "median": float(np.median(yaws))},
            "mapping_yaw_removed_p95_mm": {"worst": max(r["mapping_yaw_removed_mm"]["p95"] for r in res)},
            "mapping_yaw_removed_max_mm": {"worst": max(r["mapping_yaw_removed_mm"]["max"] for r in res)},
            "seeds_within_mapping_bounds": int(
                sum(p <= MAPPING_P95_MM and m <= MAPPING_MAX_MM for p, m in zip(p95s, maxes, strict=False))
            ),
            "seeds_within_yaw_bound": int(sum(y <= YAW_MAX_DEG for y in yaws)),
            "coverage_2sigma": covered / n_par if n_par else None,
            "pass": bool(max(p95s) <= MAPPING_P95_MM and max(maxes) <= MAPPING_MAX_MM and max(yaws) <= YAW_MAX_DEG),
        },
        "coverage_by_group": coverage_by_group(per_param),
        "per_parameter": per_param,
        "per_seed": res,
    }
    return out


def merge(paths: list[str]) -> dict:
    """One JSON from several runs' outputs over different seeds (run in pieces): their per-seed
    results, summarized again; each run's vision and mission sections kept under its file name."""
    docs = [json.loads(Path(p).read_text()) for p in paths]
    res = sorted((r for d in docs for r in d["per_seed"]), key=lambda r: r["seed"])
    seeds = [r["seed"] for r in res]
    if len(set(seeds)) != len(seeds):
        raise SystemExit(f"error: the runs share seeds ({seeds}): merge runs over different seeds")
    out = summarize(res, docs[0]["noise"])
    for p, d in zip(paths, docs, strict=True):
        for key in ("vision", "missions"):
            if key in d:
                out.setdefault(key + "_by_run", {})[Path(p).name] = d[key]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1-10")
    ap.add_argument("--noise", default="realistic", choices=("ideal", "realistic", "harsh"))
    ap.add_argument("--work", default="benchmarks/.calibration-sets", help="Where the simulated sets are kept.")
    ap.add_argument("--vision-frames", type=int, default=0)
    ap.add_argument("--missions", default="", help="Seeds of missions with the calibrated head, e.g. 1-5.")
    ap.add_argument("--merge", nargs="+", metavar="JSON", help="Merge outputs of runs over other seeds; no run.")
    args = ap.parse_args(argv)
    if args.merge:
        print(json.dumps(merge(args.merge), indent=1, default=float))
        return 0
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    runs = []
    for seed in _seeds(args.seeds):
        runs.append(calibrate_seed(seed, args.noise, work))
        r = runs[-1]["result"]  # each seed's headline on stderr as it is done (a long run keeps what it did)
        print(
            json.dumps(
                {
                    "seed": seed,
                    "mapping_mm": r["mapping_mm"],
                    "yaw_vs_drive_deg": r["yaw_vs_drive_deg"],
                    "covered_2sigma": [r["covered_2sigma"], r["n_params"]],
                }
            ),
            file=sys.stderr,
            flush=True,
        )
    res = [r["result"] for r in runs]
    out = summarize(res, args.noise)
    for key, want, section in (
        ("vision", args.vision_frames > 0, lambda: vision_section(runs, args.vision_frames, args.noise)),
        ("missions", bool(args.missions), lambda: mission_section(runs, _seeds(args.missions), args.noise, work)),
    ):
        if want:
            try:
                out[key] = section()
            except Exception as exc:  # noqa: BLE001 - the calibration figures above must not be lost
                out[key] = {"error": f"{type(exc).__name__}: {exc}"}
    print(json.dumps(out, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
