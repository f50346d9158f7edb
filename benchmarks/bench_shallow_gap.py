"""The gap where the seam crosses the stripes at a shallow angle (a corner's next leg).

Prints JSON. Poses on ``straight`` with the robot turned so that the seam meets
the stripes at each of ``--angles`` degrees (90: across them), 12 poses an
angle, the seam within +-15 mm of the centre line, rendered with ``--noise``
(calibration exact: the head the vision is given is the true one, so what is
left is the image's and the method's), the world's declared edge break. Per
angle: the crossings, how many read a gap, the gap error's mean and RMS and the
share within the reading's U.

    python benchmarks/bench_shallow_gap.py [--noise harsh] [--angles 90,50,30,20,15,10,6]
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

import cv2
import numpy as np

from bench_vision import declared_edge_break, match, pose_from_seam_point
from seamtrack.sensor import reference_head
from seamtrack.sim.noise import realize
from seamtrack.sim.render import Renderer
from seamtrack.sim.truth import truth_at
from seamtrack.sim.world_file import load_world
from seamtrack.vision import measure


def sweep(noise: str, angles: list[float], per_angle: int, seed: int) -> list[dict]:
    head = reference_head()
    world = load_world("straight")
    seam = world.seams[0]
    edge = declared_edge_break(world)
    prof = replace(realize(noise, seed), calib_mm=0.0, calib_deg=0.0, calib_focal_frac=0.0, calib_dist=0.0)
    rng = np.random.default_rng(seed)
    out = []
    for angle in angles:
        errors, within, crossings = [], [], 0
        for i in range(per_angle):
            s = rng.uniform(150.0, seam.length - 150.0)
            askew = (90.0 - angle) * rng.choice([-1, 1])
            pose = pose_from_seam_point(seam.point_at(s), seam.tangent_at(s), askew, rng.uniform(-15.0, 15.0))
            r = Renderer(world, head, prof, seed=seed * 1000 + i)
            m = measure(r.render(pose), head, edge_break=edge)
            for ts in truth_at(world, r.true_head, pose).seams:
                crossings += len(ts.crossings)
                ms = match(m, ts)
                if ms is None:
                    continue
                for tc in ts.crossings:
                    cs = [c for c in ms.crossings if c.stripe == tc.stripe and c.gap_mm is not None]
                    if cs:
                        c = min(cs, key=lambda c: abs(c.y_mm - tc.y_mm))
                        e = c.gap_mm - tc.gap_mm
                        errors.append(e)
                        within.append(c.gap_u is not None and abs(e) <= c.gap_u.U_mm)
        e = np.array(errors)
        out.append(
            {
                "angle_deg": angle,
                "crossings": crossings,
                "gaps_read": len(e),
                "mean_mm": round(float(e.mean()), 4) if len(e) else None,
                "rms_mm": round(float(np.sqrt(np.mean(e * e))), 4) if len(e) else None,
                "within_U": round(float(np.mean(within)), 3) if within else None,
            }
        )
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--noise", default="harsh")
    ap.add_argument("--angles", default="90,50,30,20,15,10,6", help="seam-to-stripe angles, degrees")
    ap.add_argument("--per-angle", type=int, default=12)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    try:
        angles = [float(a) for a in args.angles.split(",")]
    except ValueError:
        ap.error(f"--angles {args.angles!r}: give degrees separated by commas")
    if any(not 0.0 < a <= 90.0 for a in angles):
        ap.error("--angles: each between 0 (exclusive) and 90 degrees")
    cv2.setNumThreads(1)
    rows = sweep(args.noise, angles, args.per_angle, args.seed)
    print(json.dumps({"benchmark": "shallow-gap", "noise": args.noise, "seed": args.seed, "angles": rows}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
