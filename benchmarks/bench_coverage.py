"""Are the readings' uncertainties true? Coverage of +-U against the simulator's truth.

Usage::

    python benchmarks/bench_coverage.py [--seeds N] [--seam-mm L] [--worlds W,...]
        [--noises realistic,harsh] [--controllers continuous,stepwise] [--workers 1]
        [--out FILE.json] [--resume | --no-run]

Prints one JSON object (and writes it to ``--out``). Each run's result is
appended to ``FILE.runs.jsonl`` beside it the moment the run finishes (one
line, flushed to disk), so a run cut off at any moment loses only the runs in
flight; ``--resume`` reads that file and runs only what is missing (a run is
known by its world, noise, controller, seed and seam length; a torn last line
is run again); ``--no-run`` prints the table of the runs the file holds,
running nothing (each cell on the seeds it has: ``seeds`` per cell,
``runs_missing`` in all). Without either an existing, non-empty runs file is
an error rather than overwritten. Each run is a mission in simulation (``assembly.run``)
on a world with seams, a noise profile and a controller, for ``--seam-mm`` of
seam (``max_seam_mm``: O truly advanced that far), one seed each. A seed
draws everything of its run: the image noise, the wheels' slip and the
calibration's residual errors (``sim.noise.perturb_head``: drawn once per
seed, so all readings of a run share them). The head the vision uses states
those residuals' distribution as its ``[uncertainty]`` table
(``sim.noise.calibration_uncertainty``: a head drawn from its stated
uncertainty, not calibrated from a simulated set: what is tested is the
propagation of a stated calibration uncertainty to the readings; whether a
calibration's stated uncertainty is itself true is the calibration's own
benchmark, bench_calibration). The part is as built, not as drawn: each
seam's edge break is drawn once per seed within the drawing's size tolerance
(:func:`as_built_world`; stratified across the seeds: :func:`stratified_uniform`),
while the vision is told the drawing's nominal break, so the budget's edge-break
term meets the error it stands for.

Per cell (world x noise x controller) and pooled, raw (single-frame) and fused
readings, for gap and flush: the coverage (share of readings whose true error
lies within +-U), its 95 % confidence interval, the median U and the 95th
percentile of |error|. The readings of one run are not independent (they
share the calibration's draw), so the interval is a cluster bootstrap over
seeds: the seeds of a cell (or of all cells, for the pooled figure, resampled
within each cell) drawn with replacement, 2000 times, the coverage recomputed
from the readings of the seeds drawn; the 2.5 and 97.5 percentiles.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import re
import sys
import tempfile
import time
import zlib
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

WORLDS = ("paper-sawtooth", "straight", "curve", "curved-skin")


def as_built_world(world: str, seed: int, folder: Path) -> tuple[Path, str, list[float]]:
    """The part as made, not as drawn: a copy of the built-in ``world``'s file whose seams'
    edge breaks are each drawn (once per world and seed) uniformly within the drawing's size
    tolerance (``EdgeBreak.size_tolerance_mm``: half the size where none is given),
    stratified across the seeds (:func:`stratified_uniform`);
    the drawing's break (what the vision is told) and the drawn sizes.

    The budget's edge-break term is the gap's error from a break made anywhere within
    its tolerance; a simulated part made exactly to its nominal size would never show
    that error, and the coverage of +-U would then not test the term at all.
    """
    from importlib import resources

    from seamtrack.assembly import declared_edge_break
    from seamtrack.sim.world_file import load_world

    declared = declared_edge_break(load_world(world))
    text = resources.files("seamtrack").joinpath(f"data/worlds/{world}.toml").read_text(encoding="utf-8")
    # each world a part of its own: the draw is the world's and the seed's (the noise profiles
    # and controllers of one seed measure the same part)
    drawn: list[float] = []
    position = iter(stratified_uniform(world, seed, 8))

    def draw(m: re.Match) -> str:
        size = float(m.group(2))
        tol = 0.5 * size if declared is None else declared.size_tolerance_mm
        drawn.append(size + tol * (2.0 * next(position) - 1.0) if size > 0 else size)
        return f"{m.group(1)}{drawn[-1]!r}"

    path = folder / f"{world}-as-built-{seed}.toml"
    path.write_text(re.sub(r"(?m)^(edge_mm\s*=\s*)([0-9.]+)", draw, text), encoding="utf-8")
    return path, "sharp" if declared is None else str(declared), drawn


#: Seeds are stratified in blocks of this many (seeds 1-10, 11-20, ...).
STRATA = 10


def stratified_uniform(world: str, seed: int, count: int) -> list[float]:
    """``count`` uniform draws in [0, 1) for ``seed``, stratified across each block of
    :data:`STRATA` consecutive seeds: within a block, each seed's k-th draw falls in its
    own tenth of [0, 1) (which tenth: a shuffle of the block's seeds, per world and draw),
    at a uniform place inside it.

    Each draw is still uniform over [0, 1) (a random tenth, a random place in it), so the
    coverage measured is the same in expectation; but ten seeds cover the tolerance
    evenly instead of by luck. The edge break is the gap's largest term and all readings
    of a run share it, so with independent draws a cell's coverage over ten seeds hung
    on how many of them fell near the tolerance's ends (one run of this benchmark: 4 of
    10 seeds within 15 % of an end on `straight`, none on `curve`; cells at 81 % and at
    99-100 % with the same U model).
    """
    block, slot = divmod(seed - 1, STRATA)
    inner = np.random.default_rng([seed, zlib.crc32(world.encode()), 0x57A7])
    out = []
    for k in range(count):
        order = np.random.default_rng([block, zlib.crc32(world.encode()), k, 0x5EED]).permutation(STRATA)
        out.append((float(order[slot]) + float(inner.uniform())) / STRATA)
    return out


def one_run(args: tuple[str, str, str, int, float]) -> dict:
    """Per-reading (U, error) pairs of one run, raw and fused, for gap and flush, on the
    part as built (:func:`as_built_world`)."""
    world, noise, controller, seed, seam_mm = args
    from seamtrack.assembly import RunSpec, run
    from seamtrack.summary import raw_readings, raw_truths
    from seamtrack.vision import fuse_readings

    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        world_path, declared, drawn = as_built_world(world, seed, Path(tmp))
        spec = RunSpec(
            world=str(world_path),
            controller=controller,
            noise=noise,
            seed=seed,
            max_seam_mm=seam_mm,
            edge_break=declared,
            write_folder=False,
            record=False,
            write_log=False,
        )
        out = run(spec)
    raw = raw_readings(out.result)
    truths = raw_truths(out.result, out.world)
    fused = fuse_readings(raw)
    res: dict = {
        "world": world,
        "noise": noise,
        "controller": controller,
        "seed": seed,
        "seam_mm": seam_mm,
        "edge_break_declared": declared,
        "edge_mm_as_built": drawn,
        "ended": out.result.ended,
        "images": len(out.result.records),
        "wall_s": time.perf_counter() - t0,
    }
    for q, col in (("gap", 1), ("flush", 2)):
        pairs = [
            (getattr(r, f"{q}_u").U_mm, getattr(r, f"{q}_mm") - t[col])
            for r, t in zip(raw, truths, strict=True)
            if t is not None and getattr(r, f"{q}_u") is not None
        ]
        res[f"{q}_raw"] = pairs
        fp = []
        for f in fused:
            U = getattr(f, f"{q}_U")
            ts = [truths[i] for i in f.members if truths[i] is not None]
            if U is None or not ts:
                continue
            fp.append((U.U_mm, getattr(f, f"{q}_mm") - float(np.mean([t[col] for t in ts]))))
        res[f"{q}_fused"] = fp
    return res


def run_key(world: str, noise: str, controller: str, seed: int, seam_mm: float) -> str:
    """The identity of one run in the runs file."""
    return f"{world}|{noise}|{controller}|{int(seed)}|{float(seam_mm):g}"


def _key_of(res: dict) -> str:
    return run_key(res["world"], res["noise"], res["controller"], res["seed"], res["seam_mm"])


def read_runs(path: Path) -> dict[str, dict]:
    """The finished runs of a runs file, by :func:`run_key`; lines that do not parse (a
    write cut off mid-line) are skipped: those runs are run again."""
    done: dict[str, dict] = {}
    if not path.exists():
        return done
    for line in path.read_text("utf-8").splitlines():
        try:
            res = json.loads(line)
            done[_key_of(res)] = res
        except (ValueError, KeyError, TypeError):
            continue
    return done


def _append(path: Path, res: dict) -> None:
    """One finished run, on its own line, on disk before the next run begins (a torn
    last line from a cut-off write is closed first, so this one parses)."""
    torn = False
    if path.exists() and path.stat().st_size > 0:
        with path.open("rb") as f:
            f.seek(-1, os.SEEK_END)
            torn = f.read(1) != b"\n"
    with path.open("a", encoding="utf-8") as f:
        f.write(("\n" if torn else "") + json.dumps(res) + "\n")
        f.flush()
        os.fsync(f.fileno())


def _cover(runs: list[dict], key: str) -> tuple[int, int]:
    n = sum(len(r[key]) for r in runs)
    c = sum(sum(abs(e) <= U for U, e in r[key]) for r in runs)
    return c, n


def figures(groups: list[list[dict]], key: str, rng: np.random.Generator, n_boot: int = 2000) -> dict:
    """Coverage, its seed-bootstrap interval, median U and p95 |error| over the runs of
    ``groups`` (each group: the seeds of one cell, resampled within it)."""
    runs = [r for g in groups for r in g]
    c, n = _cover(runs, key)
    U = np.array([u for r in runs for u, _ in r[key]], float)
    e = np.array([abs(x) for r in runs for _, x in r[key]], float)
    per = [[(sum(abs(x) <= u for u, x in r[key]), len(r[key])) for r in g] for g in groups]
    boots = []
    for _ in range(n_boot):
        cc = nn = 0
        for g in per:
            for i in rng.integers(0, len(g), len(g)):
                cc += g[i][0]
                nn += g[i][1]
        if nn:
            boots.append(cc / nn)
    return {
        "coverage": c / n if n else None,
        "ci95": [float(np.percentile(boots, 2.5)), float(np.percentile(boots, 97.5))] if boots else None,
        "median_U_mm": float(np.median(U)) if n else None,
        "p95_abs_error_mm": float(np.percentile(e, 95)) if n else None,
        "U_over_p95": float(np.median(U) / np.percentile(e, 95)) if n and np.percentile(e, 95) > 0 else None,
        "readings": n,
        "runs": len(runs),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--seam-mm", type=float, default=400.0)
    ap.add_argument("--worlds", default=",".join(WORLDS))
    ap.add_argument("--noises", default="realistic,harsh")
    ap.add_argument("--controllers", default="continuous,stepwise")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("bench_coverage.json"), help="the table (JSON); runs beside it")
    ap.add_argument("--resume", action="store_true", help="keep the runs file's finished runs, run the rest")
    ap.add_argument(
        "--no-run",
        action="store_true",
        help="run nothing: the table from the runs file's finished runs (a run cut off: the seeds it finished)",
    )
    a = ap.parse_args(argv)
    if a.seeds < 1 or not a.seam_mm > 0 or a.workers < 1:
        print("error: --seeds and --workers must be at least 1, --seam-mm positive", file=sys.stderr)
        return 2
    runs_path = a.out.with_suffix(".runs.jsonl")
    if not (a.resume or a.no_run) and runs_path.exists() and runs_path.stat().st_size > 0:
        print(f"error: {runs_path} holds runs already: pass --resume, or another --out", file=sys.stderr)
        return 2
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    cells = list(itertools.product(a.worlds.split(","), a.noises.split(","), a.controllers.split(",")))
    # seed by seed over every cell: a run cut off has every cell, on fewer seeds
    jobs = [(w, n, c, s, a.seam_mm) for s in range(a.first_seed, a.first_seed + a.seeds) for w, n, c in cells]
    done = read_runs(runs_path) if a.resume or a.no_run else {}
    todo = [] if a.no_run else [j for j in jobs if run_key(*j) not in done]
    t0 = time.perf_counter()
    if a.workers == 1:
        for j in todo:
            res = one_run(j)
            _append(runs_path, res)
            done[_key_of(res)] = res
    else:
        with ProcessPoolExecutor(a.workers) as ex:
            for fut in as_completed([ex.submit(one_run, j) for j in todo]):
                res = fut.result()
                _append(runs_path, res)
                done[_key_of(res)] = res
    runs = [done[run_key(*j)] for j in jobs if run_key(*j) in done]
    rng = np.random.default_rng(20261215)
    by_cell = {cell: [r for r in runs if (r["world"], r["noise"], r["controller"]) == cell] for cell in cells}
    kinds = [f"{q}_{k}" for q in ("gap", "flush") for k in ("raw", "fused")]
    table = []
    for cell, rs in by_cell.items():
        table.append(
            {
                "world": cell[0],
                "noise": cell[1],
                "controller": cell[2],
                "seeds": len(rs),
                "ended": sorted({r["ended"] for r in rs}),
                **{k: figures([rs], k, rng) for k in kinds},
            }
        )
    pooled = {k: figures(list(by_cell.values()), k, rng) for k in kinds}
    cov = [c[k]["coverage"] for c in table for k in kinds if c[k]["coverage"] is not None]
    out = {
        "benchmark": "coverage",
        "seeds": a.seeds,
        "first_seed": a.first_seed,
        "seam_mm": a.seam_mm,
        "runs_file": str(runs_path),
        "resumed_runs": len(runs) - len(todo),
        "runs_missing": len(jobs) - len(runs),
        "pooled": pooled,
        "cells": table,
        "checks": {
            "pooled_93_97": {
                k: pooled[k]["coverage"] is not None and 0.93 <= pooled[k]["coverage"] <= 0.97 for k in kinds
            },
            "cells_90_99": {"within": sum(0.90 <= c <= 0.99 for c in cov), "of": len(cov)},
            "median_U_below_2x_p95": all(
                c[k]["U_over_p95"] is None or c[k]["U_over_p95"] < 2.0 for c in table for k in kinds
            ),
        },
        "wall_s": time.perf_counter() - t0,
        "timing_note": "wall time on a shared machine: noisy",
    }
    text = json.dumps(out, indent=1, default=lambda v: None if isinstance(v, float) and math.isnan(v) else v)
    a.out.write_text(text + "\n", "utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
