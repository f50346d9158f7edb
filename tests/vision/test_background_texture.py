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
    for seed in range(3):
        textured, flat = _frames(head, band, texture=0.06, speckle=speckle, seed=seed)
        a = extract_stripe(textured, band, max_value=1023, min_peak=40.0, read_noise=1.0)
        b = extract_stripe(flat, band, max_value=1023, min_peak=40.0, read_noise=1.0)
        d = a.v - b.v
        d = d[np.isfinite(d)]
        d = d - d.mean()
        assert len(a.bg_acov_px2) >= 3
        ratios.append(math.sqrt(a.bg_acov_px2[0]) / float(np.sqrt(np.mean(d * d))))
    # One pseudo-row of ~700 columns against the stripe's own ~700: a texture correlated
    # over ~5 columns gives ~140 independent values each, each spread's estimate within
    # ~6 % (1 sigma), their ratio within ~9 %; three frames pooled: within ~5 %. The
    # 0.85-1.18 band is 3 sigma of that; it catches a plain centroid's pull taken for the
    # speckle fit's (a quarter of it) and the fit weighed by a noise the added
    # background inflates (0.8 of it).
    assert 0.85 < float(np.exp(np.mean(np.log(ratios)))) < 1.18, ratios


def test_on_flat_ambient_light_only_the_pixels_noise_is_left_and_it_is_taken_off(head):
    band = vision_geometry(head).band("b")
    cam = head.camera
    rng = np.random.default_rng(4)
    v = np.arange(cam.height, dtype=float)[:, None]
    img = np.full((cam.height, cam.width), 350.0)
    img[:, band.columns] += 500.0 * np.exp(-0.5 * ((v - band.v_nominal[None, :]) / SIGMA_PX) ** 2)
    img += rng.normal(0.0, 6.0, img.shape)  # shot noise of a 350 DN level, white
    sp = extract_stripe(
        np.clip(np.rint(img), 0, 1023).astype(np.uint16), band, max_value=1023, min_peak=40.0, read_noise=1.0
    )
    # the noise's own pull on a centre: ~6 DN over a 500 DN line, ~0.02 px; white, so the
    # estimate keeps none of it (nothing correlated to tell: empty or far below it)
    told = math.sqrt(sp.bg_acov_px2[0]) if len(sp.bg_acov_px2) else 0.0
    assert told < 0.01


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
