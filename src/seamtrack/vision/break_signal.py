"""The signal a crossing's edges are read on: the image summed across the stripe
around a break, and the ambient light that sum holds.

Over a gap the laser's light falls into the groove and the stripe goes dark;
the edges are where that summed light crosses half way between the panel's
level and the gap's floor (:mod:`seamtrack.vision.crossings`). The ambient
light under the stripe is not the laser's, and its own edge need not lie
where the laser's does (the gap's shadow in the hangar's light, the flanks the
summed rows reach into), so it is estimated from rows clear of the stripe and
taken out of the sum.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SUM_HALF_ROWS", "MIN_AMBIENT_DN", "BreakSignal", "BreakBlock", "break_block", "break_signal"]

SUM_HALF_ROWS = 2  # rows either side of the stripe centre summed for the edge signal
# The ambient light under the stripe, for the edges: from the rows this far
# either side of the stripe's (clear of its light: a laser line's sigma is
# under 1 px, its paint halo a few per cent at 5 px), shifted along the rows by
# the seam's slope in the image, at most _MAX_IMAGE_SLOPE px per row (a seam
# 18 deg or more from the stripe); the flanks are read _AMBIENT_REACH px beyond
# the summed window to follow the shift (8 rows at the largest slope).
_FLANK_ROWS = (5, 6)
_MAX_IMAGE_SLOPE = 3.0
_AMBIENT_REACH = 24
MIN_AMBIENT_DN = 8.0  # fainter ambient light than this (DN) does not move an edge
# The two flanks' dark runs of one gap are centred on the hole to within this
# (px): the hole's ends are where the stripe's centres give out, a pixel or
# two short of the walls on either side, not always equally.
_FLANK_MISS_PX = 3.0

#: (sum, centre row, ambient), each of shape (s1 - s0,); ambient None where unknown.
BreakSignal = tuple[np.ndarray, np.ndarray, np.ndarray | None]


@dataclass(frozen=True)
class BreakBlock:
    """The image rows around one break (float64): both panels' stripe rows
    ``+-SUM_HALF_ROWS`` and the flank rows clear of the stripe, over the summed
    columns and :data:`_AMBIENT_REACH` beyond. Made by :func:`break_block`."""

    blk: np.ndarray
    r0: int  # image row of the block's first row
    e0: int  # band column of the block's first column
    rl: int  # the left panel's stripe row (image row, rounded)
    rr: int  # the right panel's
    j0: int  # block columns of the sum: j0:j1, the right panel's from jm on
    jm: int
    j1: int
    inside: bool  # the flank rows lie inside the image
    hole: float  # the hole's middle (block columns)
    v_c: float  # the stripe's mean row (image)
    #: the hole's last lit columns, in the sum's columns (0 at s0): where light from
    #: the groove can lie in one flank
    hole_ends: tuple[int, int] = (0, -1)
    #: the side light from below the skin lies on: +1 the lower flank (larger rows), -1
    #: the upper, 0 not known (the sign of ``StripeBand.depth_rows_per_mm``)
    deep_side: int = 0

    def summed(self) -> tuple[np.ndarray, np.ndarray]:
        """The sum across the stripe and its centre rows, each of shape (s1 - s0,)."""
        return _summed_rows(self.blk, self.rl - self.r0, self.rr - self.r0, self.j0, self.jm, self.j1)

    def ambient(self) -> np.ndarray | None:
        """The ambient light in :meth:`summed`'s sum, shape (s1 - s0,); None where the
        flanks do not show this gap clearly (or lie outside the image)."""
        if not self.inside:
            return None
        blk, (f0, f1) = self.blk, _FLANK_ROWS
        n = blk.shape[1]
        fl = blk[[0, -1]] + blk[[f1 - f0, -1 - (f1 - f0)]]  # (up, lo), each two rows summed
        level = float(np.add.reduce(fl[0])) / n  # the mean: the dark gap is a small part of it
        if not level >= 2.0 * MIN_AMBIENT_DN:
            return np.zeros(self.j1 - self.j0)  # no ambient light to speak of: the sum is the laser's
        top, bottom = self.r0 + f1, self.r0 + blk.shape[0] - 1 - f1
        v_up, v_lo = top - 0.5 * (f0 + f1), bottom + 0.5 * (f0 + f1)  # the flanks' mean rows
        slope = _flank_slope(fl, level, v_up, v_lo, self.hole, self.v_c)
        if slope is None:
            return None
        # each summed row's ambient: the two flanks shifted onto it along the seam
        # (a flank at row f, read for row r, at u - (r - f) slope)
        rl, rr, j0, jm, j1 = self.rl, self.rr, self.j0, self.jm, self.j1
        x = np.arange(n, dtype=np.float64)
        base = x[j0:j1] - rl * slope
        if rr != rl:
            base[jm - j0 :] -= (rr - rl) * slope
        h = SUM_HALF_ROWS
        ks = (np.arange(-h, h + 1, dtype=np.float64) * slope)[:, None]
        # each flank is two rows summed: each flank's estimate is half its sum
        up = 0.5 * np.interp(base + v_up * slope - ks, x, fl[0]).sum(axis=0)
        lo = 0.5 * np.interp(base + v_lo * slope - ks, x, fl[1]).sum(axis=0)
        out: np.ndarray = 0.5 * (up + lo)  # the two flanks averaged
        # over the hole the flank on the skin's side alone: the laser's light on the
        # groove's floor and walls lies off the stripe's row by the triangulation of
        # their depth (a 2 mm deep floor ~8 rows on the reference head, its tail in the
        # flank's rows), on the deep side only, and is no ambient light; the mean
        # would take it out of the sum there, lowering the edges' feet and moving both
        # edges outward (+0.005 mm on the gap at a floor reflectance of 30 %)
        h0, h1 = max(self.hole_ends[0], 0), min(self.hole_ends[1] + 1, len(out))
        if h1 > h0 and self.deep_side != 0:
            out[h0:h1] = (up if self.deep_side > 0 else lo)[h0:h1]
        return out


def break_block(
    image: np.ndarray,
    cols: np.ndarray,
    s0: int,
    s1: int,
    i0: int,
    i1: int,
    vl: float,
    vr: float,
    deep: int = 0,
) -> BreakBlock:
    """The rows around a hole (``i0``, ``i1``: its last lit columns) summed at band
    columns ``s0:s1``, each side on its own panel's stripe row (``vl``, ``vr``); see
    :func:`break_signal`. The band's columns are consecutive image columns. The
    ambient is read from the block only when it is asked for (:meth:`BreakBlock.ambient`):
    most breaks are told apart as no gap on the sum alone."""
    H = image.shape[0]
    rl, rr = int(round(vl)), int(round(vr))
    f1 = _FLANK_ROWS[1]
    top, bottom = min(rl, rr), max(rl, rr)
    e0, e1 = max(s0 - _AMBIENT_REACH, 0), min(s1 + _AMBIENT_REACH, len(cols))
    n = e1 - e0
    c0 = int(cols[e0])
    r0 = top - f1
    inside = r0 >= 0 and bottom + f1 < H
    if inside:
        blk = image[r0 : bottom + f1 + 1, c0 : c0 + n].astype(np.float64)
    else:  # rows past the image's edge repeat its last row; no ambient from them
        blk = image[np.clip(np.arange(r0, bottom + f1 + 1), 0, H - 1), c0 : c0 + n].astype(np.float64)
    j0, j1 = s0 - e0, s1 - e0
    jm = min(max(int(math.floor(0.5 * (i0 + i1))) - e0 + 1, j0), j1)  # first column of the right side
    return BreakBlock(
        blk, r0, e0, rl, rr, j0, jm, j1, inside, 0.5 * (i0 + i1) - e0, 0.5 * (vl + vr), (i0 - s0, i1 - s0), deep
    )


def break_signal(
    image: np.ndarray, cols: np.ndarray, s0: int, s1: int, i0: int, i1: int, vl: float, vr: float
) -> BreakSignal:
    """The image summed across the stripe at band columns ``s0:s1`` around a hole
    (``i0``, ``i1``: its last lit columns), and the ambient light in that sum.

    Each side of the hole is summed on its own panel's stripe row (``vl``,
    ``vr``), over ``+-SUM_HALF_ROWS`` rows. The ambient light under the stripe
    is not seen there, but the flank rows above and below (:data:`_FLANK_ROWS`,
    clear of the stripe) see the same skin and the same dark gap, shifted
    along the row by the seam's slope in the image: the slope is had from
    where this gap's dark run lies in each flank, and each summed row's
    ambient is the two flanks shifted onto it (linear interpolation). The
    band's columns are consecutive image columns.

    Returns (sum, centre row, ambient), each of shape (s1 - s0,); the ambient
    is None where the flanks do not show this gap clearly (or lie outside the
    image): then the sum, laser and ambient together, is all there is.
    """
    block = break_block(image, cols, s0, s1, i0, i1, vl, vr)
    S, C = block.summed()
    return S, C, block.ambient()


def _summed_rows(blk: np.ndarray, rl: int, rr: int, j0: int, jm: int, j1: int) -> tuple[np.ndarray, np.ndarray]:
    """The block's rows summed over ``+-SUM_HALF_ROWS`` around row ``rl`` left of
    column ``jm`` and ``rr`` from it on (block rows), and the centre rows alone."""
    h = SUM_HALF_ROWS
    if rl == rr:
        return blk[rl - h : rl + h + 1, j0:j1].sum(axis=0), blk[rl, j0:j1]
    S = np.concatenate([blk[rl - h : rl + h + 1, j0:jm].sum(axis=0), blk[rr - h : rr + h + 1, jm:j1].sum(axis=0)])
    C = np.concatenate([blk[rl, j0:jm], blk[rr, jm:j1]])
    return S, C


def _dark_runs(w: np.ndarray) -> tuple[list[tuple[float, float]], list[tuple[float, float]]]:
    """(mass, centroid) of each dark run in the two flanks' darkness ``w`` (2, n).

    A run the window cuts (no rise or no fall within it) has no known centre
    and is left out."""
    d = np.diff((w > 0).view(np.int8), axis=1)
    sides, at = np.nonzero(d)
    found: tuple[list[tuple[float, float]], list[tuple[float, float]]] = ([], [])
    x = np.arange(w.shape[1], dtype=np.float64)
    start: list[int | None] = [None, None]
    for sd, i, rise in zip(sides.tolist(), (at + 1).tolist(), (d[sides, at] > 0).tolist(), strict=True):
        p = start[sd]
        if rise:
            start[sd] = i
        elif p is not None:
            mass = float(w[sd, p:i].sum())
            found[sd].append((mass, float(w[sd, p:i] @ x[p:i]) / mass))
    return found


def _flank_slope(fl: np.ndarray, level: float, v_up: float, v_lo: float, centre: float, v_c: float) -> float | None:
    """The seam's slope in the image (du/dv, px per row) from where this gap's
    dark run lies in each flank, or None where no pair of runs agrees.

    Its runs in the two flanks lie either side of the hole (``centre``, flank
    columns; the stripe's mean row ``v_c``), in proportion to their rows'
    distances from the stripe's (another gap, a rivet's rim, do not), and are
    as dark as each other."""
    found = _dark_runs(np.maximum(0.6 * level - fl, 0.0))
    best: tuple[float, float] | None = None
    for mu, cu in found[0]:
        for md, cd in found[1]:
            slope = (cd - cu) / (v_lo - v_up)  # du/dv of the seam in the image, px per row
            miss = abs(cu + (v_c - v_up) * slope - centre)
            if (
                0.5 * md <= mu <= 2.0 * md
                and abs(slope) <= _MAX_IMAGE_SLOPE
                and miss <= _FLANK_MISS_PX
                and (best is None or miss < best[0])
            ):
                best = (miss, slope)
    return None if best is None else best[1]
