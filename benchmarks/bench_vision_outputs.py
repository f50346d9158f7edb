"""Every output of `seamtrack.vision.measure` on a fixed set of rendered frames, recorded or compared.

Usage::

    python benchmarks/bench_vision_outputs.py --record BEFORE.json [--frames N] [--frames-cache DIR]
    python benchmarks/bench_vision_outputs.py --compare BEFORE.json [--frames-cache DIR]

A change that is meant to keep the vision's behaviour (a refactor, a faster
hot loop) is checked with it: record on the code before, compare on the code
after. Each frame's record is the whole :class:`~seamtrack.vision.Measurement`
at full precision — the case, the reason, every seam line with its crossings,
qualities, traced ambient line (points, ends), the corners, the refused
crossings, the stripe logs — and its ``to_json()``; only the timing is left
out (it is the one field that differs run to run).

The frames cover what the vision meets: the ``realistic``, ``randomized`` and
``harsh`` profiles and a head with no ambient light (a shrouded sensor), on
``straight``, ``curve``, ``curved-skin``, ``plain`` and ``paper-sawtooth``
(poses along its legs and at its corners, where the double case, the
ambient-only lines and the corner pairing run), each frame its own seed;
every fourth frame is also measured with the ambient image off
(``use_ambient=False``) and every fifth with a declared edge break.

Prints one JSON object: frames, identical, and the first differences found
(frame, field path, before, after). Exit status 1 when any frame differs.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

import cv2
import numpy as np

from seamtrack import vision
from seamtrack.geometry import Pose2
from seamtrack.sensor import reference_head
from seamtrack.sim.noise import NoiseProfile
from seamtrack.sim.render import Renderer
from seamtrack.sim.world_file import load_world
from seamtrack.vision import EdgeBreak, measure

PROFILES = ("realistic", "randomized", "harsh", "no-ambient")
WORLDS = ("straight", "curve", "curved-skin", "plain", "paper-sawtooth", "paper-sawtooth-corner")
B_MM = 70.0


def _noise(name: str):
    # a shrouded head: no ambient light at all, the stripes alone
    return NoiseProfile("no-ambient", ambient=0.0) if name == "no-ambient" else name


def _pose(world, kind: str, rng: np.random.Generator) -> Pose2:
    if kind == "plain":
        return Pose2(float(rng.uniform(-300, 1300)), float(rng.uniform(-60, 60)), float(rng.uniform(-math.pi, math.pi)))
    seam = world.seams[0]
    if kind == "paper-sawtooth-corner":
        s_c, _, _ = seam.corners[int(rng.integers(len(seam.corners)))]
        s = (s_c + rng.uniform(-25.0, 15.0)) % seam.length
        askew, offset = rng.uniform(-15, 15), rng.uniform(-10, 10)
    else:
        lo, hi = (0.0, seam.length) if seam.closed else (100.0, seam.length - 100.0)
        s = rng.uniform(lo, hi)
        askew, offset = rng.uniform(-40, 40), rng.uniform(-55, 55)
    p, t = seam.point_at(s), seam.tangent_at(s)
    yaw = math.atan2(t[1], t[0]) + math.radians(askew)
    h = np.array([math.cos(yaw), math.sin(yaw)])
    left = np.array([-h[1], h[0]])
    o = np.asarray(p) - B_MM * h - offset * left
    return Pose2(float(o[0]), float(o[1]), yaw)


def frames(n: int, cache: Path | None):
    """``n`` frames: (key, image) in a fixed order, rendered or read from the cache."""
    head = reference_head()
    worlds = {}
    rng = np.random.default_rng(20261215)
    for k in range(n):
        kind = WORLDS[k % len(WORLDS)]
        prof = PROFILES[(k // len(WORLDS)) % len(PROFILES)]
        wname = "paper-sawtooth" if kind == "paper-sawtooth-corner" else kind
        world = worlds.setdefault(wname, load_world(wname))
        pose = _pose(world, kind, rng)
        key = f"{k:04d}-{kind}-{prof}"
        path = cache / f"{key}.png" if cache else None
        if path is not None and path.exists():
            img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        else:
            img = Renderer(world, head, _noise(prof), seed=7000 + k).render(pose)
            if path is not None:
                cv2.imwrite(str(path), img)
        yield k, key, head, img


def plain(x):
    """The value as JSON-able data at full precision (floats as their repr round-trips)."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: plain(getattr(x, f.name)) for f in dataclasses.fields(x) if f.name != "timing"}
    if isinstance(x, np.ndarray):
        return {"dtype": str(x.dtype), "shape": list(x.shape), "data": [plain(v) for v in x.ravel().tolist()]}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if isinstance(x, dict):
        return {str(k): plain(v) for k, v in x.items()}
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return repr(v) if not math.isfinite(v) else v
    if isinstance(x, (np.integer, np.bool_)):
        return x.item()
    return x


def record_of(img, head, k: int) -> dict:
    out = {}
    edge = EdgeBreak("round", 0.1) if k % 5 == 0 else EdgeBreak()
    m = measure(img, head, edge_break=edge)
    out["measure"] = {"full": plain(m), "json": _untimed(m.to_json())}
    if k % 4 == 0:
        m2 = measure(img, head, use_ambient=False)
        out["stripes_only"] = {"full": plain(m2), "json": _untimed(m2.to_json())}
    return out


def _untimed(j: dict) -> dict:
    """A to_json() (or a recorded record's) without the timing, the field that differs run to run."""
    return {k: v for k, v in j.items() if k not in ("timing", "timing_ms")}


def diff(a, b, path="", out=None, limit=20):
    out = [] if out is None else out
    if len(out) >= limit:
        return out
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                out.append((f"{path}/{k}", a.get(k, "<missing>"), b.get(k, "<missing>")))
            else:
                diff(a[k], b[k], f"{path}/{k}", out, limit)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            diff(x, y, f"{path}[{i}]", out, limit)
    elif a != b:
        brief = [v if not isinstance(v, (list, dict)) else "..." for v in (a, b)]
        out.append((path, brief[0], brief[1]))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--record", type=Path, help="write every frame's outputs to this file")
    g.add_argument("--compare", type=Path, help="compare every frame's outputs with this recording")
    ap.add_argument("--frames", type=int, default=288, help="frames to render (recording; default 288)")
    ap.add_argument("--frames-cache", type=Path, default=None, help="keep the rendered frames here (PNG)")
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    if args.frames_cache:
        args.frames_cache.mkdir(parents=True, exist_ok=True)
    before = json.loads(args.compare.read_text()) if args.compare else None
    n = len(before["frames"]) if before else args.frames
    recs, diffs, same = {}, [], 0
    cases: dict[str, int] = {}
    for k, key, head, img in frames(n, args.frames_cache):
        rec = record_of(img, head, k)
        case = rec["measure"]["json"]["case"]
        cases[case] = cases.get(case, 0) + 1
        if before is None:
            recs[key] = rec
            continue
        old = before["frames"].get(key, {})
        for part in old.values():
            part["json"] = _untimed(part["json"])
        d = diff(old, rec, key)
        if d:
            diffs.extend(d[: max(0, 20 - len(diffs))])
        else:
            same += 1
    if before is None:
        args.record.write_text(json.dumps({"frames": recs}))
        print(
            json.dumps(
                {"recorded": n, "file": str(args.record), "cases": cases, "vision": str(Path(vision.__file__).parent)}
            )
        )
        return 0
    print(
        json.dumps(
            {
                "frames": n,
                "identical": same,
                "cases": cases,
                "vision": str(Path(vision.__file__).parent),
                "first_differences": [{"at": p, "before": a, "after": b} for p, a, b in diffs],
            },
            default=str,
        )
    )
    return 0 if same == n else 1


if __name__ == "__main__":
    sys.exit(main())
