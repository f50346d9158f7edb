"""Sub-pixel laser stripe centres, one per image column, with their quality.

In each column of a stripe's band (see :mod:`seamtrack.vision.calib`) the
stripe is a bright, roughly Gaussian peak on the ambient-lit skin. Per column:

0. the stripe's width (sigma, px) is measured once over the whole stripe
   (:func:`stripe_sigma`, the half-maximum width of its columns' mean profile);
1. the peak row is the maximum of the band smoothed over three rows;
2. the ambient background under the peak is interpolated linearly between
   the two flanks, beyond the stripe's own +-3 sigma (rows 5-6 px either
   side at the reference head's width);
3. the centre is the maximum-likelihood position of a Gaussian line of the
   measured width: Gaussian-weighted centroids iterated to the zero of the
   correlation's derivative, over a window of +-3 sigma (at least +-3 px).

Per column the quality is the peak height above background, the integrated
intensity, the RMS width and whether the peak saturated. A point is kept
(``valid``) when its peak stands well above the frame's noise and its width
is that of a laser line; speckle spikes (too narrow) and ambient blobs (too
wide) are rejected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from seamtrack.vision import stripe_kernels as kernels
from seamtrack.vision.background_texture import background_autocovariance
from seamtrack.vision.calib import StripeBand
from seamtrack.vision.centre_fit import noise_model, refine_centres
from seamtrack.vision.numeric import Deferred

__all__ = ["StripePoints", "extract_stripe", "stripe_sigma"]

_HALF = 3  # smallest centroid window half width, px (3 sigma of the reference head's line)
_FLANK = (5, 6)  # nearest background flank rows either side of the peak
_SIGMA_NOMINAL = 1.05  # px: the reference head's 0.3 mm line blurred by the optics, when none is measured
_FLANK_TOLERANCE = 0.3  # largest relative difference of the two flanks (paint texture is ~4 %)


@dataclass(frozen=True)
class StripePoints:
    """Per-column stripe centres of one laser.

    All arrays have shape (M,), one entry per column of the stripe's band.

    Attributes
    ----------
    laser : str
    u : ndarray of float
        Column (pixel centre), px.
    v : ndarray of float
        Sub-pixel centre row, px (NaN where no valid point).
    peak : ndarray
        Peak height above the background, DN.
    amplitude : ndarray
        Background-free intensity summed across the stripe, DN*px (0 where
        nothing was found).
    width : ndarray
        RMS width of the peak across the stripe, px.
    background : ndarray
        Ambient level under the peak, DN.
    saturated : ndarray of bool
        The peak reached the camera's maximum value.
    valid : ndarray of bool
    sigma_px : float
        The stripe's measured width (Gaussian sigma, px) the window followed.
    texture : Deferred, optional
        Works out :attr:`bg_acov_px2` when first asked (a second centre fit: only a
        crossing's flush needs it).
    """

    laser: str
    u: np.ndarray
    v: np.ndarray
    peak: np.ndarray
    amplitude: np.ndarray
    width: np.ndarray
    background: np.ndarray
    saturated: np.ndarray
    valid: np.ndarray
    sigma_px: float = math.nan
    texture: Deferred[np.ndarray] | None = field(default=None, compare=False, repr=False)

    @property
    def bg_acov_px2(self) -> np.ndarray:
        """Autocovariance along the stripe (lags 0.., px^2) of the centres' error from
        the ambient background's texture under the window
        (:mod:`seamtrack.vision.background_texture`); empty where not known."""
        return self.texture.get() if self.texture is not None else np.zeros(0)

    @property
    def n_valid(self) -> int:
        return int(np.count_nonzero(self.valid))

    def points(self) -> np.ndarray:
        """Valid centres as pixels (N, 2) = (u, v)."""
        return np.column_stack([self.u[self.valid], self.v[self.valid]])


def stripe_sigma(image: np.ndarray, band: StripeBand, *, min_peak: float, reach: int = 9) -> float | None:
    """The stripe's width in the image: the Gaussian sigma (px) equivalent to the
    full width at half maximum of its mean profile across the line.

    Each column with a clear peak is laid at its centroid's row and averaged with
    its neighbours along the stripe (:data:`_WIDTH_COLUMNS`), and the widths of
    these averaged profiles are averaged (the middle half): speckle multiplies
    each column's profile by its own random field, which narrows a column's
    half-maximum width (it picks a grain) but averages out of the mean. Per column the
    background is the lower of the two rows ``reach`` px either side of the peak
    (clear of a stripe up to sigma ~3 px). None where too few columns show a peak
    (no stripe).
    """
    # every third column: a few hundred columns pin the width down far better
    # than it is needed, at a third of the cost
    return _sigma_of(band.pixels(image)[:, ::3].astype(np.float32), min_peak=min_peak, reach=reach)


# columns (of every third) averaged along the stripe for its width: 45 px of
# stripe, several speckle grains, over which its place in the pixels hardly changes
_WIDTH_COLUMNS = 15


def _sigma_of(B: np.ndarray, *, min_peak: float, reach: int) -> float | None:
    """:func:`stripe_sigma` on the band's pixels ``B`` (rows, columns), float32.

    Each column with a clear peak is laid at its own centroid's row (within half a
    pixel of it: a spread of 1/12 px^2, 4 % on the narrowest line; not at its
    brightest row, which under speckle is a bright grain's) and averaged with its
    neighbours along the stripe (:data:`_WIDTH_COLUMNS`), so that the speckle (each
    column's own random factor, which narrows a column's half-maximum width: it
    picks a grain) averages out of the profile the width is read on; the widths are
    read in a compiled kernel (:func:`~seamtrack.vision.stripe_kernels.averaged_half_widths`).
    """
    reach = min(reach, (B.shape[0] - 3) // 2)
    n_ok, fwhm = kernels.averaged_half_widths(np.ascontiguousarray(B), reach, float(min_peak), _WIDTH_COLUMNS)
    if n_ok < 10:
        return None
    fwhm = fwhm[np.isfinite(fwhm)]
    if len(fwhm) < 10:
        return None
    # the mean of the middle half: as robust as the median to the columns a
    # gap, a rivet or a speckle grain spoils, and continuous in the pixels
    # (a median jumps between columns, and the whole stripe's centres with it)
    q = np.sort(fwhm)
    mid = q[len(q) // 4 : len(q) - len(q) // 4]
    return float(mid.mean()) / (2.0 * math.sqrt(2.0 * math.log(2.0)))


def _truncated_rms(sigma: float, half: int) -> float:
    """RMS width of a Gaussian of ``sigma`` (px) sampled on pixels and cut at +-(half + 0.5)."""
    o = np.arange(-half, half + 1, dtype=float)
    w = np.exp(-0.5 * (o / sigma) ** 2)
    return float(np.sqrt((w * o * o).sum() / w.sum()))


def extract_stripe(
    image: np.ndarray,
    band: StripeBand,
    *,
    max_value: int,
    min_peak: float,
    read_noise: float,
    albedo_correction: bool = True,
    sigma_px: float | None = None,
    speckle_fit: bool = True,
) -> StripePoints:
    """Sub-pixel centres of one stripe in its band of ``image``.

    Parameters
    ----------
    image : ndarray, shape (H, W), integer
    band : StripeBand
    max_value : int
        The camera's saturation value.
    min_peak : float
        Smallest peak height above the background (DN) for a point to count.
    read_noise : float
        Noise of a dark pixel (DN), used in the peak threshold.
    sigma_px : float, optional
        The stripe's width (Gaussian sigma, px); measured from the image
        (:func:`stripe_sigma`) when not given.
    speckle_fit : bool
        Fit each column's centre under the stripe's own speckle
        (:func:`~seamtrack.vision.centre_fit.refine_centres`); False: the
        centroid alone (for comparison).

    The centre is the zero of the derivative of the column's correlation with
    a Gaussian of the stripe's own measured width: the maximum-likelihood
    position of a Gaussian line in white noise, which reaches the Cramér–Rao
    bound. It is found by Gaussian-weighted centroids, each step moved twice
    the centroid's offset (for a Gaussian line weighted by its own width the
    centroid moves half the way to the centre). The window (+-3 sigma) and
    the background's flanks (beyond it) follow the measured width. Under
    speckle the centroid is then refined by a fit weighted by each pixel's
    noise, the speckle's included (:mod:`seamtrack.vision.centre_fit`).
    """
    cols = band.columns
    n = band.rows
    B = kernels.band_pixels(image, band.row0, cols, n)  # (n, M) float32
    sig = sigma_px if sigma_px is not None else _sigma_of(B[:, ::3], min_peak=min_peak, reach=9)
    sig = _SIGMA_NOMINAL if sig is None or not math.isfinite(sig) else min(max(sig, 0.5), 3.0)
    half_w = max(_HALF, int(math.ceil(3.0 * sig)))
    f0 = max(_FLANK[0], half_w + 2)
    f1 = f0 + 1
    j = np.arange(B.shape[1])
    p = _peak_rows(B, half_w, f1)
    fl, fr, bg_mid, bg_slope = _background(B, p, f0, f1, albedo_correction)
    # window of +-(half_w + 1) rows around the integer peak, less the background
    offs = np.arange(-half_w - 1, half_w + 2)
    # laser light is proportional to the paint's albedo, as the ambient light
    # is: with ``albedo_correction`` the window is divided by the (linear)
    # background, which removes the bias a paint-texture gradient across the
    # stripe puts on its centre
    W = kernels.window(B, p, half_w, bg_mid, bg_slope, albedo_correction)
    peak_val = B[p, j]
    peak = peak_val - bg_mid
    o = offs.astype(np.float32)
    c2 = _centre(W, o, sig)
    width, s1 = kernels.rms_width(W, o, c2, half_w)
    rms0 = _truncated_rms(sig, half_w)
    threshold = max(min_peak, 8.0 * read_noise)
    # flanks that disagree mean the background under the peak is unknown
    # (a dark gap or a rivet's rim runs through one flank): reject the point
    flat_flanks = np.abs(fl - fr) <= _FLANK_TOLERANCE * np.maximum(fl, fr) + 8.0 * read_noise + 2.0
    valid = (
        (peak > threshold)
        & (s1 > 0)
        & np.isfinite(c2)
        & flat_flanks
        & (width > max(0.45 * rms0, 0.3))
        & (width < 2.0 * rms0 + 0.6)
        & (p >= half_w + 1)
        & (p <= n - half_w - 2)
    )
    usable = B[np.clip(p[None, :] + offs[:, None], 0, n - 1), j[None, :]] < max_value  # the window's pixels

    model = noise_model(W, o[:, None], c2, valid, sig, usable) if speckle_fit else None

    def centre_of(window: np.ndarray, fit: np.ndarray, start: np.ndarray | None = None) -> np.ndarray:
        """The centres of ``window`` as the stripe's own are found (weighed by its noise),
        the speckle fit on the columns ``fit``."""
        c = _centre(window, o, sig) if start is None else start
        return refine_centres(window, o[:, None], c, fit, sig, usable, model) if model is not None else c

    c2 = centre_of(W, valid, c2)
    v = np.where(valid, band.row0 + p + c2, np.nan)
    texture = Deferred(
        lambda: background_autocovariance(
            image, band.row0, cols, p, c2, W, valid, half_w, f0, f1, albedo_correction, centre_of
        )
    )
    return StripePoints(
        laser=band.name,
        u=cols.astype(float),
        v=v,
        peak=peak.astype(float),
        amplitude=np.where(s1 > 0, s1, 0.0).astype(float),
        width=width.astype(float),
        background=bg_mid.astype(float),
        saturated=peak_val >= max_value,
        valid=valid,
        sigma_px=float(sig),
        texture=texture,
    )


def _peak_rows(B: np.ndarray, half_w: int, f1: int) -> np.ndarray:
    """The brightest row (1-2-1 smoothed) of each band column ``B`` (n, M), kept far
    enough from the band's ends for the window and, where the band allows, the flanks."""
    n = B.shape[0]
    lo = half_w + 1
    edge = max(f1, lo) if n - 2 * max(f1, lo) > 2 else max(lo, 1)
    peak: np.ndarray = kernels.peak_rows(B, edge)  # peak row within the band
    return peak


def _background(
    B: np.ndarray, p: np.ndarray, f0: int, f1: int, albedo_correction: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The background under each column's peak: linear between the flanks (rows
    ``f0``, ``f1`` either side of the peak ``p``). Returns the left and right flanks,
    the background at the peak and its slope (DN per row)."""
    # with the albedo correction the slope, which it scales the line by, is taken
    # from three columns (its noise would otherwise spread a wide line's centre)
    fl, fr, bg_slope = kernels.flanks(B, p, f0, f1, albedo_correction and B.shape[1] > 2)
    return fl, fr, 0.5 * (fl + fr), bg_slope


def _centre(W: np.ndarray, o: np.ndarray, sig: float) -> np.ndarray:
    """Sub-pixel centre (rows from the integer peak) of each column of the window ``W``
    (rows at offsets ``o``, shape (2 half_w + 3,)): Gaussian-weighted centroids of
    the stripe's width ``sig``, each step moved twice the centroid's offset."""
    # first centroid on the plain +-half_w window
    c = kernels.first_centroid(W, o)
    inv2s2 = np.float32(0.5 / (sig * sig))
    for _ in range(3):  # one step is exact for a Gaussian line; three for other shapes and noise
        # numpy's float32 exp (its SIMD rounding): the centres stay what they were
        g = np.exp(kernels.gauss_arg(o, c, inv2s2))
        c = kernels.centroid_step(W, g, o, c)
    return c
