"""The gap's own error on noise-free frames: the uncertainty budget's edge-model term.

Prints JSON. Single-seam poses on ``straight``, ``curve``, ``curved-skin`` and the
legs of ``paper-sawtooth`` (as ``bench_flush_model.py`` draws them), the edges
broken exactly as each world declares, rendered without noise (no speckle, no
read or shot noise, no ripple of the laser's power, no calibration error: the
head the vision is given is the true one) under each combination of the scene's
properties that move an edge without showing in its scatter:

- the groove's floor lit by the laser and the hangar (reflectance 0, 10, 20 and
  30 % of the paint's: dark primer to sealant, issue 13's range);
- the optics' blur (Gaussian sigma 0.6 and 0.9 px: `realistic` and `harsh`);
- the ambient light (0.45 and 0.8 of full scale on albedo 1).

What is left is the method's own error at the place: the half-level crossing
against the wall under that blur with the floor's and the walls' light in the
break, the first-order correction of the declared edge break
(:class:`seamtrack.vision.EdgeBreak`: exact only where the break is much
narrower than the blur), the pixels' phase against the stripe's edges. It
repeats wherever the robot reads that place under that light, so in the budget
it is a Type B term (``uncertainty.readings.GAP_MODEL``), its RMS over the
conditions, each weighed alike.

    python benchmarks/bench_gap_model.py [--per-world N] [--seed S] [--poses tracking|askew]
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import replace

import cv2
import numpy as np

from bench_flush_model import POSES, WORLDS, error_stats, model_arguments
from bench_vision import crossing_pairs, declared_edge_break
from seamtrack.sensor import reference_head
from seamtrack.sim.noise import realize
from seamtrack.sim.render import Renderer
from seamtrack.sim.truth import truth_at
from seamtrack.sim.world_file import load_world
from seamtrack.uncertainty.readings import PIXEL_PHASE
from seamtrack.vision import measure

#: the scene's properties swept (every combination): see the module's docstring
FLOOR_REFLECTANCE = (0.0, 0.1, 0.2, 0.3)
PSF_PX = (0.6, 0.9)
AMBIENT = (0.45, 0.8)


def noise_free(floor: float, psf_px: float, ambient: float):
    """The `ideal` profile (nothing random, the true head) with the scene's light and blur set."""
    return replace(realize("ideal", None), floor_reflectance=floor, psf_px=psf_px, ambient=ambient)


def gap_errors(per_world: int, seed: int, poses: str) -> list[dict]:
    """One row per crossing with a gap: its condition, world, source and error (mm)."""
    head = reference_head()
    rows = []
    conditions = list(itertools.product(FLOOR_REFLECTANCE, PSF_PX, AMBIENT))
    for name in WORLDS:
        world = load_world(name)
        declared = declared_edge_break(world)
        rng = np.random.default_rng([seed, WORLDS.index(name)])
        pose_list = POSES[poses](world, rng, per_world)
        for ci, (floor, psf, amb) in enumerate(conditions):
            prof = noise_free(floor, psf, amb)
            for i, pose in enumerate(pose_list):
                r = Renderer(world, head, prof, seed=seed * 1000 + i)
                m = measure(r.render(pose), head, edge_break=declared)
                for tc, c in crossing_pairs(m, truth_at(world, r.true_head, pose)):
                    if c.gap_mm is None or c.gap_u is None:
                        continue
                    # what the budget already states for such a frame (no noise, the true
                    # head): its Type A and the pixels' phase against the dark line's edges
                    stated = math.hypot(
                        c.gap_u.part("A"),
                        sum(x.u_mm for x in c.gap_u.components if x.name == PIXEL_PHASE),
                    )
                    rows.append(
                        {
                            "condition": ci,
                            "floor": floor,
                            "psf_px": psf,
                            "ambient": amb,
                            "world": name,
                            "source": c.gap_source,
                            "error_mm": c.gap_mm - tc.gap_mm,
                            "stated_u_mm": stated,
                        }
                    )
    return rows


def main(argv: list[str] | None = None) -> int:
    # --per-world: poses per world, each rendered under every condition
    args = model_arguments(__doc__, 10, 78, "tracking").parse_args(argv)
    cv2.setNumThreads(1)
    rows = gap_errors(args.per_world, args.seed, args.poses)

    def group(key) -> dict:
        out: dict = {}
        for r in rows:
            out.setdefault(str(r[key]), []).append(r["error_mm"])
        return {k: error_stats(v) for k, v in sorted(out.items())}

    # every condition weighs alike, however many crossings it read: per condition its
    # errors' mean square, the stated variance's mean and the errors' mean
    by_condition: dict[int, list[tuple[float, float]]] = {}
    for r in rows:
        by_condition.setdefault(r["condition"], []).append((r["error_mm"], r["stated_u_mm"] ** 2))
    per = [np.asarray(v) for v in by_condition.values()]
    ms = [float(np.mean(a[:, 0] ** 2)) for a in per]
    stated = [float(np.mean(a[:, 1])) for a in per]
    # the part of the error the budget does not state already: mean square less the
    # stated variance, per condition, then alike over the conditions
    unstated = [max(m - v, 0.0) for m, v in zip(ms, stated, strict=True)]
    bias = [float(np.mean(a[:, 0])) ** 2 for a in per]
    print(
        json.dumps(
            {
                "benchmark": "gap-model",
                "profile": "ideal with the scene's light and blur swept",
                "floor_reflectance": FLOOR_REFLECTANCE,
                "psf_px": PSF_PX,
                "ambient": AMBIENT,
                "poses": args.poses,
                "per_world": args.per_world,
                "seed": args.seed,
                "rms_over_conditions_mm": round(math.sqrt(float(np.mean(ms))), 5) if ms else None,
                "stated_rms_mm": round(math.sqrt(float(np.mean(stated))), 5) if stated else None,
                "unstated_rms_mm": round(math.sqrt(float(np.mean(unstated))), 5) if unstated else None,
                "condition_bias_rms_mm": round(math.sqrt(float(np.mean(bias))), 5) if bias else None,
                "all": error_stats([r["error_mm"] for r in rows]),
                "by_world": group("world"),
                "by_source": group("source"),
                "by_floor_reflectance": group("floor"),
                "by_psf_px": group("psf_px"),
                "by_ambient": group("ambient"),
            },
            indent=2,
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
