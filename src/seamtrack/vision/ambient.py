"""The seam in the ambient-lit image: the gap's dark line across the whole patch.

The stripes are only a few millimetres apart, so a direction from their two
crossings is short-based; the gap, though, shows as a dark line over all the
tens of millimetres the camera sees. Starting from a stripe crossing (a pixel
known to lie on the seam), this module

1. finds the line's direction, when it is not known, by a fan search: the
   darkest straight line through the seed against two parallel lines beside
   it;
2. follows it: at stations every :data:`STEP_PX` along the line, a profile
   across it gives the dark run's two edges (half way between the skin's level
   and the groove's floor) and so the gap's centre;
3. puts the centres on the skin (at the height the stripes measured there)
   and fits a straight line to them, with outliers (a rivet's rim across the
   profile, the other leg past a corner) rejected.

The rows under the laser stripes are skipped: there the skin is not
ambient-lit only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from seamtrack.sensor.model import SensorHead

__all__ = ["AmbientLine", "ambient_level", "ambient_usable", "trace_dark_line", "fan_direction", "find_dark_lines",
           "dark_mask", "STEP_PX", "MIN_AMBIENT_ONLY_MM"]

STEP_PX = 2.0  # spacing of the profiles along the line
_STRIPE_CLEAR_PX = 6.0  # rows either side of a stripe's centre not used (its light reaches ~4 px)
_MIN_CONTRAST = 0.45  # groove darker than the skin beside it by at least this fraction
_MIN_STATIONS = 8


@dataclass(frozen=True)
class AmbientLine:
    """A seam line traced in the ambient image (base frame, on the skin).

    Attributes
    ----------
    point : ndarray, shape (2,)
        A point on the line (x, y), mm.
    direction : ndarray, shape (2,)
        Unit direction, pointing forward (x >= 0).
    points : ndarray, shape (N, 2)
        The gap centres the line was fitted to, mm.
    rms_mm : float
        RMS perpendicular residual of those points.
    length_mm : float
        Extent of the points along the line.
    contrast : float
        Median darkness of the groove, 1 - floor / skin level.
    width_mm : float
        Median width of the dark run across the line (the gap as the ambient
        light shows it), mm.
    pixel_ends : ndarray, shape (2, 2) or None
        The stretch's two ends in the image (u, v), px.
    ends : tuple of (ndarray of shape (2,) or None)
        (rear, forward) along ``direction``: where the dark line visibly stops
        inside the image (a corner, the seam's end), base frame, mm; None
        where it runs out of the frame or under a stripe, out of sight.
    """

    point: np.ndarray
    direction: np.ndarray
    points: np.ndarray
    rms_mm: float
    length_mm: float
    contrast: float
    width_mm: float
    pixel_ends: np.ndarray | None = None
    ends: tuple = (None, None)

    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def extent(self) -> np.ndarray:
        """The two ends of the stretch seen, shape (2, 2): the rear one (smaller
        along ``direction``) first; points on the fitted line."""
        along = (self.points - self.point) @ self.direction
        return self.point + np.array([along.min(), along.max()])[:, None] * self.direction

    def tangent_at(self, point_xy) -> np.ndarray:
        """Forward unit direction of the seam at the point of the line nearest ``point_xy``.

        A gently curving seam (a fillet of a few hundred mm) bends by a few tenths
        of a degree over the patch: the lateral deviation is fitted as a parabola
        along the line, w = a + b t + c t^2, and its slope taken at the point.
        """
        d = self.direction
        n = np.array([-d[1], d[0]])
        rel = self.points - self.point
        t = rel @ d
        w = rel @ n
        if len(t) < 10 or np.ptp(t) < 15.0:
            return d
        A = np.column_stack([np.ones_like(t), t, t * t])
        coef, *_ = np.linalg.lstsq(A, w, rcond=None)
        tc = float((np.asarray(point_xy, float) - self.point) @ d)
        tc = min(max(tc, float(t.min())), float(t.max()))
        slope = coef[1] + 2.0 * coef[2] * tc
        out = d + slope * n
        out = out / np.linalg.norm(out)
        return out if out[0] >= 0 else -out


@dataclass(frozen=True)
class _Fit:
    point: np.ndarray
    direction: np.ndarray
    rms: float

    def distance(self, points: np.ndarray) -> np.ndarray:
        d = points - self.point
        return self.direction[0] * d[:, 1] - self.direction[1] * d[:, 0]


def _fit(points: np.ndarray) -> _Fit | None:
    """Total-least-squares line through points (N, 2), as :func:`seamtrack.geometry.fit_line`
    (direction from the first towards the last point) without its generality: the
    2 x 2 covariance's eigenvector in closed form. None for fewer than two distinct points."""
    if len(points) < 2:
        return None
    c = points.mean(axis=0)
    q = points - c
    sxx = float(q[:, 0] @ q[:, 0]) / len(q)
    syy = float(q[:, 1] @ q[:, 1]) / len(q)
    sxy = float(q[:, 0] @ q[:, 1]) / len(q)
    half_tr = 0.5 * (sxx + syy)
    disc = math.sqrt(max(0.25 * (sxx - syy) ** 2 + sxy * sxy, 0.0))
    lam1, lam2 = half_tr + disc, half_tr - disc
    if lam1 <= 1e-18:
        return None
    angle = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
    d = np.array([math.cos(angle), math.sin(angle)])
    if float((points[-1] - points[0]) @ d) < 0:
        d = -d
    return _Fit(c, d, math.sqrt(max(lam2, 0.0)))


def ambient_level(image32: np.ndarray, rows: int = 8) -> float:
    """Median brightness of a sparse set of image rows (DN): how much ambient light there is."""
    H = image32.shape[0]
    sample = image32[np.linspace(0, H - 1, rows).astype(int), ::4]
    return float(np.median(sample))


# The ambient image is worth reading when the skin stands this far above the
# frame's darkest pixels (the camera's black level, or the groove's floor), DN,
# and well above the pixel noise there.
_MIN_AMBIENT_CONTRAST_DN = 8.0


def ambient_usable(image32: np.ndarray, level: float, rows: int = 8) -> bool:
    """Whether the frame has ambient light to read the skin by: its median
    (``level``) stands clear of its darkest pixels (the black level) by
    :data:`_MIN_AMBIENT_CONTRAST_DN` and by six times the noise of
    neighbouring pixels (a frame lit by the laser alone is black level and
    noise outside the stripes)."""
    H = image32.shape[0]
    sample = image32[np.linspace(0, H - 1, rows).astype(int), ::4]
    dark = float(np.percentile(sample, 1.0))
    d = np.diff(sample, axis=1)
    noise = 1.4826 * float(np.median(np.abs(d - np.median(d)))) / math.sqrt(2.0)
    return level - dark >= max(_MIN_AMBIENT_CONTRAST_DN, 6.0 * noise)


def _median(x: np.ndarray) -> float:
    n = len(x)
    if n == 0:
        return math.nan
    k = n // 2
    part = np.partition(x, k)
    return float(part[k]) if n % 2 else 0.5 * float(part[k] + np.max(part[:k]))


def _sample(image32: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Bilinear samples of the image at (u, v) (same shape); NaN outside the frame."""
    shape = u.shape
    mu = np.ascontiguousarray(u.reshape(1, -1), dtype=np.float32)
    mv = np.ascontiguousarray(v.reshape(1, -1), dtype=np.float32)
    out = cv2.remap(image32, mu, mv, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
    return out.reshape(shape)


def _clear_of_stripes(v: np.ndarray, stripe_rows, extra_px: float = 0.0) -> np.ndarray:
    ok = np.ones(v.shape, bool)
    for r in stripe_rows:
        ok &= np.abs(v - r) >= _STRIPE_CLEAR_PX + extra_px
    return ok


def fan_direction(image32: np.ndarray, seed: np.ndarray, stripe_rows, *, half_width_px: float,
                  fan_deg: float = 87.0, step_deg: float = 1.0, reach_px: float = 140.0):
    """Image direction (unit (du, dv), dv <= 0) of the darkest line through ``seed``, and
    its darkness ratio (line / beside it; lower is darker), or (None, 1.0)."""
    coarse = _fan(image32, seed, stripe_rows, np.radians(np.arange(-fan_deg, fan_deg + 1e-9, 3.0 * step_deg)),
                  half_width_px, reach_px)
    if coarse[0] is None:
        return coarse
    phi0 = math.atan2(coarse[0][0], -coarse[0][1])
    fine = np.radians(np.arange(-3.0 * step_deg, 3.0 * step_deg + 1e-9, 0.5 * step_deg)) + phi0
    return _fan(image32, seed, stripe_rows, fine, half_width_px, reach_px)


def _fan(image32, seed, stripe_rows, phis, half_width_px, reach_px):
    r = np.concatenate([-np.arange(8.0, reach_px, 2.0)[::-1], np.arange(8.0, reach_px, 2.0)])
    d = np.stack([np.sin(phis), -np.cos(phis)], axis=-1)  # (A, 2) directions, "up" at phi = 0
    nrm = np.stack([-d[:, 1], d[:, 0]], axis=-1)
    off = half_width_px + 4.0
    u = seed[0] + r[None, :] * d[:, :1]
    v = seed[1] + r[None, :] * d[:, 1:2]
    ok = _clear_of_stripes(v, stripe_rows)
    lines = []
    for s in (0.0, -off, off):
        lines.append(_sample(image32, u + s * nrm[:, :1], v + s * nrm[:, 1:2]))
    on, side1, side2 = lines
    valid = ok & np.isfinite(on) & np.isfinite(side1) & np.isfinite(side2)
    n = valid.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        m_on = np.where(valid, on, 0.0).sum(axis=1) / n
        m_side = np.where(valid, 0.5 * (side1 + side2), 0.0).sum(axis=1) / n
        ratio = m_on / m_side
    ratio = np.where(n >= 10, ratio, np.inf)
    k = int(np.argmin(ratio))
    if not np.isfinite(ratio[k]):
        return None, 1.0
    return d[k], float(ratio[k])


def _frame_interval(p: np.ndarray, d: np.ndarray, W: int, H: int, margin: float) -> tuple[float, float]:
    """Parameter range [t_lo, t_hi] over which p + t d stays inside the frame (less a margin)."""
    lo, hi = -math.inf, math.inf
    for c, dc, size in ((p[0], d[0], W), (p[1], d[1], H)):
        a, b = margin - c, size - 1 - margin - c
        if abs(dc) < 1e-12:
            if a > 0 or b < 0:
                return 0.0, -1.0
            continue
        t1, t2 = a / dc, b / dc
        lo, hi = max(lo, min(t1, t2)), min(hi, max(t1, t2))
    return lo, hi


def _run_around_seed(t: np.ndarray, good: np.ndarray, max_misses: int = 3) -> np.ndarray:
    """Indices of the good stations in the run nearest the seed (t = 0): a run
    ends where more than ``max_misses`` stations in a row fail (the leg ended at a
    corner, or left the skin)."""
    gi = np.flatnonzero(good)
    if len(gi) == 0:
        return gi
    cut = np.flatnonzero(np.diff(gi) > max_misses + 1)
    lo = np.concatenate([[0], cut + 1])
    hi = np.concatenate([cut + 1, [len(gi)]])
    def dist(a, b):
        t0, t1 = t[gi[a]], t[gi[b - 1]]
        return 0.0 if t0 <= 0 <= t1 else min(abs(t0), abs(t1))
    k = min(range(len(lo)), key=lambda i: dist(lo[i], hi[i]))
    return gi[lo[k]:hi[k]]


def trace_dark_line(image32: np.ndarray, head: SensorHead, seed: np.ndarray, direction_px: np.ndarray, *,
                    z_mm: float, stripe_rows, half_width_px: float, level: float,
                    coarse_first: bool = False, step_px: float = STEP_PX, passes: int = 2) -> AmbientLine | None:
    """Follow the dark gap line through ``seed`` along ``direction_px`` (image), and fit it.

    Parameters
    ----------
    image32 : ndarray, shape (H, W), float32
    head : SensorHead
        The calibrated head.
    seed : ndarray, shape (2,)
        A pixel on the seam (a stripe crossing).
    direction_px : ndarray, shape (2,)
        Approximate image direction of the line.
    z_mm : float
        Height of the skin at the seam (base frame), from the stripes.
    stripe_rows : sequence of float
        Image rows of the stripes, skipped.
    half_width_px : float
        Half the expected width of the dark run across the line.
    level : float
        The frame's ambient level (DN); no line is traced in a frame too dark to show one.
    coarse_first : bool
        Space the first pass's stations twice as far apart (a direction already
        good to a degree or so needs no dense first pass).
    step_px : float
        Spacing of the stations along the line (px) in the final pass.
    passes : int
        2: a first pass re-centres the line and its direction for the second;
        1: the seed and direction are already good to a pixel and a fraction of
        a degree over the image (a line fitted to the dark pixels).

    Returns None when the line cannot be followed over enough of the image.
    """
    if level < 8.0:
        return None
    H, W = image32.shape
    d = np.asarray(direction_px, float)
    d = d / np.linalg.norm(d)
    nrm = np.array([-d[1], d[0]])
    seed = np.asarray(seed, float)
    for _pass in range(passes):
        step = 2.0 * step_px if (coarse_first and _pass == 0 and passes > 1) else step_px
        # how far along the line the frame reaches from the seed, either way
        t_lo, t_hi = _frame_interval(seed, d, W, H, 3.0)
        t = np.arange(math.ceil(t_lo / step), math.floor(t_hi / step) + 1) * step
        cu = seed[0] + t * d[0]
        cv_ = seed[1] + t * d[1]
        K = int(math.ceil(half_width_px + 7))
        # the whole profile across the line inside the frame (else the line's
        # end at the frame's edge would look like one inside the image)
        eu, ev = K * abs(nrm[0]), K * abs(nrm[1])
        inside = (cu > 2 + eu) & (cu < W - 3 - eu) & (cv_ > 2 + ev) & (cv_ < H - 3 - ev)
        # the whole profile across the line must be clear of the stripes' light
        # (for a line along the rows the profile runs K px up and down)
        keep = inside & _clear_of_stripes(cv_, stripe_rows, K * abs(nrm[1]))
        t, cu, cv_ = t[keep], cu[keep], cv_[keep]
        if len(t) < _MIN_STATIONS:
            return None
        s = np.arange(-K, K + 1, dtype=float)
        pu = cu[:, None] + s[None, :] * nrm[0]
        pv = cv_[:, None] + s[None, :] * nrm[1]
        P = _sample(image32, pu, pv)  # (S, 2K+1)
        good = np.all(np.isfinite(P), axis=1)
        P = np.where(np.isfinite(P), P, 0.0)
        lvl_l = P[:, :3].mean(axis=1)
        lvl_r = P[:, -3:].mean(axis=1)
        m = np.argmin(P[:, 3:-3], axis=1) + 3
        floor = P[np.arange(len(m)), m]
        lvl = np.minimum(lvl_l, lvl_r)
        with np.errstate(invalid="ignore", divide="ignore"):
            contrast = 1.0 - floor / lvl
        good &= (contrast > _MIN_CONTRAST) & (lvl > 4.0)
        tl = 0.5 * (lvl_l + floor)
        tr = 0.5 * (lvl_r + floor)
        idx = np.arange(2 * K + 1)[None, :]
        # left edge: last sample before the minimum still above the threshold
        above_l = (P >= tl[:, None]) & (idx < m[:, None])
        jl = np.where(above_l, idx, -1).max(axis=1)
        above_r = (P >= tr[:, None]) & (idx > m[:, None])
        jr = np.where(above_r, idx, 10**6).min(axis=1)
        good &= (jl >= 0) & (jr < 2 * K + 1)
        jl = np.clip(jl, 0, 2 * K - 1)
        jr = np.clip(jr, 1, 2 * K)
        rows = np.arange(len(m))
        with np.errstate(invalid="ignore", divide="ignore"):
            el = jl + (P[rows, jl] - tl) / (P[rows, jl] - P[rows, jl + 1])
            er = jr - (P[rows, jr] - tr) / (P[rows, jr] - P[rows, jr - 1])
        width = er - el
        centre = 0.5 * (el + er) - K
        good &= np.isfinite(centre) & (width > 0.8)
        if np.count_nonzero(good) < _MIN_STATIONS:
            return None
        wmed = _median(width[good])
        good &= np.abs(width - wmed) <= 0.35 * wmed + 1.0
        sel = _run_around_seed(t, good, max_misses=max(1, math.ceil(6.0 / step - 1e-9)))
        if len(sel) < _MIN_STATIONS:
            return None
        pix = np.column_stack([cu[sel] + centre[sel] * nrm[0], cv_[sel] + centre[sel] * nrm[1]])
        # re-centre the profiles on a line fitted in the image for the second pass
        lf = _fit(pix)
        if lf is None:
            return None
        dd = lf.direction
        seed = lf.point + ((seed - lf.point) @ dd) * dd
        d = dd
        nrm = np.array([-d[1], d[0]])
        half_width_px = 0.5 * wmed
    ends_px = _visible_ends(t, good, sel, step)
    pts = head.pixel_to_skin(pix, z_mm)[:, :2]
    keep = np.ones(len(pts), bool)
    line = None
    for _ in range(3):
        line = _fit(pts[keep])
        if line is None:
            return None
        res = np.abs(line.distance(pts))
        sigma = max(1.4826 * _median(res[keep]), 0.01)
        new = res <= 3.0 * sigma
        if np.array_equal(new, keep):
            break
        keep = new
        if np.count_nonzero(keep) < _MIN_STATIONS:
            return None
    direction = line.direction if line.direction[0] >= 0 else -line.direction
    used = pts[keep]
    along = (used - line.point) @ direction
    mm_per_px = _median(np.linalg.norm(np.diff(pts, axis=0), axis=1)) / step if len(pts) > 1 else 0.0
    # the run's ends, on the fitted line; an end is a visible one (the line stops)
    # only where the stations beyond it are in sight and show no gap
    ends = [line.point + ((pts[k] - line.point) @ direction) * direction if visible else None
            for k, visible in ((0, ends_px[0]), (-1, ends_px[1]))]
    if (pts[-1] - pts[0]) @ direction < 0:  # the run was traced backwards: rear end first
        ends = ends[::-1]
    return AmbientLine(
        point=line.point, direction=direction, points=used, rms_mm=line.rms,
        length_mm=float(np.ptp(along)), contrast=_median(contrast[sel]),
        width_mm=wmed * mm_per_px, pixel_ends=np.array([pix[0], pix[-1]]), ends=tuple(ends),
    )


# An end of a traced line is taken for where the seam stops (a corner) only
# if the stations over this many px beyond it, all in sight (in the frame,
# clear of the stripes, none skipped), show no gap: ~1.8 mm, past the run's
# own tolerance of 6 px of missed stations.
_END_PX = 12.0


def _visible_ends(t: np.ndarray, good: np.ndarray, sel: np.ndarray, step: float) -> tuple[bool, bool]:
    """Whether each end of the run ``sel`` (indices into the stations ``t``, spaced
    ``step``) is seen to end: the stations over :data:`_END_PX` beyond it are
    contiguous (no stripe rows or frame edge between) and at most one of them
    shows the gap."""
    n = max(3, int(round(_END_PX / step)))
    out = []
    for idx, ref in ((np.arange(sel[0] - 1, sel[0] - 1 - n, -1), sel[0]),
                     (np.arange(sel[-1] + 1, sel[-1] + 1 + n), sel[-1])):
        if idx.min() < 0 or idx.max() >= len(t):
            out.append(False)
            continue
        contiguous = abs(float(t[idx[-1]] - t[ref])) <= (n + 0.5) * step
        out.append(bool(contiguous and np.count_nonzero(good[idx]) <= (1 if n >= 5 else 0)))
    return out[0], out[1]


# --- lines no stripe crosses --------------------------------------------------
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


def dark_mask(image32: np.ndarray, stripe_rows, known=(), mm_per_px: float = 0.147) -> np.ndarray:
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
    dark &= 1 - wide
    clear = int(math.ceil(_STRIPE_CLEAR_PX / _SCALE)) + 1
    for r in stripe_rows:
        r = int(round(r / _SCALE))
        dark[max(r - clear, 0):r + clear + 1, :] = 0
    for line in known:
        if line.pixel_ends is None:
            continue
        a, b = (np.asarray(line.pixel_ends, float) / _SCALE)
        wpx = line.width_mm / mm_per_px / _SCALE if line.width_mm else 4.0
        cv2.line(dark, (int(round(a[0])), int(round(a[1]))), (int(round(b[0])), int(round(b[1]))), 0,
                 thickness=int(math.ceil(wpx + 6)))
    return dark


def find_dark_lines(image32: np.ndarray, head: SensorHead, *, level: float, stripe_rows, z_mm: float,
                    known=(), max_lines: int = 3) -> list[AmbientLine]:
    """Dark gap lines in the ambient image that none of the ``known`` lines explains.

    A RANSAC search over the dark pixels (:func:`dark_mask`) proposes the
    straight dark stretch with the most pixels; it is followed and fitted by
    :func:`trace_dark_line` from a seed in its middle, checked (at least
    :data:`MIN_AMBIENT_ONLY_MM` long, dark, of a gap's width, straight), and
    its pixels removed before the next proposal.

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
    if level < 8.0:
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
    band_rows = 2 * (math.ceil(_STRIPE_CLEAR_PX / _SCALE) + 1) + 1  # a stripe's blanked rows
    rng = np.random.default_rng(0x5EA4)  # the same proposals for the same frame
    traced = 0
    while len(out) < max_lines and traced <= max_lines:
        live = np.flatnonzero(alive)
        if len(live) < 0.6 * min_len:
            break
        prop = _propose_line(xs[live], ys[live], rng, min_len)
        if prop is None:
            break
        p0, d = prop
        dist = (xs - p0[0]) * d[1] - (ys - p0[1]) * d[0]
        inl = alive & (np.abs(dist) <= 3.0)
        along = (xs[inl] - p0[0]) * d[0] + (ys[inl] - p0[1]) * d[1]
        order = np.argsort(along)
        a_sorted = along[order]
        # the longest stretch without a hole longer than a stripe's blanked rows
        # (crossed obliquely, they blank band_rows / |sin| of the line's angle to them)
        hole = min(band_rows / max(abs(d[1]), 1e-3), 2.0 * dark.shape[1]) + 6
        cut = np.flatnonzero(np.diff(a_sorted) > hole)
        lo = np.concatenate([[0], cut + 1])
        hi = np.concatenate([cut + 1, [len(a_sorted)]])
        k = int(np.argmax(a_sorted[hi - 1] - a_sorted[lo]))
        idx = np.flatnonzero(inl)[order[lo[k]:hi[k]]]
        alive[idx] = False  # the proposal's pixels are used up, whatever comes of it
        span = float(a_sorted[hi[k] - 1] - a_sorted[lo[k]])
        # a gap fills every position along its stretch (bar the stripes' rows)
        n_pos = len(np.unique(np.rint(along[order[lo[k]:hi[k]]])))
        if span < min_len or n_pos < 0.6 * min_len:
            continue
        # the stretch's own line (half resolution) seeds the trace at full resolution
        f = _fit(np.column_stack([xs[idx], ys[idx]]))
        if f is None:
            continue
        seed = f.point * _SCALE + 0.5 * (_SCALE - 1)
        d = f.direction
        half_w = max(2.0, 0.5 * float(np.ptp(f.distance(np.column_stack([xs[idx], ys[idx]])))) * _SCALE)
        traced += 1
        line = trace_dark_line(image32, head, seed, d, z_mm=z_mm, stripe_rows=stripe_rows,
                               half_width_px=min(half_w, 8.0), level=level, step_px=_ONLY_STEP_PX, passes=1)
        if line is None or not _plausible_gap(line):
            continue
        if any(_same_line(line, other) for other in found):
            continue
        out.append(line)
        found.append(line)
        # the traced stretch's pixels are used up too (the proposal may have held only part of it)
        a, b = line.pixel_ends / _SCALE
        ab = b - a
        L = float(np.linalg.norm(ab))
        if L > 0:
            u = ab / L
            rel_u, rel_v = xs - a[0], ys - a[1]
            tt = rel_u * u[0] + rel_v * u[1]
            nn = np.abs(-rel_u * u[1] + rel_v * u[0])
            alive &= ~((tt >= -3) & (tt <= L + 3) & (nn <= 0.5 * line.width_mm / mm_per_px + 3))
    return out


_N_PROPOSALS = 48
_PROPOSAL_POINTS = 400


def _propose_line(xs: np.ndarray, ys: np.ndarray, rng: np.random.Generator, min_len: float):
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
    fit = _fit(np.column_stack([sx[sel], sy[sel]]))
    if fit is None:
        return None
    return fit.point, fit.direction


def _plausible_gap(line: AmbientLine) -> bool:
    return (line.length_mm >= MIN_AMBIENT_ONLY_MM and line.contrast >= _ONLY_CONTRAST
            and _ONLY_WIDTH_MM[0] <= line.width_mm <= _ONLY_WIDTH_MM[1] and line.rms_mm <= _ONLY_RMS_MM)


def _same_line(a: AmbientLine, b: AmbientLine, angle_deg: float = 3.0, dist_mm: float = 1.0) -> bool:
    """Two traced lines of the same seam leg: parallel and overlapping."""
    if abs(float(a.direction @ b.direction)) < math.cos(math.radians(angle_deg)):
        return False
    n = np.array([-b.direction[1], b.direction[0]])
    return abs(float((a.point - b.point) @ n)) <= dist_mm
