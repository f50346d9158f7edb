"""Finding the seam lines no stripe crosses, in the ambient-lit image.

A leg ahead of the stripes (the next leg of a 90° corner runs parallel to
them), or the current leg behind them once they have passed a corner, shows
only as a dark line in the ambient light. The dark pixels of the image
(:func:`dark_mask`, at half resolution) are searched for straight stretches
(RANSAC), each traced at full resolution by
:func:`~seamtrack.vision.ambient_trace.trace_dark_line` and kept only if it
looks like a gap: long, dark, of a gap's width, straight.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np

from seamtrack.geometry import fit_line
from seamtrack.sensor.model import SensorHead
from seamtrack.vision.ambient_trace import MIN_LEVEL_DN, STRIPE_CLEAR_PX, AmbientLine, trace_dark_line

__all__ = ["find_dark_lines", "dark_mask", "MIN_AMBIENT_ONLY_MM"]

# The search for dark lines runs on the image at half resolution: a 0.5 mm gap
# is 3.4 px wide at full resolution, so at least one half-resolution pixel lies
# wholly in it.
_SCALE = 2
# A half-resolution pixel is dark when below this fraction of the skin around
# it: the groove reflects a few per cent, a rivet's rim about half, paint
# texture varies by a few per cent.
_DARK = 0.4
# Dark regions wider than this (half-resolution px, ~3.2 mm) are not a gap
# (the floor beyond the skin's edge, a shadow): a 2 mm gap blurred is ~8 px.
_WIDE_PX = 11
# Shortest ambient-only line reported (mm): twice the stripes' spacing, far
# beyond any rivet (5 mm across) or scratch.
MIN_AMBIENT_ONLY_MM = 10.0
# Validation of an ambient-only line: the groove really dark, its width that of
# a gap, the fit tight.
# A groove's floor sees the hangar's light only through its opening (a view
# factor sin(atan(g / 2D)), at most ~0.7 for a groove as deep as half its
# width) and returns at most ~30 % of the paint's reflectance (primer,
# sealant): at most ~0.2 of the skin's brightness, a contrast of 0.8 or more.
# Marker ink and scratches leave a fifth to a half of it.
_ONLY_CONTRAST = 0.75
_ONLY_WIDTH_MM = (0.25, 3.5)
_ONLY_RMS_MM = 0.2
# Station spacing (px) of an ambient-only line's trace: such a line is wanted
# to a degree and a millimetre, not to the hundredths a crossing's line gets.
_ONLY_STEP_PX = 4.0
# RANSAC: pixel pairs proposed per line, and the dark pixels they are scored on.
_N_PROPOSALS = 48
_PROPOSAL_POINTS = 400


def dark_mask(
    image32: np.ndarray, stripe_rows: Sequence[float], known: Sequence[AmbientLine] = (), mm_per_px: float = 0.147
) -> np.ndarray:
    """Half-resolution mask (uint8, 0/1) of the pixels dark as a gap, with the
    stripes' rows, wide dark regions and the stretches of ``known`` lines
    (:class:`AmbientLine` with ``pixel_ends``) blanked out."""
    H, W = image32.shape
    small = cv2.resize(image32, (W // _SCALE, H // _SCALE), interpolation=cv2.INTER_AREA)
    # the skin's level around each pixel, from blocks of ~4.7 mm (a 2 mm gap
    # darkens such a block by at most ~45 %, leaving the threshold far above the
    # groove's few per cent)
    coarse = cv2.resize(small, (max(W // 32, 1), max(H // 32, 1)), interpolation=cv2.INTER_AREA)
    bg = cv2.resize(coarse, (small.shape[1], small.shape[0]), interpolation=cv2.INTER_LINEAR)
    dark = (small < _DARK * bg).astype(np.uint8)
    kernel = np.ones((_WIDE_PX, _WIDE_PX), np.uint8)
    wide = cv2.dilate(cv2.erode(dark, kernel), kernel)
    dark[wide > 0] = 0
    clear = int(math.ceil(STRIPE_CLEAR_PX / _SCALE)) + 1
    for row in stripe_rows:
        r = int(round(row / _SCALE))
        dark[max(r - clear, 0) : r + clear + 1, :] = 0
    for line in known:
        if line.pixel_ends is None:
            continue
        a, b = np.asarray(line.pixel_ends, float) / _SCALE
        wpx = line.width_mm / mm_per_px / _SCALE if line.width_mm else 4.0
        cv2.line(
            dark,
            (int(round(a[0])), int(round(a[1]))),
            (int(round(b[0])), int(round(b[1]))),
            0,
            thickness=int(math.ceil(wpx + 6)),
        )
    return dark


def find_dark_lines(
    image32: np.ndarray,
    head: SensorHead,
    *,
    level: float,
    stripe_rows: Sequence[float],
    z_mm: float,
    known: Sequence[AmbientLine] = (),
    max_lines: int = 3,
) -> list[AmbientLine]:
    """Dark gap lines in the ambient image that none of the ``known`` lines explains.

    A RANSAC search over the dark pixels (:func:`dark_mask`) proposes the
    straight dark stretch with the most pixels; it is followed and fitted by
    :func:`~seamtrack.vision.ambient_trace.trace_dark_line` from a seed in its
    middle, checked (at least :data:`MIN_AMBIENT_ONLY_MM` long, dark, of a
    gap's width, straight), and its pixels removed before the next proposal.

    Parameters
    ----------
    image32 : ndarray, shape (H, W), float32
    head : SensorHead
    level : float
        The frame's ambient level (DN).
    stripe_rows : sequence of float
        Image rows of the stripes.
    z_mm : float
        Height of the skin (base frame) the lines are put on.
    known : sequence of AmbientLine
        Lines already traced from stripe crossings.
    max_lines : int

    Returns
    -------
    list of AmbientLine
    """
    if level < MIN_LEVEL_DN:
        return []
    mm_per_px = float(head.T_base_cam.t[2]) / head.camera.fx * _SCALE
    dark = dark_mask(image32, stripe_rows, known, mm_per_px / _SCALE)
    out: list[AmbientLine] = []
    found = list(known)
    min_len = MIN_AMBIENT_ONLY_MM / mm_per_px  # half-resolution px
    if cv2.countNonZero(dark) < 0.6 * min_len:
        return out
    nz = cv2.findNonZero(dark).reshape(-1, 2)
    xs, ys = nz[:, 0].astype(float), nz[:, 1].astype(float)
    alive = np.ones(len(xs), bool)
    band_rows = 2 * (math.ceil(STRIPE_CLEAR_PX / _SCALE) + 1) + 1  # a stripe's blanked rows
    rng = np.random.default_rng(0x5EA4)  # the same proposals for the same frame
    traced = 0
    while len(out) < max_lines and traced <= max_lines:
        live = np.flatnonzero(alive)
        if len(live) < 0.6 * min_len:
            break
        prop = _propose_line(xs[live], ys[live], rng, min_len)
        if prop is None:
            break
        idx, long_enough = _longest_stretch(xs, ys, alive, prop, band_rows, dark.shape[1], min_len)
        alive[idx] = False  # the proposal's pixels are used up, whatever comes of it
        if not long_enough:
            continue
        # the stretch's own line (half resolution) seeds the trace at full resolution
        pix = np.column_stack([xs[idx], ys[idx]])
        f = fit_line(pix)
        if not f:
            continue
        seed = f.point * _SCALE + 0.5 * (_SCALE - 1)
        half_w = max(2.0, 0.5 * float(np.ptp(f.distance(pix))) * _SCALE)
        traced += 1
        line = trace_dark_line(
            image32,
            head,
            seed,
            f.direction,
            z_mm=z_mm,
            stripe_rows=stripe_rows,
            half_width_px=min(half_w, 8.0),
            level=level,
            step_px=_ONLY_STEP_PX,
            passes=1,
        )
        if line is None or not _plausible_gap(line) or any(_same_line(line, other) for other in found):
            continue
        out.append(line)
        found.append(line)
        # the traced stretch's pixels are used up too (the proposal may have held only part of it)
        alive &= ~_near_trace(xs, ys, line, mm_per_px)
    return out


def _longest_stretch(
    xs: np.ndarray,
    ys: np.ndarray,
    alive: np.ndarray,
    prop: tuple[np.ndarray, np.ndarray],
    band_rows: int,
    width: int,
    min_len: float,
) -> tuple[np.ndarray, bool]:
    """Indices of the live pixels (``xs``, ``ys``; half resolution) within 3 px of the
    proposed line (point, unit direction) in its longest stretch without a hole longer
    than a stripe's blanked rows, and whether that stretch is long enough and full
    enough for a gap (a gap fills every position along its stretch, bar the stripes' rows)."""
    p0, d = prop
    dist = (xs - p0[0]) * d[1] - (ys - p0[1]) * d[0]
    inl = alive & (np.abs(dist) <= 3.0)
    along = (xs[inl] - p0[0]) * d[0] + (ys[inl] - p0[1]) * d[1]
    order = np.argsort(along)
    a_sorted = along[order]
    # crossed obliquely, the stripes' rows blank band_rows / |sin| of the line's angle to them
    hole = min(band_rows / max(abs(d[1]), 1e-3), 2.0 * width) + 6
    cut = np.flatnonzero(np.diff(a_sorted) > hole)
    lo = np.concatenate([[0], cut + 1])
    hi = np.concatenate([cut + 1, [len(a_sorted)]])
    k = int(np.argmax(a_sorted[hi - 1] - a_sorted[lo]))
    idx = np.flatnonzero(inl)[order[lo[k] : hi[k]]]
    span = float(a_sorted[hi[k] - 1] - a_sorted[lo[k]])
    n_pos = len(np.unique(np.rint(along[order[lo[k] : hi[k]]])))
    return idx, not (span < min_len or n_pos < 0.6 * min_len)


def _near_trace(xs: np.ndarray, ys: np.ndarray, line: AmbientLine, mm_per_px: float) -> np.ndarray:
    """The pixels (half resolution) within the traced line's stretch and width, and 3 px."""
    if line.pixel_ends is None:
        return np.zeros(len(xs), bool)
    a, b = line.pixel_ends / _SCALE
    ab = b - a
    L = float(np.linalg.norm(ab))
    if not L > 0:
        return np.zeros(len(xs), bool)
    u = ab / L
    rel_u, rel_v = xs - a[0], ys - a[1]
    tt = rel_u * u[0] + rel_v * u[1]
    nn = np.abs(-rel_u * u[1] + rel_v * u[0])
    near: np.ndarray = (tt >= -3) & (tt <= L + 3) & (nn <= 0.5 * line.width_mm / mm_per_px + 3)
    return near


def _propose_line(
    xs: np.ndarray, ys: np.ndarray, rng: np.random.Generator, min_len: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """The straight line through the most dark pixels (RANSAC over pixel pairs at
    least half a line's minimum length apart, scored on a subset of the pixels):
    (point, unit direction) refined by a fit to its inliers, or None."""
    n = len(xs)
    step = max(1, n // _PROPOSAL_POINTS)
    sx, sy = xs[::step], ys[::step]
    m = len(sx)
    i = rng.integers(0, m, _N_PROPOSALS)
    j = rng.integers(0, m, _N_PROPOSALS)
    dx, dy = sx[j] - sx[i], sy[j] - sy[i]
    L = np.hypot(dx, dy)
    ok = L >= 0.5 * min_len
    if not ok.any():
        return None
    i, dx, dy, L = i[ok], dx[ok], dy[ok], L[ok]
    ux, uy = dx / L, dy / L
    dist = (sx[None, :] - sx[i][:, None]) * uy[:, None] - (sy[None, :] - sy[i][:, None]) * ux[:, None]
    score = np.count_nonzero(np.abs(dist) <= 2.5, axis=1)
    b = int(np.argmax(score))
    if score[b] < 0.6 * min_len / step:
        return None
    sel = np.abs(dist[b]) <= 2.5
    fit = fit_line(np.column_stack([sx[sel], sy[sel]]))
    if not fit:
        return None
    return fit.point, fit.direction


def _plausible_gap(line: AmbientLine) -> bool:
    return (
        line.length_mm >= MIN_AMBIENT_ONLY_MM
        and line.contrast >= _ONLY_CONTRAST
        and _ONLY_WIDTH_MM[0] <= line.width_mm <= _ONLY_WIDTH_MM[1]
        and line.rms_mm <= _ONLY_RMS_MM
    )


def _same_line(a: AmbientLine, b: AmbientLine, angle_deg: float = 3.0, dist_mm: float = 1.0) -> bool:
    """Two traced lines of the same seam leg: parallel and overlapping."""
    if abs(float(a.direction @ b.direction)) < math.cos(math.radians(angle_deg)):
        return False
    n = np.array([-b.direction[1], b.direction[0]])
    return abs(float((a.point - b.point) @ n)) <= dist_mm
