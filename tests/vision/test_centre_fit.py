"""The stripe's centre under speckle (vision.centre_fit, through extract_stripe).

The speckle here is made the textbook way, independently of the renderer's:
a circular complex Gaussian field smoothed by the aperture's blur (a grain of
~``grain`` px), its intensity |E|^2 (fully developed: contrast 1), averaged
over ``looks`` independent patterns (partially developed: contrast
1/sqrt(looks), as the pixel's and the paint's averaging make it).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from seamtrack.vision.calib import vision_geometry
from seamtrack.vision.centre_fit import refine_centres, speckle_contrast
from seamtrack.vision.stripes import extract_stripe, stripe_sigma


def speckle(shape, rng, *, grain_px, looks):
    """Multiplicative speckle of mean 1 and contrast 1/sqrt(looks)."""
    out = np.zeros(shape)
    for _ in range(looks):
        e = rng.standard_normal(shape) + 1j * rng.standard_normal(shape)
        e = gaussian_filter(e.real, grain_px / 2.0) + 1j * gaussian_filter(e.imag, grain_px / 2.0)
        i = np.abs(e) ** 2
        out += i / i.mean()
    return out / looks


def speckled_stripe(head, band, rng, *, sigma_px, looks, grain_px=1.5, peak=700.0, background=200.0, shape="gauss"):
    """A frame with one straight, slightly tilted stripe under speckle, and its true rows."""
    cam = head.camera
    rows = band.v_nominal + 0.4 + 0.002 * (band.columns - band.columns.mean())
    v = np.arange(cam.height, dtype=float)[:, None]
    x = v - rows[None, :]
    if shape == "gauss":
        line = np.exp(-0.5 * (x / sigma_px) ** 2)
    else:  # skewed: the two halves of different widths
        line = np.exp(-0.5 * (x / np.where(x < 0, 0.6 * sigma_px, 1.4 * sigma_px)) ** 2)
    img = np.full((cam.height, cam.width), background, float)
    sp = speckle((cam.height, len(band.columns)), rng, grain_px=grain_px, looks=looks)
    img[:, band.columns] += peak * line * sp
    img += rng.normal(0.0, 2.0, img.shape)  # read noise and the ambient light's shot noise
    return np.clip(np.rint(img), 0, 1023).astype(np.uint16), rows


def _extract(img, band, *, fit=True):
    return extract_stripe(img, band, max_value=1023, min_peak=40.0, read_noise=1.0, speckle_fit=fit)


@pytest.mark.parametrize(
    "sigma_px,looks,gain",
    [
        # partially developed speckle (contrast 0.45-0.71) at stripe widths of 1-2.2 px:
        # on 1-D simulations (width and contrast known) the weighted fit scatters
        # 1.6-2.7 times less than the centroid; 1.4 leaves room for the width and
        # contrast read from the frame and ~5 % sampling error of each scatter
        (1.0, 5, 1.4),
        (1.6, 2, 1.4),
        (2.2, 2, 1.4),
        # fully developed speckle (contrast 1) on a wide line: a grain covers much of
        # the line's core and flanks alike, the width reads ~20 % narrow; the gain is
        # smaller (1.25-1.5 measured on such frames), but there must be one
        (1.6, 1, 1.15),
        (2.2, 1, 1.1),
    ],
)
def test_under_speckle_the_fitted_centres_scatter_far_less_than_the_centroids(head, sigma_px, looks, gain):
    band = vision_geometry(head).band("b")
    # a peak of 250 DN: the speckle's bright grains (up to ~5x the mean) stay below
    # the camera's maximum, so the comparison is the speckle's alone
    img, rows = speckled_stripe(head, band, np.random.default_rng(7), sigma_px=sigma_px, looks=looks, peak=250.0)
    fit, centroid = _extract(img, band), _extract(img, band, fit=False)
    both = fit.valid & centroid.valid
    assert np.count_nonzero(both) > 0.8 * len(rows)
    e_fit = fit.v[both] - rows[both]
    e_c = centroid.v[both] - rows[both]
    assert np.std(e_c) > gain * np.std(e_fit)


def test_without_speckle_the_centroid_stands(head):
    # read noise only: the contrast reads ~0 and the white-noise maximum-likelihood
    # centroid is kept unchanged, column for column
    band = vision_geometry(head).band("a")
    cam = head.camera
    v = np.arange(cam.height, dtype=float)[:, None]
    rows = band.v_nominal + 0.3
    clean = np.full((cam.height, cam.width), 200.0)
    clean[:, band.columns] += 700.0 * np.exp(-0.5 * ((v - rows[None, :]) / 1.2) ** 2)
    clean += np.random.default_rng(4).normal(0.0, 2.0, clean.shape)
    clean = np.clip(np.rint(clean), 0, 1023).astype(np.uint16)
    fit, centroid = _extract(clean, band), _extract(clean, band, fit=False)
    np.testing.assert_array_equal(fit.v, centroid.v)


def test_a_skewed_line_keeps_the_centroids_convention(head):
    # a skewed line's centre depends on the weights; the fit is moved back to the
    # centroid's (the calibration's) convention by a constant: their means agree to
    # the mean's sampling error (~0.6 px scatter / sqrt(900) ~ 0.02 px; 0.05 allowed)
    band = vision_geometry(head).band("b")
    img, rows = speckled_stripe(head, band, np.random.default_rng(11), sigma_px=1.5, looks=2, shape="skewed")
    fit, centroid = _extract(img, band), _extract(img, band, fit=False)
    both = fit.valid & centroid.valid
    assert abs(np.mean(fit.v[both]) - np.mean(centroid.v[both])) < 0.05
    assert np.std(centroid.v[both] - rows[both]) > 1.3 * np.std(fit.v[both] - rows[both])


@pytest.mark.parametrize("looks", [1, 2, 5])
def test_the_speckles_contrast_is_read_from_the_stripe(looks):
    # the relative residuals' column-to-column difference: within 30 % of 1/sqrt(looks)
    # (the median-based variance of a skewed intensity, and the grain's correlation
    # between the columns LAG apart, bias it by up to ~20 %)
    rng = np.random.default_rng(looks)
    M, sigma = 900, 1.4
    o = np.arange(-6, 7, dtype=float)[:, None]
    c = rng.uniform(-0.5, 0.5, M)
    c.sort()  # neighbouring columns at nearly the same phase, as along a real stripe
    line = 700.0 * np.exp(-0.5 * ((o - c[None, :]) / sigma) ** 2)
    W = line * speckle(line.shape, rng, grain_px=1.5, looks=looks) + rng.normal(0, 2.0, line.shape)
    got = speckle_contrast(W, o, c, np.ones(M, bool), sigma)
    assert got == pytest.approx(1.0 / np.sqrt(looks), rel=0.3)


def test_refine_keeps_the_centroid_where_too_few_columns_hold_the_line():
    o = np.arange(-4, 5, dtype=float)[:, None]
    c0 = np.zeros(12)
    W = np.exp(-0.5 * (o / 1.0) ** 2) * np.ones((1, 12)) * 500.0
    np.testing.assert_array_equal(refine_centres(W, o, c0, np.ones(12, bool), 1.0), c0)


@pytest.mark.parametrize("sigma_px,looks,rel", [(1.6, 2, 0.25), (2.2, 2, 0.25), (1.6, 1, 0.3), (2.2, 1, 0.3)])
def test_the_stripes_width_is_read_through_the_speckle(head, sigma_px, looks, rel):
    # a column's own half-maximum width picks a grain: on these frames it reads 40-60 %
    # of the width. The profile averaged over 15 of every third column (45 px, ~20
    # grains) still holds speckle of contrast C / sqrt(15) ~ 0.2-0.26, whose brightest
    # bins narrow the half maximum by ~10 %; and each column is laid at its own
    # centroid, which the speckle moves by s_c (0.7 px at C = 0.71, 1.3 px at C = 1 on
    # a 2.2 px line), narrowing the mean profile to sqrt(sigma^2 - s_c^2): 5-10 % at
    # C = 0.71, up to ~20 % at C = 1 (fully developed speckle) on the widest line
    band = vision_geometry(head).band("a")
    img, _rows = speckled_stripe(head, band, np.random.default_rng(5), sigma_px=sigma_px, looks=looks, peak=250.0)
    assert stripe_sigma(img, band, min_peak=40.0) == pytest.approx(sigma_px, rel=rel)


def test_without_speckle_the_width_is_the_lines(head):
    # a clean line: its half-maximum width is the Gaussian's within the column's pixel
    # sampling (the profile laid at the nearest row: 1/12 px^2 more variance, <= 4 %)
    band = vision_geometry(head).band("b")
    img, _rows = speckled_stripe(head, band, np.random.default_rng(6), sigma_px=1.3, looks=400, peak=500.0)
    assert stripe_sigma(img, band, min_peak=40.0) == pytest.approx(1.3, rel=0.06)
