"""Each laser sheet's plane, in the camera frame, from plate views with the laser on.

For each view: the plate's pose (``solvePnP`` with the calibrated camera);
the image region where rays meet the plate's blank band (away from its edges
by ``BAND_CLEARANCE_MM``); the stripes there found coarsely, column by
column, and told apart by their order in the image (the drawing's head says
which laser lies above which); each stripe's sub-pixel centres from the
project's own extractor (:func:`seamtrack.vision.stripes.extract_stripe`) in a
band of rows along it; each centre's ray met with the plate's plane. The
points of every view are then fitted with one plane per laser by
``scipy.optimize.least_squares`` with a robust (soft-L1) loss. A plane needs
points off one line: a set whose points do not span the sheet (all views at
one height, untilted) is refused, judged by the points' spread across the
stripe within the fitted plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import ndimage, optimize, signal

from seamtrack.calibration.errors import CalibrationError
from seamtrack.geometry import Rigid3
from seamtrack.sensor.model import Camera, SensorHead
from seamtrack.vision.calib import StripeBand
from seamtrack.vision.stripes import extract_stripe

__all__ = ["StripeView", "LaserFit", "band_mask", "find_stripes", "stripe_points_3d", "fit_laser_plane", "MIN_SPREAD_MM",
           "MIN_LASER_VIEWS"]

BAND_CLEARANCE_MM = 1.0
_HALF_ROWS = 10  # band rows either side of the coarse stripe (the extractor's window and flanks)
#: Smallest RMS spread (mm) of a laser's points across the stripe, within the plane: below it
#: the points lie on (nearly) one line and the plane's tilt is not pinned down.
MIN_SPREAD_MM = 0.5
MIN_LASER_VIEWS = 3
MIN_POINTS_PER_VIEW = 50


@dataclass(frozen=True)
class StripeView:
    """One laser view's stripe centres (pixels), per laser name."""

    name: str
    pixels: dict  # laser name -> ndarray (N, 2)
    reason: str = ""

    def __bool__(self) -> bool:
        return not self.reason


@dataclass(frozen=True)
class LaserFit:
    """A laser sheet fitted in the camera frame: ``{p : normal . p = offset}``.

    ``cov`` is the covariance of (normal tilt about two axes orthogonal to it, rad;
    offset, mm), clustered by view (points of one view share that view's pose error).
    """

    name: str
    normal: np.ndarray
    offset: float
    rms_mm: float
    n_points: int
    n_views: int
    spread_mm: float
    cov: np.ndarray
    view_rms_mm: dict


@lru_cache(maxsize=4)
def _pixel_rays(camera: Camera) -> np.ndarray:
    return camera.rays(camera.pixel_grid()).astype(np.float64)


def band_mask(T_cam_plate: Rigid3, camera: Camera, band_rect_mm, clearance: float = BAND_CLEARANCE_MM) -> np.ndarray:
    """Pixels whose rays meet the plate inside its blank band, ``clearance`` mm from its edges; (H, W) bool."""
    rays = _pixel_rays(camera)
    n, t = T_cam_plate.R[:, 2], T_cam_plate.t
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (n @ t) / (rays @ n)
    q = (rays * s[..., None] - t) @ T_cam_plate.R
    x0, y0, x1, y1 = band_rect_mm
    return ((s > 0) & (q[..., 0] > x0 + clearance) & (q[..., 0] < x1 - clearance)
            & (q[..., 1] > y0 + clearance) & (q[..., 1] < y1 - clearance))


def _nominal_order(head: SensorHead) -> list[str]:
    """Laser names from the top of the image down, on the drawing's head (at the image's middle column)."""
    rows = [float(head.project_base(head.stripe_on_plane(l, 0.0, 0.0))[1]) for l in head.lasers]
    return [head.lasers[i].name for i in np.argsort(rows)]


def find_stripes(image: np.ndarray, mask: np.ndarray, head: SensorHead, camera: Camera, name: str) -> StripeView:
    """Sub-pixel stripe centres inside ``mask``, by laser (order from the drawing's ``head``).

    ``camera`` is the calibrated camera (for the bands' undistortion); the extractor's
    thresholds are those the vision uses.
    """
    order = _nominal_order(head)
    k = len(order)
    img = image.astype(np.float32)
    sm = ndimage.gaussian_filter1d(img, 1.0, axis=0)
    inside = mask.sum(axis=0)
    vals = img[mask]
    if vals.size < 100:
        return StripeView(name, {}, "the blank band is not in view")
    lo, hi = np.percentile(vals, (50, 99.9))
    prominence = 0.3 * (hi - lo)
    cols, rows = [], []
    for u in np.flatnonzero(inside > 2 * _HALF_ROWS):
        col = np.where(mask[:, u], sm[:, u], lo)
        peaks, _ = signal.find_peaks(col, prominence=prominence, distance=8)
        if len(peaks) == k:
            cols.append(u)
            rows.append(peaks)
    if len(cols) < MIN_POINTS_PER_VIEW:
        return StripeView(name, {}, f"the {k} stripes are not both seen across the blank band "
                                    f"({len(cols)} columns show {k} peaks)")
    cols = np.array(cols)
    rows = np.array(rows, dtype=float)
    max_value = camera.max_value
    out = {}
    H = image.shape[0]
    for j, laser_name in enumerate(order):
        coef = _robust_poly(cols, rows[:, j])
        u_all = np.arange(cols.min(), cols.max() + 1)
        centre = np.polyval(coef, u_all)
        row0 = np.round(centre).astype(int) - _HALF_ROWS
        ok = (row0 >= 0) & (row0 + 2 * _HALF_ROWS < H)
        u_all, row0 = u_all[ok], row0[ok]
        n_rows = 2 * _HALF_ROWS + 1
        vv = row0[None, :] + np.arange(n_rows)[:, None]
        full = mask[vv, u_all[None, :]].all(axis=0)
        u_all, row0 = u_all[full], row0[full]
        if len(u_all) < MIN_POINTS_PER_VIEW:
            return StripeView(name, {}, f"stripe {laser_name} leaves the blank band")
        uu = np.broadcast_to(u_all[None, :].astype(float), (n_rows, len(u_all)))
        vv = (row0[None, :] + np.arange(n_rows)[:, None]).astype(float)
        xn = camera.undistort(np.stack([uu, vv], axis=-1))
        band = StripeBand(head.laser(laser_name), u_all, row0, n_rows, np.polyval(coef, u_all), xn)
        sp = extract_stripe(image, band, max_value=max_value, min_peak=0.04 * max_value, read_noise=1.0)
        pts = sp.points()
        if len(pts) < MIN_POINTS_PER_VIEW:
            return StripeView(name, {}, f"stripe {laser_name}: only {len(pts)} centres")
        out[laser_name] = pts
    return StripeView(name, out)


def _robust_poly(u: np.ndarray, v: np.ndarray, deg: int = 2) -> np.ndarray:
    """A polynomial v(u) fitted with a robust loss (stray peaks do not pull it)."""
    scale = max(float(u.max() - u.min()), 1.0)
    x = (u - u.mean()) / scale
    c0 = np.polyfit(x, v, deg)
    res = optimize.least_squares(lambda c: np.polyval(c, x) - v, c0, loss="soft_l1", f_scale=1.0)
    # back to polynomial in u
    p = np.poly1d(res.x)
    return np.poly1d(p)(np.poly1d([1.0 / scale, -u.mean() / scale])).coeffs


def stripe_points_3d(pixels: np.ndarray, camera: Camera, T_cam_plate: Rigid3) -> np.ndarray:
    """Camera-frame points (N, 3) where the rays of ``pixels`` meet the plate's face."""
    rays = camera.rays(pixels)
    n, t = T_cam_plate.R[:, 2], T_cam_plate.t
    s = (n @ t) / (rays @ n)
    return rays * s[:, None]


def _basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, a)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def fit_laser_plane(name: str, points: list[np.ndarray], views: list[str]) -> LaserFit:
    """One sheet's plane through the points of all views (each (N_i, 3), camera frame).

    Raises :class:`CalibrationError` when the points do not pin a plane down.
    """
    if len(points) < MIN_LASER_VIEWS:
        raise CalibrationError(f"laser {name}: stripe points in only {len(points)} view(s) (need {MIN_LASER_VIEWS})")
    P = np.vstack(points)
    g = np.concatenate([np.full(len(p), i) for i, p in enumerate(points)])
    c = P.mean(axis=0)
    _, s, vt = np.linalg.svd(P - c, full_matrices=False)
    spread = float(s[1] / math.sqrt(len(P)))
    if spread < MIN_SPREAD_MM:
        raise CalibrationError(
            f"laser {name}: the stripe points span only {spread:.3f} mm across the stripe within its plane "
            f"(need {MIN_SPREAD_MM} mm): the sheet's tilt is not pinned down — add plate views at other "
            "heights or tilted (one height only?)")
    n0 = vt[2]
    e1, e2 = _basis(n0)
    d0 = float(n0 @ c)

    def plane(x):
        n = n0 + x[0] * e1 + x[1] * e2
        norm = np.linalg.norm(n)
        return n / norm, x[2] / norm

    def resid(x):
        n, d = plane(x)
        return P @ n - d

    r0 = resid(np.array([0.0, 0.0, d0]))
    scale = max(1.4826 * float(np.median(np.abs(r0 - np.median(r0)))), 1e-4)
    fit = optimize.least_squares(resid, np.array([0.0, 0.0, d0]), loss="soft_l1", f_scale=2.0 * scale,
                                 x_scale=np.array([1e-3, 1e-3, 0.01]))
    n, d = plane(fit.x)
    r = P @ n - d
    inlier = np.abs(r) < 5.0 * scale
    rms = float(np.sqrt(np.mean(r[inlier] ** 2)))
    # clustered (by view) sandwich covariance: the points of one view share its pose error
    J = fit.jac
    bread = np.linalg.pinv(J[inlier].T @ J[inlier])
    meat = np.zeros((3, 3))
    G = len(points)
    for i in range(G):
        sel = inlier & (g == i)
        sg = J[sel].T @ r[sel]
        meat += np.outer(sg, sg)
    cov = bread @ meat @ bread * (G / max(G - 1, 1))
    view_rms = {v: float(np.sqrt(np.mean(r[(g == i) & inlier] ** 2))) if np.any((g == i) & inlier) else math.nan
                for i, v in enumerate(views)}
    if n[2] < 0:  # a consistent sign: the normal's camera-z component positive
        n, d = -n, -d
    return LaserFit(name, n, float(d), rms, int(inlier.sum()), G, spread, cov, view_rms)
