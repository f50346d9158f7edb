"""Whole-world checks: what no single field's bounds can see.

:func:`check_world` is a plain function of a loaded :class:`World`; the
world-file loader calls it, and so can any schema or tool that builds a World
otherwise. Each :class:`~seamtrack.configfile.Problem` names the world file's
own field (``seam[0].points_mm``). The limits, and why:

- **the skin** lies within ±:data:`MAX_COORD_MM` (50 m) of the world's origin
  on both axes: the renderer casts rays in float32 world coordinates, which
  keep 4 µm (a fortieth of a pixel's footprint) out to 50 m; the largest
  aircraft wing skins are about 35 m long.
- **a seam** has at most :data:`MAX_VERTICES` vertices (100 000: a 100 m seam
  given every millimetre; curves are fillets, not fine polylines), lies on
  the skin (every vertex inside its extent: the robot cannot stand beyond it),
  is at least :data:`MIN_SEAM_MM` long (10 mm: the vision needs 8 mm of dark
  line, or two stripes 5 mm apart, to follow any direction; a shorter one is a
  scratch), has segments of at least :data:`MIN_SEGMENT_MM` (1 mm: a shorter
  one is narrower than the gap it carries, no direction can be seen along
  it), does not cross or run back over itself (a simple path; a closed seam a
  simple loop), and turns at no vertex by more than :data:`MAX_TURN_DEG`
  (165°: legs meeting at less than 15° are two lines the vision cannot tell
  apart, and a seam that folds back is no panel edge).
- **gap and flush** vary with terms of finite amplitude and phase and a
  wavelength of at least :data:`MIN_WAVELENGTH_MM` (10 mm: they vary slowly
  along a seam, and the renderer samples them every millimetre).
- **rivets**: every row starts and ends on the skin, and the world holds at
  most :data:`MAX_RIVETS` (one million) rivets in all.
- **the start**, when given, lies on the skin.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from seamtrack.configfile import Problem
from seamtrack.sim.world import World
from seamtrack.sim.world_schema import MAX_VERTICES, MIN_WAVELENGTH_MM

__all__ = [
    "check_world",
    "MAX_COORD_MM",
    "MAX_VERTICES",
    "MIN_SEAM_MM",
    "MIN_SEGMENT_MM",
    "MAX_TURN_DEG",
    "MIN_WAVELENGTH_MM",
    "MAX_RIVETS",
]

MAX_COORD_MM = 50_000.0
MIN_SEAM_MM = 10.0
MIN_SEGMENT_MM = 1.0
MAX_TURN_DEG = 165.0
MAX_RIVETS = 1_000_000


def _variation_problems(var, field: str) -> list[Problem]:
    out = []
    if not math.isfinite(var.mean):
        out.append(Problem(f"{field}.mean", f"must be a finite number, got {var.mean!r}"))
    for i, (a, lam, ph) in enumerate(var.terms):
        if not (math.isfinite(a) and math.isfinite(ph)):
            out.append(Problem(f"{field}.variation[{i}]", "amplitude and phase must be finite numbers"))
        if not (math.isfinite(lam) and lam >= MIN_WAVELENGTH_MM):
            out.append(
                Problem(
                    f"{field}.variation[{i}]",
                    f"wavelength_mm must be a finite number of at least {MIN_WAVELENGTH_MM:g} mm, got {lam!r}",
                )
            )
    return out


def _seam_problems(seam, k: int, skin) -> list[Problem]:
    field = f"seam[{k}]"
    v = np.asarray(seam.vertices, dtype=float)
    out = []
    if len(v) > MAX_VERTICES:
        return [Problem(f"{field}.points_mm", f"at most {MAX_VERTICES} vertices, got {len(v)}")]
    out += _variation_problems(seam.gap, f"{field}.gap_mm")
    out += _variation_problems(seam.flush, f"{field}.flush_mm")
    off = np.flatnonzero(~skin.inside(v[:, 0], v[:, 1]))
    if off.size:
        x, y = v[off[0]]
        out.append(
            Problem(
                f"{field}.points_mm[{off[0]}]", f"({x:g}, {y:g}) lies outside the skin's extent_mm {list(skin.extent)}"
            )
        )
    ring = np.vstack([v, v[:1]]) if seam.closed else v
    steps = np.linalg.norm(np.diff(ring, axis=0), axis=1)
    short = np.flatnonzero(steps < MIN_SEGMENT_MM)
    if short.size:
        out.append(
            Problem(
                f"{field}.points_mm[{short[0]}]",
                f"a segment of {steps[short[0]]:.3g} mm: every segment must be at least {MIN_SEGMENT_MM:g} mm",
            )
        )
    if float(steps.sum()) < MIN_SEAM_MM:
        out.append(Problem(f"{field}.points_mm", f"the seam is {steps.sum():.3g} mm long: at least {MIN_SEAM_MM:g} mm"))
    if out:
        return out
    d = np.diff(ring, axis=0)
    u = d / np.linalg.norm(d, axis=1, keepdims=True)
    pairs = (u, np.roll(u, -1, axis=0)) if seam.closed else (u[:-1], u[1:])
    turn = np.degrees(
        np.abs(
            np.arctan2(
                pairs[0][:, 0] * pairs[1][:, 1] - pairs[0][:, 1] * pairs[1][:, 0],
                np.einsum("ij,ij->i", pairs[0], pairs[1]),
            )
        )
    )
    sharp = np.flatnonzero(turn > MAX_TURN_DEG)
    if sharp.size:
        j = (int(sharp[0]) + 1) % len(v)
        out.append(
            Problem(
                f"{field}.points_mm[{j}]",
                f"turns by {turn[sharp[0]]:.1f}° (at most {MAX_TURN_DEG:g}°: the seam must not fold back on itself)",
            )
        )
    path = shapely.LinearRing(v) if seam.closed else shapely.LineString(v)
    if not path.is_simple:
        out.append(Problem(f"{field}.points_mm", "the seam crosses or runs back over itself"))
    return out


def check_world(world: World) -> list[Problem]:
    """Everything wrong with a world as a whole (empty: nothing). See the module docstring."""
    skin = world.skin
    out = []
    if not all(math.isfinite(c) and abs(c) <= MAX_COORD_MM for c in skin.extent):
        out.append(
            Problem(
                "skin.extent_mm",
                f"every coordinate must lie within ±{MAX_COORD_MM:g} mm "
                f"(the renderer's float32 precision), got {list(skin.extent)}",
            )
        )
    for k, seam in enumerate(world.seams):
        out += _seam_problems(seam, k, skin)
    total = 0
    for i, row in enumerate(world.rivets):
        for key, p in (("start_mm", row.start), ("end_mm", row.end)):
            if not bool(skin.inside(p[0], p[1])):
                out.append(Problem(f"rivets[{i}].{key}", f"{list(p)} lies outside the skin's extent_mm"))
        total += int(math.dist(row.start, row.end) // row.pitch_mm) + 1
    if total > MAX_RIVETS:
        out.append(Problem("rivets", f"{total} rivets in all: at most {MAX_RIVETS}"))
    if world.start is not None and not bool(skin.inside(world.start.x, world.start.y)):
        out.append(Problem("start", f"({world.start.x:g}, {world.start.y:g}) lies outside the skin's extent_mm"))
    return out
