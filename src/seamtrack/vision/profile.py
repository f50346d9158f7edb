"""Stripe centres to 3-D profiles: pixels -> undistorted rays -> laser sheet -> base frame.

Points are undistorted one by one through the calibrated camera model (never
the whole image), and each ray is cut with its own calibrated laser sheet
(:meth:`SensorHead.pixel_to_plane`), so a profile is a set of base-frame
points (x forward, y left, z up; mm) along the stripe.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from seamtrack.sensor.model import SensorHead
from seamtrack.vision.calib import StripeBand
from seamtrack.vision.numeric import Deferred, median
from seamtrack.vision.stripes import StripePoints

__all__ = ["Profile", "make_profile"]

# A column is "lit" when its peak reaches this fraction of the stripe's
# median peak: the laser's power varies along the stripe by vignetting
# (25 % at the corners), the sheet's fall-off towards its ends (35 %) and
# ripple, so a quarter of the median keeps all of it; in a gap the remaining
# "peak" is ambient contrast, a tenth of the laser's or less.
LIT_FRACTION = 0.25


@dataclass(frozen=True)
class Profile:
    """One stripe's 3-D profile.

    Attributes
    ----------
    laser : str
    stripe : StripePoints
        The pixel-level centres and their quality.
    points : ndarray, shape (M, 3)
        Base-frame points (mm), one per band column; NaN where not lit.
    lit : ndarray of bool, shape (M,)
        Valid centres whose peak reaches :data:`LIT_FRACTION` of the median.
    level : float
        Median peak height of the stripe (DN), 0 if nothing was found.
    slope : Deferred, optional
        Works out :attr:`dz_dv` when first asked.
    """

    laser: str
    stripe: StripePoints
    points: np.ndarray
    lit: np.ndarray
    level: float
    slope: Deferred[np.ndarray] | None = field(default=None, compare=False, repr=False)

    @property
    def dz_dv(self) -> np.ndarray | None:
        """How far each lit point's height moves (mm) with its centre's row (per px):
        what a centre's error does to the profile, shape (M,), NaN where not lit;
        None where not worked out."""
        return self.slope.get() if self.slope is not None else None

    @property
    def n_lit(self) -> int:
        return int(np.count_nonzero(self.lit))


def make_profile(head: SensorHead, stripe: StripePoints, band: StripeBand | None = None) -> Profile:
    """Base-frame profile of one stripe through the calibrated ``head``.

    With the ``band`` the stripe was extracted from, its precomputed
    undistortion is used (same result, a fraction of the time).
    """
    valid = stripe.valid
    level = median(stripe.peak[valid]) if valid.any() else 0.0
    lit = valid & (stripe.peak >= LIT_FRACTION * level)
    pts = np.full((len(stripe.u), 3), np.nan)
    if lit.any():
        if band is not None:
            pts[lit] = band.pixel_to_plane(head, np.flatnonzero(lit), stripe.v[lit])
        else:
            pts[lit] = head.pixel_to_plane(np.column_stack([stripe.u[lit], stripe.v[lit]]), stripe.laser)

    def slope() -> np.ndarray:
        # a row further down: the sheet's triangulation, per px of centre
        if band is not None:
            up = band.pixel_to_plane(head, np.flatnonzero(lit), stripe.v[lit] + 1.0)
        else:
            up = head.pixel_to_plane(np.column_stack([stripe.u[lit], stripe.v[lit] + 1.0]), stripe.laser)
        out = np.full(len(stripe.u), np.nan)
        out[lit] = up[:, 2] - pts[lit, 2]
        return out

    return Profile(stripe.laser, stripe, pts, lit, level, Deferred(slope) if lit.any() else None)
