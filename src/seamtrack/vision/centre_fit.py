"""The stripe's centre under speckle: each column's profile fitted with the noise the light has.

A laser line on painted metal is seen through speckle: the coherent light's
intensity is multiplied, pixel by pixel, by a random field of mean 1 and
contrast C (its standard deviation over its mean), which the optics set
(:mod:`seamtrack.sim.noise` derives it; 0.2-1 on real heads). A pixel's
intensity then scatters by C times its own level, far above the read and shot
noise wherever the line is bright. The Gaussian-weighted centroid
(:func:`seamtrack.vision.stripes.extract_stripe`) is the maximum-likelihood
centre for noise of one level in every pixel; under speckle it leans on the
line's core, whose pixels carry the most noise, and its scatter grows with C.

Here each column's centre and amplitude are fitted to the line's profile (a
Gaussian of the stripe's measured width) by weighted least squares, each pixel
weighted by the inverse of its variance

    V = (C m)^2 + s_a^2        (m: the fitted profile at the pixel)

— iteratively reweighted Gauss-Newton from the centroid, the weights
following the fit. The flanks, where the profile is steep and the speckle's
share small, then carry the centre. It takes :data:`_ITERATIONS` steps of at
most :data:`_STEP_MAX` each, not the fit to convergence: the weights take each
pixel's speckle as independent, and under a grain it is not, so the converged
fit locks some columns onto a bright grain beside the centre. On the synthetic
lines of the tests (C 0.45-1, σ 1-2.2 px) one step scatters 0.46 px, two or
three 0.34-0.35, four and more 0.40-0.41 (the centroid: 0.71). On
1-D simulations of speckled Gaussian, top-hat and skewed lines (grain 0.8-4 px,
C 0.45-1; width and contrast known) the centre's scatter falls 1.6-2.7 times;
where no speckle is seen (C < 0.05) the centroid, the white-noise
maximum-likelihood centre, stands.

C and s_a are read from the stripe itself, never assumed:

- C from the core pixels' relative residuals, differenced between columns a few
  pixels apart (:data:`_LAG`, beyond a speckle grain), so that what the profile
  model misses (a top-hat or skewed line), nearly the same in both, cancels and
  what changes from column to column (the speckle) remains
  (:func:`speckle_contrast`);
- s_a from the window's outer rows, where the line has no light left.

The fit needs the stripe's true width: under speckle a column's half-maximum
width is too narrow (it picks a grain), so
:func:`seamtrack.vision.stripes.stripe_sigma` reads the width on profiles
averaged along the stripe.

A line that is not Gaussian (skewed, a gloss lobe) has a centre that depends
on the weights: the fit and the centroid disagree by a constant along the
stripe. The calibration, and the head's laser planes, hold the centroid's
convention; the fit is moved back to it by the two estimators' mean
difference over the stripe's columns (a constant per stripe, so it changes
no flush, no gap and no shape).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import median_filter

from seamtrack.vision.stripe_kernels import profile_amplitudes, speckle_fit_columns, speckle_lag_moments

__all__ = ["refine_centres", "speckle_contrast", "noise_model", "NoiseModel"]

# columns apart for the speckle's column-to-column difference (px): beyond a
# grain (0.8-4 px on the sensor), close enough that the line's place in the pixels
# (its phase), and with it the profile model's misfit, is the same
_LAG = 4
# the core whose relative residuals show the speckle: the profile above half its peak
_CORE = 0.5
# the largest relative difference of two columns' residuals taken for speckle (an
# exponential intensity's difference exceeds it once in e^6 ~ 400)
_D_MAX = 6.0
# the largest contrast the fit trusts (fully developed speckle is 1; a misread above it)
_C_MAX = 1.5
_ITERATIONS = 3
# columns of the running median of the stripe's power: a few speckle
# grains, far fewer than a panel's columns
_SMOOTH = 15
# the fit's step and its distance from the centroid, at most (px): beyond, the
# column is not one line (a glint, a second peak) and the centroid stands
_STEP_MAX = 0.5
_MOVE_MAX = 1.5


def speckle_contrast(
    W: np.ndarray, o: np.ndarray, c: np.ndarray, ok: np.ndarray, sigma: float, usable: np.ndarray | None = None
) -> float:
    """The speckle's contrast C of a stripe, from its window ``W`` (rows at offsets
    ``o`` from each column's integer peak, shape (R, 1)), the columns' centres ``c``
    and the columns ``ok`` that hold the line (``usable``: the pixels not
    saturated); 0 where too few columns tell it.

    The relative residuals of the core pixels against the line's Gaussian profile
    at each column's centre, scaled to the stripe's smooth power (a running median
    of the columns' amplitudes: a column's own amplitude would take up its
    speckle's mean), differenced between columns :data:`_LAG` apart: what the
    profile model misses (a top-hat or skewed line) is nearly the same in both and
    cancels, and the variance of a difference of two independent speckles is 2 C^2
    (whatever their distribution: the mean square, not a median, which the
    speckle's skewed intensity would bias; differences beyond :data:`_D_MAX` are
    not speckle but a column the line left). Each column's own centre takes up a
    little of its speckle, so C reads somewhat low; the fit depends little on it."""
    idx = np.flatnonzero(ok)
    if len(idx) <= _LAG + 30:
        return 0.0
    o0, inv2s2 = _unit_rows(o), 0.5 / (sigma * sigma)
    Wc = np.ascontiguousarray(W, dtype=np.float32)
    cc = np.ascontiguousarray(c, dtype=np.float64)
    amp = profile_amplitudes(Wc, o0, cc, idx, inv2s2)
    # the power along the stripe, smooth: a column's own amplitude holds its speckle
    power = median_filter(amp, size=min(_SMOOTH, len(idx) | 1), mode="nearest")
    ok_px = usable if usable is not None else np.ones(W.shape, bool)
    ss, n = speckle_lag_moments(Wc, o0, cc, idx, np.ascontiguousarray(ok_px), inv2s2, power, _CORE, _LAG, _D_MAX)
    if n < 30:
        return 0.0
    c2 = ss / n / 2.0
    return float(min(np.sqrt(max(c2, 0.0)), _C_MAX))


def _unit_rows(o: np.ndarray) -> float:
    """The first offset of the window's rows, which the kernels take one pixel apart."""
    rows = np.asarray(o, dtype=np.float64).ravel()
    if len(rows) > 1 and not np.allclose(np.diff(rows), 1.0):
        raise ValueError("the window's rows must be one pixel apart")
    return float(rows[0])


@dataclass(frozen=True)
class NoiseModel:
    """A stripe's noise as :func:`refine_centres` weighs its pixels: the speckle's
    contrast and the additive (read, shot, quantisation) variance, DN^2."""

    contrast: float
    additive_var: float


def noise_model(
    W: np.ndarray, o: np.ndarray, c0: np.ndarray, ok: np.ndarray, sigma: float, usable: np.ndarray | None = None
) -> NoiseModel:
    """The stripe's :class:`NoiseModel`, read from its window (as :func:`refine_centres`)."""
    contrast = speckle_contrast(W, o, c0, ok, sigma, usable)
    # the additive noise: the window's outer rows, where the line is down to exp(-4.5) or less
    outer = np.flatnonzero(np.abs(o[:, 0]) >= 3.0 * sigma)
    tail = W[outer[:, None], np.flatnonzero(ok)[None, :]] if len(outer) else W[:0]
    s_a2 = float(np.median(tail * tail) / 0.455) if tail.size >= 30 else 1.0
    return NoiseModel(contrast, max(s_a2, 1.0))  # at least the camera's quantisation and read noise (DN^2)


def refine_centres(
    W: np.ndarray,
    o: np.ndarray,
    c0: np.ndarray,
    ok: np.ndarray,
    sigma: float,
    usable: np.ndarray | None = None,
    model: NoiseModel | None = None,
) -> np.ndarray:
    """Each column's centre (rows from its integer peak) fitted under the stripe's
    own speckle (the module's docstring), in the convention of the centroid ``c0``.

    Parameters
    ----------
    W : ndarray, shape (R, M)
        The stripe's window, background taken off, rows at offsets ``o`` (R, 1).
    c0 : ndarray, shape (M,)
        The Gaussian-weighted centroids: the start and the convention.
    ok : ndarray of bool, shape (M,)
        Columns that hold the line (the speckle's contrast and the convention are
        read on them).
    sigma : float
        The stripe's width (Gaussian sigma, px).
    usable : ndarray of bool, shape (R, M), optional
        The pixels the fit may use: a saturated pixel says only that the light
        reached the camera's maximum, and takes no weight.

    model : NoiseModel, optional
        The pixels' noise to weigh them by; read from ``W`` (:func:`noise_model`)
        when not given (a window with a background added,
        :mod:`seamtrack.vision.background_texture`, is weighed as the stripe's own).

    Where the speckle is too faint to tell (C < 0.05) or the fit leaves its column's
    line, the centroid stands.
    """
    if np.count_nonzero(ok) < 2 * _LAG + 10:
        return c0
    m = model if model is not None else noise_model(W, o, c0, ok, sigma, usable)
    contrast, s_a2 = m.contrast, m.additive_var
    if contrast < 0.05:
        return c0
    inv2s2 = 0.5 / (sigma * sigma)
    # the fit runs on the columns that hold the line only, compiled
    idx = np.flatnonzero(ok)
    ok_px = usable if usable is not None else np.ones(W.shape, bool)
    ck, a = speckle_fit_columns(
        np.ascontiguousarray(W, dtype=np.float32),
        _unit_rows(o),
        np.ascontiguousarray(c0, dtype=np.float64),
        idx,
        np.ascontiguousarray(ok_px),
        inv2s2,
        float(contrast * contrast),
        s_a2,
        _ITERATIONS,
        _STEP_MAX,
    )
    c = c0.astype(np.float64).copy()
    c[idx] = ck
    amp = np.zeros(len(c0))
    amp[idx] = a
    moved = ok & np.isfinite(c) & (np.abs(c - c0) <= _MOVE_MAX) & (amp > 0)
    both = moved
    if np.count_nonzero(both) < 10:
        return c0
    # back to the centroid's convention: the estimators' mean difference on the
    # stripe (the middle half of the columns: as robust as a median, and smooth)
    d = np.sort(c[both] - c0[both])
    shift = float(d[len(d) // 4 : len(d) - len(d) // 4].mean())
    out: np.ndarray = np.where(moved, c - shift, c0).astype(c0.dtype)
    return out
