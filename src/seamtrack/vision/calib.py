"""What the vision derives once from a sensor calibration: where to look.

Each laser sheet can only land on a band of image rows: the rows where the
sheet meets a surface between ``z_min_mm`` and ``z_max_mm`` (base frame), for
every column the stripe reaches. Scanning only those bands, rather than the
whole frame, is what makes stripe extraction cheap. The bands come from the
calibrated head alone (pure function of it), and are cached per head.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from seamtrack.sensor.model import LaserPlane, SensorHead

__all__ = ["StripeBand", "VisionGeometry", "vision_geometry"]

# Rows kept either side of the plausible stripe rows: the stripe's own half
# width (a 0.3 mm sheet blurred by the optics is ~ +-4 px at its foot) plus
# the flanks used to estimate the ambient background under it.
_FLANK_PX = 7


@dataclass(frozen=True)
class StripeBand:
    """The image rows one laser stripe can occupy.

    Attributes
    ----------
    laser : LaserPlane
    columns : ndarray, shape (M,)
        Image columns (int) the stripe can reach (|y| <= half length).
    row0 : ndarray, shape (M,)
        First band row of each column (int).
    rows : int
        Band height (rows), the same for every column.
    v_nominal : ndarray, shape (M,)
        Row of the stripe on the nominal skin (z = 0), per column.
    xn : ndarray, shape (rows, M, 2)
        Undistorted normalised camera coordinates of the band's pixel centres:
        a sub-pixel centre in a column is undistorted by interpolating
        between its two rows (the distortion's curvature over one pixel is
        far below a micro-pixel), which spares the iterative undistortion.
    """

    laser: LaserPlane
    columns: np.ndarray
    row0: np.ndarray
    rows: int
    v_nominal: np.ndarray
    xn: np.ndarray
    #: how far (rows, signed) the sheet's light moves in the image per mm a surface lies
    #: below the skin (the groove's floor and walls): 0 where not known
    depth_rows_per_mm: float = 0.0

    def pixel_to_plane(self, head: SensorHead, j: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Base-frame points (N, 3) on this band's sheet for sub-pixel rows ``v`` in band
        columns ``j`` (indices into :attr:`columns`); NaN outside the band."""
        k = v - self.row0[j]
        i = np.floor(k).astype(int)
        inside = (i >= 0) & (i < self.rows - 1)
        i = np.clip(i, 0, self.rows - 2)
        f = (k - i)[:, None]
        xn = self.xn[i, j] * (1.0 - f) + self.xn[i + 1, j] * f
        d = np.column_stack([xn, np.ones(len(xn))]) @ head.T_base_cam.R.T
        o = head.T_base_cam.t
        n = self.laser.normal
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (self.laser.offset - o @ n) / (d @ n)
        p: np.ndarray = o + s[:, None] * d
        p[~inside] = np.nan
        return p

    @property
    def name(self) -> str:
        return self.laser.name

    def pixels(self, image: np.ndarray) -> np.ndarray:
        """The band's pixels of ``image``, shape (rows, M): row ``k`` of column ``j`` is
        ``image[row0[j] + k, columns[j]]`` (one gather through flat indices, kept per
        image width)."""
        w = image.shape[1]
        flat = self._flat.get(w)
        if flat is None:
            flat = (self.row0[None, :] + np.arange(self.rows)[:, None]) * w + self.columns[None, :]
            self._flat[w] = flat
        out: np.ndarray = np.take(image, flat)
        return out

    @functools.cached_property
    def _flat(self) -> dict[int, np.ndarray]:
        return {}


@dataclass(frozen=True)
class VisionGeometry:
    """The stripe bands of a head and the height range they were made for."""

    head: SensorHead
    bands: tuple[StripeBand, ...]
    z_min_mm: float
    z_max_mm: float

    def band(self, name: str) -> StripeBand:
        for b in self.bands:
            if b.name == name:
                return b
        raise KeyError(name)

    @property
    def mm_per_px(self) -> float:
        """Pixel footprint on the nominal skin at the image centre (mm)."""
        cam = self.head.camera
        return float(self.head.T_base_cam.t[2]) / cam.fx


def _stripe_rows(head: SensorHead, las: LaserPlane, z: float, columns: np.ndarray) -> np.ndarray:
    """Row of the stripe on the plane z, at each of ``columns`` (interpolated)."""
    y = np.linspace(-las.half_length_mm - 2.0, las.half_length_mm + 2.0, 401)
    uv = head.project_base(head.stripe_on_plane(las, y, z))
    order = np.argsort(uv[:, 0])
    rows: np.ndarray = np.interp(columns, uv[order, 0], uv[order, 1])
    return rows


@lru_cache(maxsize=16)
def vision_geometry(head: SensorHead, z_min_mm: float = -2.5, z_max_mm: float = 2.5) -> VisionGeometry:
    """Stripe bands of ``head`` for surfaces between ``z_min_mm`` and ``z_max_mm``.

    Where two sheets' bands would overlap, each is cut at the middle between
    their nominal rows, so that no row is searched for two stripes.
    """
    if not z_max_mm > z_min_mm:
        raise ValueError("z_max_mm must exceed z_min_mm")
    cam = head.camera
    all_cols = np.arange(cam.width)
    raw = []
    for las in head.lasers:
        y = np.array([-las.half_length_mm, las.half_length_mm])
        ends = head.project_base(head.stripe_on_plane(las, y, 0.0))[:, 0]
        lo, hi = math.floor(max(ends.min(), 0.0)), math.ceil(min(ends.max(), cam.width - 1))
        cols = all_cols[lo : hi + 1]
        v0 = _stripe_rows(head, las, 0.0, cols)
        v_down = float(np.median(_stripe_rows(head, las, -1.0, cols) - v0))
        va = _stripe_rows(head, las, z_min_mm, cols)
        vb = _stripe_rows(head, las, z_max_mm, cols)
        raw.append((las, cols, v0, np.minimum(va, vb), np.maximum(va, vb), v_down))
    # cut overlapping bands at the middle between neighbouring nominal stripes
    order = np.argsort([np.median(r[2]) for r in raw])
    bounds = {}
    for i, k in enumerate(order):
        las, cols, v0, vlo, vhi, _ = raw[k]
        lo = vlo - _FLANK_PX
        hi = vhi + _FLANK_PX
        if i > 0:
            prev = raw[order[i - 1]]
            mid = 0.5 * (np.interp(cols, prev[1], prev[2]) + v0)
            lo = np.maximum(lo, mid)
        if i < len(order) - 1:
            nxt = raw[order[i + 1]]
            mid = 0.5 * (np.interp(cols, nxt[1], nxt[2]) + v0)
            hi = np.minimum(hi, mid)
        bounds[k] = (lo, hi)
    bands = []
    for k, (las, cols, v0, _, _, v_down) in enumerate(raw):
        lo, hi = bounds[k]
        rows = int(math.ceil(float(np.max(hi - lo)))) + 1
        row0 = np.clip(np.floor(lo).astype(int), 0, max(cam.height - rows, 0))
        rows = min(rows, cam.height)
        uu = np.broadcast_to(cols[None, :].astype(float), (rows, len(cols)))
        vv = row0[None, :] + np.arange(rows)[:, None].astype(float)
        xn = cam.undistort(np.stack([uu, vv], axis=-1))
        xn.setflags(write=False)
        bands.append(StripeBand(las, cols, row0, rows, v0, xn, v_down))
    return VisionGeometry(head, tuple(bands), float(z_min_mm), float(z_max_mm))
