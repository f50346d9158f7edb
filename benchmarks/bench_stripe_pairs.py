"""Lines the stripes alone make (two breaks paired, no dark line to confirm them): how many
are a true seam's and how many are not, on randomized frames with the ambient light off.

Usage::

    python benchmarks/bench_stripe_pairs.py [--seed S] [--per-world N] [--noise P] [--out FILE.json]

The frames are bench_vision's accuracy frames (``make_jobs``: single-seam poses on the four
worlds with seams and double-case poses at the acute corners; the seamless ones left out),
each its own draw of the ``randomized`` family (or the profile ``--noise`` names) with its
ambient light set to nought: a shrouded head under speckle of contrast 0.2-1.0, stripes
0.2-0.7 mm wide (on ``realistic``: the simulator's own speckle, a tenth of that). Every measured
line with its direction from its two stripes' crossings is counted: true where each of its
crossings lies within 1.5 mm (along its stripe) of a crossing of one and the same true seam,
false otherwise (a speckle dropout paired with a groove's break, or with another dropout).
Each line is listed with its breaks' lengths along the stripes, their edges' uncertainties
and its angle, so that a pairing rule can be weighed on what it keeps and what it drops.

Prints one JSON object: frames, lines, true, false, and the lines themselves.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace

import numpy as np

from bench_vision import declared_edge_break, make_jobs  # the benchmarks' frames (run as scripts)
from seamtrack.sensor import reference_head
from seamtrack.sim.noise import realize
from seamtrack.sim.render import Renderer
from seamtrack.sim.truth import truth_at
from seamtrack.sim.world_file import load_world
from seamtrack.vision import measure

# a measured crossing is the true one's if it lies this close (mm) along the same stripe
# (bench_vision.match's tolerance)
MATCH_MM = 1.5


def _on(c, true_seam) -> bool:
    """Whether measured crossing ``c`` lies on ``true_seam``'s crossing of its stripe."""
    return any(t.stripe == c.stripe and abs(t.y_mm - c.y_mm) < MATCH_MM for t in true_seam.crossings)


def stripe_lines(seed: int, per_world: int, noise: str = "randomized") -> dict:
    head = reference_head()
    jobs = [j for j in make_jobs(head, np.random.default_rng(seed + 11), per_world) if j[1] != "seamless"]
    worlds = {n: load_world(n) for n in {j[0] for j in jobs}}
    rows = []
    for k, (wname, kind, pose) in enumerate(jobs):
        world = worlds[wname]
        prof = replace(realize(noise, seed * 1000 + k), ambient=0.0)
        r = Renderer(world, head, prof, seed=seed * 1000 + k)
        img = r.render(pose)
        tr = truth_at(world, r.true_head, pose)
        m = measure(img, head, edge_break=declared_edge_break(world))
        for s in m.seams:
            if s.theta_source != "stripes" or len(s.crossings) != 2 or s.theta is None:
                continue
            ok = any(all(_on(c, ts) for c in s.crossings) for ts in tr.seams)
            rows.append(
                {
                    "frame": k,
                    "world": wname,
                    "kind": kind,
                    "true": ok,
                    "theta_deg": round(math.degrees(s.theta), 2),
                    "widths_along_mm": [round(c.width_along_mm, 4) for c in s.crossings],
                    "edge_u_mm": [[round(v, 4) for v in c.quality.edge_u_mm] for c in s.crossings],
                    "gap_source": [c.gap_source for c in s.crossings],
                    "speckle": prof.speckle,
                    "stripe_width_mm": prof.stripe_width_mm,
                }
            )
    n_true = sum(r["true"] for r in rows)
    return {"frames": len(jobs), "lines": len(rows), "true": n_true, "false": len(rows) - n_true, "rows": rows}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--per-world", type=int, default=100, help="single-seam poses per world (bench_vision's)")
    ap.add_argument("--noise", default="randomized", help="the noise profile (a family draws per frame)")
    ap.add_argument("--out", help="also write the JSON here")
    args = ap.parse_args(argv)
    out = {"benchmark": "stripe-pairs", "seed": args.seed, "per_world": args.per_world, "noise": args.noise}
    out |= stripe_lines(args.seed, args.per_world, args.noise)
    text = json.dumps(out, indent=1)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text)
    print(json.dumps({k: v for k, v in out.items() if k != "rows"}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
