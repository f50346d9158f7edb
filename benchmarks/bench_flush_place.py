"""The flush's error at fixed places: the part that changes from frame to frame and the
part each place keeps, against the budget's Type A (docs/uncertainty.md).

Prints JSON. Poses on ``straight``, ``curve``, ``curved-skin`` and the legs of
``paper-sawtooth`` (``--poses tracking``: as the trackers hold the robot, the
seam centred within +-1 mm and the robot within +-1 deg; ``askew``: as
``bench_vision.py`` draws them), each rendered with ``--draws`` renderer seeds
(new speckle, new noise; the skin, its texture and the place the same), the
head the vision is given the true one (no calibration error: what is left is
the image's). Per place and stripe the draws' flush errors give the
frame-to-frame variance and their mean the place's own error (less the mean's
share of the frame-to-frame noise). Beside them the budget's Type A parts: the
panels' fit's (``CrossingQuality.flush_u_mm``) and the ambient texture's
(``flush_texture_u_mm``), and the flush error over its Type A with the panels'
model (``uncertainty.readings.PANEL_MODEL_U_MM``): its RMS should be near 1 and
its share within +-2 near 95 %.

    python benchmarks/bench_flush_place.py [--noise harsh] [--poses tracking]
        [--per-world 6] [--draws 6] [--no-texture] [--set ambient=0.1]
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace

import cv2
import numpy as np

from bench_flush_model import POSES, WORLDS
from bench_vision import crossing_pairs, declared_edge_break
from seamtrack.sensor import reference_head
from seamtrack.sim.noise import NoiseProfile, realize
from seamtrack.sim.render import Renderer
from seamtrack.sim.truth import truth_at
from seamtrack.sim.world_file import load_world
from seamtrack.uncertainty.readings import PANEL_MODEL_U_MM
from seamtrack.vision import measure


def _finite(v: float) -> float:
    return float(v) if math.isfinite(v) else 0.0


def place_errors(
    noise: str, poses: str, per_world: int, draws: int, texture: bool, seed: int, changes: dict | None = None
) -> dict:
    head = reference_head()
    rng = np.random.default_rng(seed)
    frame_var, place_mean2, fit_u, tex_u, z = [], [], [], [], []
    for w_i, name in enumerate(WORLDS):
        world = load_world(name)
        if not texture:
            world = replace(world, skin=replace(world.skin, texture=0.0))
        for i, pose in enumerate(POSES[poses](world, rng, per_world)):
            # the place's scene (a family's draw per place), its calibration exact
            prof = replace(
                realize(noise, seed * 1000 + w_i * 100 + i),
                calib_mm=0.0,
                calib_deg=0.0,
                calib_focal_frac=0.0,
                calib_dist=0.0,
                **(changes or {}),
            )
            per: dict[str, list[tuple[float, float, float]]] = {}
            for d in range(draws):
                r = Renderer(world, head, prof, seed=seed * 7919 + 37 * d)
                m = measure(r.render(pose), head, edge_break=declared_edge_break(world))
                for tc, c in crossing_pairs(m, truth_at(world, r.true_head, pose)):
                    q = c.quality
                    per.setdefault(tc.stripe, []).append(
                        (c.flush_mm - tc.flush_mm, _finite(q.flush_u_mm), _finite(q.flush_texture_u_mm))
                    )
            for v in per.values():
                if len(v) < max(draws - 1, 2):
                    continue
                e = np.array([a for a, _, _ in v])
                fu = np.array([b for _, b, _ in v])
                tu = np.array([t for _, _, t in v])
                frame_var.append(float(np.var(e, ddof=1)))
                # the mean's own share of the frame-to-frame noise, on this place's count
                place_mean2.append(float(e.mean()) ** 2 - float(np.var(e, ddof=1)) / len(e))
                fit_u.extend(fu)
                tex_u.extend(tu)
                z.extend(e / np.sqrt(fu**2 + tu**2 + PANEL_MODEL_U_MM**2))
    fv = float(np.mean(frame_var))
    pm2 = float(np.mean(place_mean2))
    zz = np.array(z)
    return {
        "places": len(frame_var),
        "readings": len(zz),
        "frame_sd_mm": round(math.sqrt(fv), 4),
        "place_rms_mm": round(math.sqrt(max(pm2, 0.0)), 4),
        "fit_u_rms_mm": round(float(np.sqrt(np.mean(np.square(fit_u)))), 4),
        "texture_u_rms_mm": round(float(np.sqrt(np.mean(np.square(tex_u)))), 4),
        "z_rms": round(float(np.sqrt(np.mean(zz * zz))), 3),
        "within_2": round(float(np.mean(np.abs(zz) < 2.0)), 3),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--noise", default="harsh", help="a noise profile (default harsh)")
    ap.add_argument("--poses", choices=sorted(POSES), default="tracking")
    ap.add_argument("--per-world", type=int, default=6, help="places per world (default 6)")
    ap.add_argument("--draws", type=int, default=6, help="renderer seeds per place (default 6)")
    ap.add_argument("--no-texture", action="store_true", help="the worlds' paint without texture")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument(
        "--set", action="append", default=[], metavar="FIELD=VALUE", help="a noise profile's number, e.g. ambient=0.1"
    )
    args = ap.parse_args(argv)
    if args.draws < 2:
        ap.error("--draws must be at least 2 (the frame-to-frame part needs two)")
    changes: dict[str, float] = {}
    for kv in args.set:
        key, sep, value = kv.partition("=")
        try:
            changes[key] = float(value)
        except ValueError:
            ap.error(f"--set {kv!r}: give FIELD=NUMBER")
        if not sep or key not in NoiseProfile.__dataclass_fields__:
            ap.error(f"--set {kv!r}: no such number in a noise profile")
    cv2.setNumThreads(1)
    out = place_errors(args.noise, args.poses, args.per_world, args.draws, not args.no_texture, args.seed, changes)
    print(
        json.dumps(
            {
                "benchmark": "flush-place",
                "noise": args.noise,
                "poses": args.poses,
                "per_world": args.per_world,
                "draws": args.draws,
                "texture": not args.no_texture,
                "set": changes,
                "seed": args.seed,
                **out,
            },
            indent=2,
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
