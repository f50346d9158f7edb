"""The flush's own error on noise-free frames: the uncertainty budget's panel-model term.

Prints JSON. Single-seam poses on ``straight``, ``curve``, ``curved-skin`` and the
legs of ``paper-sawtooth`` (as ``bench_vision.py`` draws them: the robot 2-40 deg
askew, the seam within +-55 mm of the centre line), rendered with the ``ideal``
profile (no noise, no speckle, no calibration error: the head the vision is
given is the true one), each crossing's flush against the truth. What is left
is the method's own error at that place: the panels' fit against the skin's
true shape (rivet rims inside the 25 mm fit, the paint's texture under the
stripe, the quadratic across the seam), the stripe centres' error with the
line's place in the pixels. It repeats wherever the robot reads the same
place, so in the budget it is a Type B term (``uncertainty.readings.PANEL_MODEL``).

    python benchmarks/bench_flush_model.py [--per-world N] [--seed S]
"""

from __future__ import annotations

import argparse
import json

import cv2
import numpy as np

from bench_vision import (  # the benchmarks' one pose draw and truth matching
    crossing_pairs,
    declared_edge_break,
    single_poses,
)
from seamtrack.sensor import reference_head
from seamtrack.sim.render import Renderer
from seamtrack.sim.truth import truth_at
from seamtrack.sim.world_file import load_world
from seamtrack.vision import measure

WORLDS = ("straight", "curve", "curved-skin", "paper-sawtooth")


def tracking_poses(world, rng, n):
    """Poses as the trackers hold them: the seam centred within +-1 mm, the robot within +-1 deg of it."""
    return single_poses(world, rng, n, askew_deg=(0.0, 1.0), offset_mm=1.0)


POSES = {"askew": single_poses, "tracking": tracking_poses}


def flush_errors(per_world: int, seed: int, poses: str = "askew") -> dict[str, list[float]]:
    head = reference_head()
    rng = np.random.default_rng(seed)
    out: dict[str, list[float]] = {}
    for name in WORLDS:
        world = load_world(name)
        errs = out.setdefault(name, [])
        for i, pose in enumerate(POSES[poses](world, rng, per_world)):
            r = Renderer(world, head, "ideal", seed=seed * 1000 + i)
            m = measure(r.render(pose), head, edge_break=declared_edge_break(world))
            for tc, c in crossing_pairs(m, truth_at(world, r.true_head, pose)):
                errs.append(c.flush_mm - tc.flush_mm)
    return out


def error_stats(e) -> dict:
    """n, mean, RMS and p95 |e| (mm) of errors ``e``."""
    e = np.asarray(e, float)
    if len(e) == 0:
        return {"n": 0}
    return {
        "n": int(len(e)),
        "mean_mm": round(float(np.mean(e)), 5),
        "rms_mm": round(float(np.sqrt(np.mean(e * e))), 5),
        "p95_abs_mm": round(float(np.percentile(np.abs(e), 95)), 5),
    }


def model_arguments(doc: str, per_world: int, seed: int, poses: str) -> argparse.ArgumentParser:
    """The model benchmarks' command line: poses per world, seed, which poses."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--per-world", type=int, default=per_world, help=f"poses per world (default {per_world})")
    ap.add_argument("--seed", type=int, default=seed)
    ap.add_argument(
        "--poses",
        choices=sorted(POSES),
        default=poses,
        help="askew: as bench_vision draws them (2-40 deg, +-55 mm); tracking: as the trackers hold the robot",
    )
    return ap


def main(argv: list[str] | None = None) -> int:
    args = model_arguments(__doc__, 40, 77, "askew").parse_args(argv)
    cv2.setNumThreads(1)
    by_world = flush_errors(args.per_world, args.seed, args.poses)
    every = np.concatenate([np.asarray(v) for v in by_world.values()])
    stats = error_stats

    print(
        json.dumps(
            {
                "benchmark": "flush-model",
                "profile": "ideal",
                "poses": args.poses,
                "per_world": args.per_world,
                "seed": args.seed,
                "all": stats(every),
                "by_world": {k: stats(np.asarray(v)) for k, v in by_world.items()},
            },
            indent=2,
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
