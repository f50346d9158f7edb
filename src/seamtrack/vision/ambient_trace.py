"""Tracing the seam in the ambient-lit image: the gap's dark line through a known point.

The stripes are only a few millimetres apart, so a direction from their two
crossings is short-based; the gap, though, shows as a dark line over all the
tens of millimetres the camera sees. Starting from a stripe crossing (a pixel
known to lie on the seam), this module

1. finds the line's direction, when it is not known, by a fan search: the
   darkest straight line through the seed against two parallel lines beside
   it (:func:`fan_direction`);
2. follows it (:func:`trace_dark_line`): at stations every :data:`STEP_PX`
   along the line, a profile across it gives the dark run's two edges (half
   way between the skin's level and the groove's floor) and so the gap's
   centre;
3. puts the centres on the skin (at the height the stripes measured there)
   and fits a straight line to them, with outliers (a rivet's rim across the
   profile, the other leg past a corner) rejected.

The rows under the laser stripes are skipped: there the skin is not
ambient-lit only. Finding dark lines no stripe crosses is
:mod:`seamtrack.vision.ambient_detect`'s job.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from seamtrack.geometry import LineFit, fit_line
from seamtrack.sensor.model import SensorHead
from seamtrack.vision import ambient_trace_kernels as kernels
from seamtrack.vision.edge_sampling import crossing_phase_u_px
from seamtrack.vision.numeric import integrated_autocorrelation, median

__all__ = [
    "AmbientLine",
    "ambient_level",
    "ambient_usable",
    "trace_dark_line",
    "fan_direction",
    "ray_darkness",
    "sample",
    "clear_of_stripes",
    "STEP_PX",
    "STRIPE_CLEAR_PX",
    "MIN_LEVEL_DN",
]

STEP_PX = 2.0  # spacing of the profiles along the line
STRIPE_CLEAR_PX = 6.0  # rows either side of a stripe's centre not used (its light reaches ~4 px)
_MIN_CONTRAST = 0.45  # groove darker than the skin beside it by at least this fraction
_MIN_STATIONS = 8
# The stations' widths' residual autocorrelation is summed up to this lag (stations,
# STEP_PX apart): the blur and the paint's texture reach a few px; by 10 stations
# (~3 mm) it is gone.
_WIDTH_MAX_LAG = 10
# No dark line is looked for in a frame whose ambient level is under this (DN):
# the groove's contrast against the skin is then within a few counts of the noise.
MIN_LEVEL_DN = 8.0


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
    station_widths_mm : ndarray, shape (N,) or None
        The dark run's width across the line at each of ``points`` (mm), for
        the gap where the line meets a stripe (:meth:`width_near`).
    width_phase_u_mm : float
        The standard uncertainty of a station's width from the pixels' phase
        against the edges (:mod:`.edge_sampling`): shared by the stations, so it
        does not average down over them (NaN: not known).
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
    ends: tuple[np.ndarray | None, np.ndarray | None] = (None, None)
    station_widths_mm: np.ndarray | None = None
    width_phase_u_mm: float = math.nan

    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def extent(self) -> np.ndarray:
        """The two ends of the stretch seen, shape (2, 2): the rear one (smaller
        along ``direction``) first; points on the fitted line."""
        along = (self.points - self.point) @ self.direction
        ends: np.ndarray = self.point + np.array([along.min(), along.max()])[:, None] * self.direction
        return ends

    def width_near(
        self, point_xy: np.ndarray | Sequence[float], half_length_mm: float
    ) -> tuple[float, float, int] | None:
        """The dark run's width where the line passes ``point_xy``: (width, its standard
        error, the stations' count), mm; None with fewer than :data:`_MIN_STATIONS` within
        ``half_length_mm`` along the line.

        The gap varies along a seam (by design, tenths of a mm over a hundred mm),
        and the stations about a crossing are seldom centred on it: those under the
        stripes' light are left out, so the window reaches further one way. A median
        of the window would read the gap up to a few mm away. The width is read instead
        at the point, from a straight line fitted to the stations' widths along the
        seam (twice clipped at 3 robust sigmas: a station on a rivet's rim or a speck
        of dirt is not the gap).

        Its standard error is that of the fit's value at the point, from the
        residuals' robust sigma, times the square root of their integrated
        autocorrelation: the stations see the ambient light only (no speckle: the
        hangar's light is incoherent), but neighbours a couple of pixels apart share
        the optics' blur and the paint's texture, so they are worth fewer
        independent ones. What the stations share (their pixels' phase against the
        edge, the camera's scale) is not in it.
        """
        if self.station_widths_mm is None:
            return None
        along = (self.points - self.point) @ self.direction
        at = float((np.asarray(point_xy, float)[:2] - self.point) @ self.direction)
        sel = np.abs(along - at) <= half_length_mm
        w = self.station_widths_mm[sel]
        n = len(w)
        if n < _MIN_STATIONS:
            return None
        t = along[sel] - at
        order = np.argsort(t)
        t, w = t[order], w[order]
        X = np.column_stack([np.ones(n), t])
        keep = np.ones(n, bool)
        for _ in range(2):
            beta, *_ = np.linalg.lstsq(X[keep], w[keep], rcond=None)
            r = w - X @ beta
            sigma = 1.4826 * median(np.abs(r[keep] - median(r[keep])))
            new = np.abs(r) <= 3.0 * max(sigma, 1e-6)
            if np.count_nonzero(new) < _MIN_STATIONS or np.array_equal(new, keep):
                break
            keep = new
        beta, *_ = np.linalg.lstsq(X[keep], w[keep], rcond=None)
        r = w[keep] - X[keep] @ beta
        sigma = 1.4826 * median(np.abs(r - median(r)))
        var0 = float(np.linalg.pinv(X[keep].T @ X[keep])[0, 0])  # pinv: never raises on a degenerate spread
        tau = integrated_autocorrelation((r,), _WIDTH_MAX_LAG)
        return float(beta[0]), sigma * math.sqrt(var0 * tau), int(np.count_nonzero(keep))

    def tangent_at(self, point_xy: np.ndarray | Sequence[float]) -> np.ndarray:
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
        out: np.ndarray = d + slope * n
        out = out / np.linalg.norm(out)
        facing: np.ndarray = out if out[0] >= 0 else -out
        return facing


def _level_rows(image32: np.ndarray, rows: int) -> np.ndarray:
    H = image32.shape[0]
    return image32[np.linspace(0, H - 1, rows).astype(int), ::4]


def ambient_level(image32: np.ndarray, rows: int = 8) -> float:
    """Median brightness of a sparse set of image rows (DN): how much ambient light there is."""
    return median(_level_rows(image32, rows).ravel())


# The ambient image is worth reading when the skin stands this far above the
# frame's darkest pixels (the camera's black level, or the groove's floor), DN.
_MIN_AMBIENT_CONTRAST_DN = 8.0
# ... and when that spread is more than noise alone makes: for Gaussian pixel
# noise of sigma the median stands 2.33 sigma above the 1st percentile; 3 sigma
# leaves margin. (Not more: with ambient light the 1st percentile is skin too,
# shot noise, vignetting and the hangar's gradient pull it down by a few sigma,
# and a test at 6 sigma took frames at 30-100 DN of ambient for laser-only ones.)
_NOISE_SPREAD_SIGMAS = 3.0


def ambient_usable(image32: np.ndarray, level: float, rows: int = 8) -> bool:
    """Whether the frame has ambient light to read the skin by: its median
    (``level``) stands clear of its darkest pixels (the black level) by
    :data:`_MIN_AMBIENT_CONTRAST_DN` and by more than the pixel noise alone
    spreads them (:data:`_NOISE_SPREAD_SIGMAS` times the noise of neighbouring
    pixels): a frame lit by the laser alone is black level and noise outside
    the stripes."""
    sample_ = _level_rows(image32, rows)
    dark = float(np.percentile(sample_, 1.0))
    d = np.diff(sample_, axis=1)
    d = d.ravel()
    noise = 1.4826 * median(np.abs(d - np.float32(median(d)))) / math.sqrt(2.0)
    return level - dark >= max(_MIN_AMBIENT_CONTRAST_DN, _NOISE_SPREAD_SIGMAS * noise)


def sample(image32: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Bilinear samples of the image at (u, v) (same shape); NaN outside the frame."""
    shape = u.shape
    if u.size == 0:
        return np.empty(shape, np.float32)  # cv2.remap refuses an empty map
    mu = np.ascontiguousarray(u.reshape(1, -1), dtype=np.float32)
    mv = np.ascontiguousarray(v.reshape(1, -1), dtype=np.float32)
    out = cv2.remap(image32, mu, mv, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
    return out.reshape(shape)


def clear_of_stripes(v: np.ndarray, stripe_rows: Sequence[float], extra_px: float | np.ndarray = 0.0) -> np.ndarray:
    """Which image rows ``v`` lie :data:`STRIPE_CLEAR_PX` (plus ``extra_px``) clear of every stripe's row."""
    ok = np.ones(v.shape, bool)
    for r in stripe_rows:
        ok &= np.abs(v - r) >= STRIPE_CLEAR_PX + extra_px
    return ok


_Fan = tuple[np.ndarray | None, float]


def fan_direction(
    image32: np.ndarray,
    seed: np.ndarray,
    stripe_rows: Sequence[float],
    *,
    half_width_px: float,
    fan_deg: float = 87.0,
    step_deg: float = 1.0,
    reach_px: float = 140.0,
) -> _Fan:
    """Image direction (unit (du, dv), dv <= 0) of the darkest line through ``seed``, and
    its darkness ratio (line / beside it; lower is darker), or (None, 1.0)."""
    coarse = _fan(
        image32,
        seed,
        stripe_rows,
        np.radians(np.arange(-fan_deg, fan_deg + 1e-9, 3.0 * step_deg)),
        half_width_px,
        reach_px,
    )
    if coarse[0] is None:
        return coarse
    phi0 = math.atan2(coarse[0][0], -coarse[0][1])
    fine = np.radians(np.arange(-3.0 * step_deg, 3.0 * step_deg + 1e-9, 0.5 * step_deg)) + phi0
    return _fan(image32, seed, stripe_rows, fine, half_width_px, reach_px)


def ray_darkness(
    image32: np.ndarray,
    start: np.ndarray,
    back: np.ndarray,
    stripe_rows: Sequence[float],
    *,
    half_width_px: float,
    exclude_deg: float = 25.0,
    step_deg: float = 3.0,
    reach_px: float = 60.0,
) -> float:
    """The darkest ray from ``start`` (image px) in any direction but within
    ``exclude_deg`` of ``back`` (the line the point ends): its darkness ratio (ray /
    beside it; lower is darker; inf where no ray can be read). Rays start clear of the
    point by the line's half width and a few px (the line's own end blurs there)."""
    b = np.arctan2(back[1], back[0])
    phis = np.radians(np.arange(0.0, 360.0, step_deg))
    rel = np.angle(np.exp(1j * (phis - b)))
    phis = phis[np.abs(rel) > math.radians(exclude_deg)]
    d = np.stack([np.cos(phis), np.sin(phis)], axis=-1)
    r = np.arange(half_width_px + 4.0, half_width_px + 4.0 + reach_px, 2.0)
    ratio = _ray_ratios(image32, start, d, r, stripe_rows, half_width_px)
    return float(np.min(ratio)) if len(ratio) else math.inf


def _ray_ratios(
    image32: np.ndarray,
    start: np.ndarray,
    d: np.ndarray,
    r: np.ndarray,
    stripe_rows: Sequence[float],
    half_width_px: float,
) -> np.ndarray:
    """Darkness ratio (on the ray / beside it, at ``half_width_px`` + 4 px either side)
    of each ray from ``start`` along the unit directions ``d`` (A, 2), sampled at
    distances ``r`` (px) where the ray and both its sides lie off the stripes' rows;
    inf where fewer than 10 samples read.

    Beside a ray that runs at a slant to the stripes, the samples either side lie rows
    above and below it: the ray's own sample clear of a stripe is not enough, or its
    side samples fall on the laser's light and a ray along the stripe reads as dark as
    a groove (a fan search through a crossing next to a corner's vertex took the
    stripe's direction for the seam's, and the crossing lost its line)."""
    nrm = np.stack([-d[:, 1], d[:, 0]], axis=-1)
    off = half_width_px + 4.0
    u = start[0] + r[None, :] * d[:, :1]
    v = start[1] + r[None, :] * d[:, 1:2]
    ok = clear_of_stripes(v, stripe_rows, off * np.abs(nrm[:, 1:2]))
    on, side1, side2 = (sample(image32, u + s * nrm[:, :1], v + s * nrm[:, 1:2]) for s in (0.0, -off, off))
    valid = ok & np.isfinite(on) & np.isfinite(side1) & np.isfinite(side2)
    n = valid.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        m_on = np.where(valid, on, 0.0).sum(axis=1) / n
        m_side = np.where(valid, 0.5 * (side1 + side2), 0.0).sum(axis=1) / n
        ratio = m_on / m_side
    out: np.ndarray = np.where(n >= 10, ratio, np.inf)
    return out


def _fan(
    image32: np.ndarray,
    seed: np.ndarray,
    stripe_rows: Sequence[float],
    phis: np.ndarray,
    half_width_px: float,
    reach_px: float,
) -> _Fan:
    r = np.concatenate([-np.arange(8.0, reach_px, 2.0)[::-1], np.arange(8.0, reach_px, 2.0)])
    d = np.stack([np.sin(phis), -np.cos(phis)], axis=-1)  # (A, 2) directions, "up" at phi = 0
    ratio = _ray_ratios(image32, seed, d, r, stripe_rows, half_width_px)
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

    def dist(a: int, b: int) -> float:
        t0, t1 = t[gi[a]], t[gi[b - 1]]
        return 0.0 if t0 <= 0 <= t1 else min(abs(t0), abs(t1))

    k = min(range(len(lo)), key=lambda i: dist(int(lo[i]), int(hi[i])))
    return gi[lo[k] : hi[k]]


@dataclass(frozen=True)
class _Pass:
    """One pass of stations along a line: the stations' positions ``t`` (px from the
    seed), which show the gap (``good``), the run kept around the seed (``sel``), its
    gap centres in the image (``pix``), the darkness at each station, the run's
    median width (px), each kept station's width (px) and its edges' sharpness, and
    the image direction the profiles ran across the line (unit)."""

    t: np.ndarray
    good: np.ndarray
    sel: np.ndarray
    pix: np.ndarray
    contrast: np.ndarray
    width_px: float
    step: float
    widths_px: np.ndarray
    edge_steps: np.ndarray
    normal: np.ndarray


def trace_dark_line(
    image32: np.ndarray,
    head: SensorHead,
    seed: np.ndarray,
    direction_px: np.ndarray,
    *,
    z_mm: float,
    stripe_rows: Sequence[float],
    half_width_px: float,
    level: float,
    coarse_first: bool = False,
    step_px: float = STEP_PX,
    passes: int = 2,
) -> AmbientLine | None:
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
    if level < MIN_LEVEL_DN:
        return None
    d = np.asarray(direction_px, float)
    d = d / np.linalg.norm(d)
    seed = np.asarray(seed, float)
    run: _Pass | None = None
    for k in range(passes):
        step = 2.0 * step_px if (coarse_first and k == 0 and passes > 1) else step_px
        run = _stations(image32, seed, d, step, half_width_px, stripe_rows)
        if run is None:
            return None
        # re-centre the profiles on a line fitted in the image for the next pass
        lf = fit_line(run.pix)
        if not lf:
            return None
        d = lf.direction
        seed = lf.point + ((seed - lf.point) @ d) * d
        half_width_px = 0.5 * run.width_px
    if run is None:
        return None
    # a pixel across the line at each station, on the skin: the camera's scale is not
    # the same along the line and across it, nor over the image (perspective and the
    # lens's distortion: 1.7 % between the two directions 60 mm off the reference
    # head's centre, 2.5 % between its centre and its edge), and the width is across
    half = 0.5 * run.normal[None, :]
    across = head.pixel_to_skin(run.pix + half, z_mm)[:, :2] - head.pixel_to_skin(run.pix - half, z_mm)[:, :2]
    return _line_on_skin(run, head.pixel_to_skin(run.pix, z_mm)[:, :2], across)


def _stations(
    image32: np.ndarray,
    seed: np.ndarray,
    d: np.ndarray,
    step: float,
    half_width_px: float,
    stripe_rows: Sequence[float],
) -> _Pass | None:
    """Profiles across the line ``seed + t d`` every ``step`` px, in the frame and clear
    of the stripes; the gap's centre at each, and the run of stations around the seed
    that show it; None where too few do."""
    H, W = image32.shape
    nrm = np.array([-d[1], d[0]])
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
    keep = inside & clear_of_stripes(cv_, stripe_rows, K * abs(nrm[1]))
    t, cu, cv_ = t[keep], cu[keep], cv_[keep]
    if len(t) < _MIN_STATIONS:
        return None
    s = np.arange(-K, K + 1, dtype=float)
    P = sample(image32, cu[:, None] + s[None, :] * nrm[0], cv_[:, None] + s[None, :] * nrm[1])  # (S, 2K+1)
    centre, width, contrast, good, edge_step = _gap_across_profiles(P, K)
    if np.count_nonzero(good) < _MIN_STATIONS:
        return None
    wmed = median(width[good])
    good &= np.abs(width - wmed) <= 0.35 * wmed + 1.0
    sel = _run_around_seed(t, good, max_misses=max(1, math.ceil(6.0 / step - 1e-9)))
    if len(sel) < _MIN_STATIONS:
        return None
    pix = np.column_stack([cu[sel] + centre[sel] * nrm[0], cv_[sel] + centre[sel] * nrm[1]])
    return _Pass(t, good, sel, pix, contrast, wmed, step, width[sel], edge_step[sel], nrm)


def _gap_across_profiles(P: np.ndarray, K: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The dark run in each profile ``P`` (S, 2K+1) across the line: its centre (px
    from the profile's middle), width (px), darkness (1 - floor / skin), whether
    the profile shows a gap at all (dark enough, both edges found) and its edges'
    sharpness (the mean of both edges' steps between the two samples beside the
    half-level crossing, over the edge's contrast: :mod:`.edge_sampling`)."""
    return kernels.gap_across_profiles(np.ascontiguousarray(P, dtype=np.float32), K, _MIN_CONTRAST)


def _robust_line(pts: np.ndarray) -> tuple[LineFit, np.ndarray] | None:
    """A line fitted to ``pts`` (N, 2) with up to three rounds of 3-sigma rejection,
    and the points kept; None where the fit fails or too few points are left."""
    keep = np.ones(len(pts), bool)
    line = None
    for _ in range(3):
        line = fit_line(pts[keep])
        if not line:
            return None
        res = np.abs(line.distance(pts))
        sigma = max(1.4826 * median(res[keep]), 0.01)
        new = res <= 3.0 * sigma
        if np.array_equal(new, keep):
            break
        keep = new
        if np.count_nonzero(keep) < _MIN_STATIONS:
            return None
    assert line is not None  # the loop ran at least once
    return line, keep


def _line_on_skin(run: _Pass, pts: np.ndarray, across: np.ndarray) -> AmbientLine | None:
    """The traced line from the final pass's gap centres on the skin ``pts`` (N, 2); a
    station's width is its width in pixels times what one pixel along the profile
    (``across``, (N, 2): its skin vector at each station) spans across the line on the
    skin."""
    fitted = _robust_line(pts)
    if fitted is None:
        return None
    line, keep = fitted
    ends_px = _visible_ends(run.t, run.good, run.sel, run.step)
    direction = line.direction if line.direction[0] >= 0 else -line.direction
    used = pts[keep]
    along = (used - line.point) @ direction
    scale = np.abs(across @ np.array([-direction[1], direction[0]]))
    # the run's ends, on the fitted line; an end is a visible one (the line stops)
    # only where the stations beyond it are in sight and show no gap
    ends = [
        line.point + ((pts[k] - line.point) @ direction) * direction if visible else None
        for k, visible in ((0, ends_px[0]), (-1, ends_px[1]))
    ]
    if (pts[-1] - pts[0]) @ direction < 0:  # the run was traced backwards: rear end first
        ends = ends[::-1]
    return AmbientLine(
        point=line.point,
        direction=direction,
        points=used,
        rms_mm=line.rms,
        length_mm=float(np.ptp(along)),
        contrast=median(run.contrast[run.sel]),
        width_mm=run.width_px * median(scale),
        pixel_ends=np.array([run.pix[0], run.pix[-1]]),
        ends=(ends[0], ends[1]),
        station_widths_mm=run.widths_px[keep] * scale[keep],
        width_phase_u_mm=_width_phase_u_px(run.edge_steps[keep]) * median(scale[keep]),
    )


def _width_phase_u_px(edge_steps: np.ndarray) -> float:
    """The standard uncertainty (px) the pixels' phase leaves in a width between two
    half-level crossings (:mod:`.edge_sampling`; the two edges' phases taken as
    independent), for edges as sharp as the stations' median step shows."""
    steps = edge_steps[np.isfinite(edge_steps)]
    if len(steps) == 0:
        return math.nan
    return math.sqrt(2.0) * crossing_phase_u_px(median(steps))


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
    for idx, ref in (
        (np.arange(sel[0] - 1, sel[0] - 1 - n, -1), sel[0]),
        (np.arange(sel[-1] + 1, sel[-1] + 1 + n), sel[-1]),
    ):
        if idx.min() < 0 or idx.max() >= len(t):
            out.append(False)
            continue
        contiguous = abs(float(t[idx[-1]] - t[ref])) <= (n + 0.5) * step
        out.append(bool(contiguous and np.count_nonzero(good[idx]) <= (1 if n >= 5 else 0)))
    return out[0], out[1]
