"""The ambient texture's pull on the stripe's centres, told from the rows beside it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from seamtrack.vision.background_texture import step_variance
from seamtrack.vision.calib import vision_geometry
from seamtrack.vision.stripes import extract_stripe

SIGMA_PX = 1.05  # the reference head's line in the image (test_stripes.py)


def _frames(head, band, *, texture, speckle, seed):
    """The same stripe (and speckle) on a textured and on a flat ambient background:
    the difference of their centres is what the texture alone does."""
    cam = head.camera
    rng = np.random.default_rng(seed)
    v = np.arange(cam.height, dtype=float)[:, None]
    rows = band.v_nominal + rng.uniform(-0.5, 0.5) + 0.002 * np.arange(len(band.columns))
    line = np.zeros((cam.height, cam.width))
    line[:, band.columns] = 500.0 * np.exp(-0.5 * ((v - rows[None, :]) / SIGMA_PX) ** 2)
    if speckle:
        # fully developed speckle averaged by the pixel: gamma intensity of contrast 0.5,
        # its grain a pixel or two
        grain = rng.gamma(4.0, 0.25, size=line.shape)
        line *= ndimage.gaussian_filter(grain, 0.7) / ndimage.gaussian_filter(grain, 0.7).mean()
    # paint grain: blurred white noise, 3 px (0.45 mm) and 12 px, 6 % of a 350 DN level
    tex = sum(
        w * ndimage.gaussian_filter(rng.standard_normal(line.shape), s, mode="wrap") for s, w in ((3, 1.0), (12, 0.6))
    )
    tex *= texture / tex.std()
    flat = 350.0 + line
    textured = 350.0 * (1.0 + tex) + line

    def frame(x):
        return np.clip(np.rint(x), 0, 1023).astype(np.uint16)

    return frame(textured), frame(flat)


@pytest.mark.parametrize("speckle", [False, True])
def test_the_told_spread_of_the_centres_error_is_the_one_the_texture_makes(head, speckle):
    band = vision_geometry(head).band("b")
    ratios = []
    for seed in range(6):
        textured, flat = _frames(head, band, texture=0.06, speckle=speckle, seed=seed)
        a = extract_stripe(textured, band, max_value=1023, min_peak=40.0, read_noise=1.0)
        b = extract_stripe(flat, band, max_value=1023, min_peak=40.0, read_noise=1.0)
        d = a.v - b.v
        d = d[np.isfinite(d)]
        d = d - d.mean()
        assert len(a.bg_acov_px2) >= 3
        ratios.append(math.sqrt(a.bg_acov_px2[0]) / float(np.sqrt(np.mean(d * d))))
    # One pseudo-row of ~700 columns against the stripe's own ~700: the texture's 3 px
    # blur correlates the moves over ~2 sqrt(pi) 3 ~ 11 columns, ~65 independent values
    # a row, each spread's estimate within ~9 % (1 sigma), their ratio within ~12 %; six
    # frames pooled: within ~5 %. The 0.85-1.18 band is 3 sigma of that; it catches a
    # plain centroid's pull taken for the speckle fit's (a quarter of it) and the fit
    # weighed by a noise the added background inflates (0.8 of it).
    assert 0.85 < float(np.exp(np.mean(np.log(ratios)))) < 1.18, ratios


def test_the_pixels_white_noise_is_taken_off_what_the_texture_tells(head):
    # the same textured frame with and without 6 DN of white noise (the shot noise of a
    # 350 DN level): the noise moves each centre by ~0.013 px, independently from column
    # to column; taken off, the told spread stays the texture's (0.022-0.028 px here).
    # Left in, it would add ~0.013 px in quadrature: +15 % or more. Bound 10 %.
    band = vision_geometry(head).band("b")
    rng = np.random.default_rng(8)
    for seed in range(3):
        textured, _flat = _frames(head, band, texture=0.06, speckle=False, seed=seed)
        noisy = np.clip(np.rint(textured + rng.normal(0.0, 6.0, textured.shape)), 0, 1023).astype(np.uint16)
        clean = extract_stripe(textured, band, max_value=1023, min_peak=40.0, read_noise=1.0).bg_acov_px2
        told = extract_stripe(noisy, band, max_value=1023, min_peak=40.0, read_noise=1.0).bg_acov_px2
        assert len(clean) >= 3 and len(told) >= 3
        assert math.sqrt(told[0]) == pytest.approx(math.sqrt(clean[0]), rel=0.10)


def test_the_texture_term_weighs_the_points_as_the_step_fit_does():
    # the step's linear weights (crossings._texture_u) reproduce the fitted step
    from seamtrack.vision.crossings import _robust_step_fit

    rng = np.random.default_rng(2)
    y = np.concatenate([np.linspace(-26, -1, 120), np.linspace(1, 26, 120)])
    right = y > 0
    z = 0.002 * y + 1e-4 * y * y + 0.07 * right + 0.01 * rng.standard_normal(len(y))
    fit = _robust_step_fit(y, z, right, 0.0, 0.005)
    assert fit is not None
    _c0, _c1, step, _rms, keep, _u = fit
    t = y[keep]
    X = np.column_stack([np.ones(len(t)), t, t * t, right[keep].astype(float)])
    weights = np.linalg.solve(X.T @ X, X.T)[-1]
    assert float(weights @ z[keep]) == pytest.approx(step, abs=1e-12)
    # white centre errors of 1 px^2 on heights moving 0.3 mm a px: the step's variance
    # is the weights' sum of squares times 0.09
    var = step_variance(weights, np.flatnonzero(keep), np.full(int(keep.sum()), 0.3), np.array([1.0]))
    assert var == pytest.approx(0.09 * float(weights @ weights))


def test_step_variance_is_the_linear_estimates_variance_under_the_autocovariance():
    w = np.array([0.5, -0.25, 1.0, 2.0])
    index = np.array([0, 1, 5, 6])
    dz = np.full(4, 0.3)
    # white: sum (w dz)^2 sigma^2
    assert step_variance(w, index, dz, np.array([0.04])) == pytest.approx(0.04 * float(np.sum((w * 0.3) ** 2)))
    # correlated at lag 1 only: neighbours (0, 1) and (5, 6) add 2 w_i w_j dz^2 gamma_1
    g = np.array([0.04, 0.01])
    want = 0.09 * (0.04 * np.sum(w * w) + 2 * 0.01 * (w[0] * w[1] + w[2] * w[3]))
    assert step_variance(w, index, dz, g) == pytest.approx(float(want))
    assert math.isnan(step_variance(w, index, dz, np.zeros(0)))
