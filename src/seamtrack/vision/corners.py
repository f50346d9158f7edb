"""Corners: where one seam line visibly stops and another leaves.

Each line says where it visibly stops inside the image
(:attr:`SeamLine.ends`); where an end of one line meets an end of another at
an angle the traced lines can tell apart, the two lines' intersection is the
corner (a better estimate of both lines' end points, which are set to it),
with the incoming leg (the one nearer the stripes' normal, the robot's own
course), the outgoing one and the turn between them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from seamtrack.messages.measurement import Corner, SeamLine

__all__ = ["find_corners", "anchored"]

# Two lines' visible ends this close (mm) are one corner: each run stops about
# the profile's half length (~1.5 mm) plus the other leg's half width short of
# the other leg's centre line.
_CORNER_GAP_MM = 5.0
# ... and the legs must meet at an angle the traced lines can tell apart.
_CORNER_MIN_ANGLE = math.radians(15.0)
# A leg's far end must lie this far (mm) from the corner to give its direction.
_MIN_LEG_MM = 2.0

_Point = tuple[float, float]


def find_corners(seams: Sequence[SeamLine]) -> tuple[list[SeamLine], list[Corner]]:
    """Pairs of lines whose visible ends meet, each line in one corner at most (the
    first pair found, in the lines' order). Returns the lines, the ends of those in
    a corner set to it, and the corners (indexing the lines)."""
    corners = []
    out = list(seams)
    used: set[int] = set()
    for i in range(len(out)):
        for j in range(i + 1, len(out)):
            if i in used or j in used:
                continue
            corner = _corner_of(out, i, j)
            if corner is None:
                continue
            for k in (i, j):
                out[k] = _end_at(out[k], corner.point)
            corners.append(corner)
            used.update((i, j))
    return out, corners


def _corner_of(seams: list[SeamLine], i: int, j: int) -> Corner | None:
    """The corner lines ``i`` and ``j`` make, or None where their ends do not meet."""
    a, b = seams[i], seams[j]
    da, db = a.direction, b.direction
    if da is None or db is None or a.theta is None or b.theta is None:
        return None
    ea = [e for e in a.ends if e is not None]
    eb = [e for e in b.ends if e is not None]
    if not ea or not eb:
        return None
    cross = float(da[0] * db[1] - da[1] * db[0])
    if abs(cross) < math.sin(_CORNER_MIN_ANGLE):
        return None
    gap, pa, pb = min(((math.dist(p, q), p, q) for p in ea for q in eb), key=lambda g: g[0])
    if gap > _CORNER_GAP_MM:
        return None
    # intersection of the two lines
    pa0, pb0 = np.array(a.point), np.array(b.point)
    t = np.linalg.solve(np.column_stack([da, -db]), pb0 - pa0)
    c = pa0 + t[0] * da
    if min(np.linalg.norm(c - np.array(pa)), np.linalg.norm(c - np.array(pb))) > _CORNER_GAP_MM:
        return None
    inc, out = (i, j) if abs(a.theta - math.pi / 2) <= abs(b.theta - math.pi / 2) else (j, i)
    far_in = _far_end(seams[inc], c)
    far_out = _far_end(seams[out], c)
    if far_in is None or far_out is None:
        return None
    t_in = c - far_in
    t_in /= np.linalg.norm(t_in)
    t_out = far_out - c
    t_out /= np.linalg.norm(t_out)
    turn = math.atan2(t_in[0] * t_out[1] - t_in[1] * t_out[0], float(t_in @ t_out))
    return Corner(
        (float(c[0]), float(c[1])),
        inc,
        out,
        (float(t_in[0]), float(t_in[1])),
        (float(t_out[0]), float(t_out[1])),
        float(turn),
    )


def _end_at(line: SeamLine, corner: _Point) -> SeamLine:
    """The line with its visible end nearest the corner moved to the corner."""
    ends = list(line.ends)
    e_idx = min((n for n in (0, 1) if ends[n] is not None), key=lambda n: math.dist(ends[n] or corner, corner))
    ends[e_idx] = corner
    return replace(line, ends=(ends[0], ends[1]))


def _far_end(line: SeamLine, corner: np.ndarray) -> np.ndarray | None:
    """The end of the line's seen stretch farther from the corner, or None where
    the stretch seen reaches no farther than :data:`_MIN_LEG_MM` from it."""
    ext = line.extent
    if ext is not None:
        ends = [np.array(e) for e in ext]
    else:
        pts = [np.array([c.x_mm, c.y_mm]) for c in line.crossings]
        if not pts:
            return None
        ends = [pts[0], pts[0]]
    far = max(ends, key=lambda e: float(np.linalg.norm(e - corner)))
    return far if np.linalg.norm(far - corner) > _MIN_LEG_MM else None


def anchored(
    seams: Sequence[SeamLine], corners: Sequence[Corner], is_mark: Callable[[SeamLine], bool] = lambda s: False
) -> tuple[list[SeamLine], list[Corner]]:
    """The lines a frame can vouch for as seams, and their corners (re-indexed).

    A line the stripes cross is one: their breaks show its depth. A dark line
    only the ambient image shows has no depth to show (a marker-ink line, a
    scratch or a stain is as dark as a seam there), only its course: a seam
    runs on through the view and turns at its corners. Such a line is kept
    where it joins another at a corner (the next leg ahead meeting the current
    one, the leg just left behind, or two legs that meet where the stripes
    cross neither), or where it is seen to end at one end and runs out of view
    at the other (a leg ending at a corner the other leg of which is out of
    sight). One that stops at both ends in the open skin was refused before;
    one that ends at neither, joining no line the frame vouches for, is a
    dark line seen in passing: nothing tells it from a mark until the stripes
    cross it. ``is_mark`` says where the stripes did cross a line's course and
    showed no groove there: such a line, joining no other, is dropped too.
    """
    in_corner = {k for c in corners for k in (c.incoming, c.outgoing)}
    keep = [
        k
        for k, s in enumerate(seams)
        if s.crossings or k in in_corner or (sum(e is not None for e in s.ends) == 1 and not is_mark(s))
    ]
    index = {k: n for n, k in enumerate(keep)}
    out = [replace(c, incoming=index[c.incoming], outgoing=index[c.outgoing]) for c in corners]
    return [seams[k] for k in keep], out
