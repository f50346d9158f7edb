"""Stripe centres: sub-pixel accuracy, rejection of what is not a laser line."""

from __future__ import annotations

import numpy as np
import pytest

from seamtrack.geometry import Pose2
from seamtrack.vision.calib import vision_geometry
from seamtrack.vision.stripes import extract_stripe

# The reference head's sheet is 0.3 mm FWHM (sigma 0.127 mm ~ 0.87 px) and the
# optics blur by ~0.6 px: the stripe in the image is a Gaussian of sigma ~1.05 px.
SIGMA_PX = 1.05


def synthetic(head, band, rows_true, *, peak=600.0, background=240.0, slope=0.0, max_value=1023):
    """A frame with a Gaussian stripe at sub-pixel rows ``rows_true`` (per band column)
    on a background with a vertical gradient ``slope`` (DN per row)."""
    cam = head.camera
    v = np.arange(cam.height, dtype=float)[:, None]
    img = np.full((cam.height, cam.width), background, float) + slope * (v - cam.height / 2)
    img[:, band.columns] += peak * np.exp(-0.5 * ((v - rows_true[None, :]) / SIGMA_PX) ** 2)
    return np.clip(np.rint(img), 0, max_value).astype(np.uint16)


def _extract(img, band):
    return extract_stripe(img, band, max_value=1023, min_peak=40.0, read_noise=1.0)


def test_centre_of_a_synthetic_gaussian_stripe_within_a_fiftieth_of_a_pixel(head):
    band = vision_geometry(head).band("b")
    rng = np.random.default_rng(1)
    rows = band.v_nominal + rng.uniform(-3, 3, len(band.columns))
    sp = _extract(synthetic(head, band, rows), band)
    assert sp.valid.all()
    # quantisation to whole DN on a 600 DN peak moves a centroid by well under 0.01 px;
    # 0.02 px leaves room for the window's truncation at 3.3 sigma
    assert np.max(np.abs(sp.v - rows)) < 0.02


def test_background_gradient_does_not_bias_the_centre(head):
    band = vision_geometry(head).band("a")
    rows = band.v_nominal + 0.37
    # 1 DN per row (0.4 % of the level per row): ten times the vignetting's gradient.
    # The background is subtracted as a line; the albedo correction (which takes a
    # gradient for paint, scaling the laser too) may move the centre by about
    # sigma^2 * 0.4 %/px ~ 0.005 px here
    sp = _extract(synthetic(head, band, rows, slope=1.0), band)
    assert np.max(np.abs(sp.v - rows)) < 0.02


def test_saturated_stripe_keeps_its_centre_and_is_flagged(head):
    band = vision_geometry(head).band("b")
    rows = band.v_nominal + 0.25
    sp = _extract(synthetic(head, band, rows, peak=2000.0), band)
    assert sp.saturated.all()
    # clipping a symmetric peak keeps it symmetric: the centre moves only by the
    # rounding of the clipped plateau's edges
    assert np.max(np.abs(sp.v - rows)) < 0.05


def test_no_stripe_gives_no_valid_points(head):
    band = vision_geometry(head).band("b")
    img = np.full((head.camera.height, head.camera.width), 250, np.uint16)
    rng = np.random.default_rng(2)
    img = (img + rng.normal(0, 8, img.shape)).clip(0, 1023).astype(np.uint16)
    assert _extract(img, band).n_valid == 0


def test_single_pixel_spike_is_not_a_stripe_point(head):
    band = vision_geometry(head).band("b")
    img = np.full((head.camera.height, head.camera.width), 250, np.uint16)
    cols = band.columns[::7]
    img[np.rint(band.v_nominal[::7]).astype(int), cols] = 1023  # one-pixel speckle glints, no PSF
    sp = _extract(img, band)
    assert sp.n_valid == 0


def test_ideal_frame_centres_match_the_sensor_model(head, render_frame):
    """On the noise-free profile, centres agree with the sheet projected through the model."""
    pose = Pose2(112.0, 11.0, 0.05)
    img, _, r = render_frame("plain", pose, "ideal", 0)
    world = r.world
    th = r.true_head
    geo = vision_geometry(head)
    errs = []
    for band in geo.bands:
        sp = _extract(img, band)
        y = np.linspace(-69.5, 69.5, 3000)
        p = th.stripe_on_plane(band.name, y, 0.0)
        uv = th.project_base(p)
        order = np.argsort(uv[:, 0])
        v_true = np.interp(sp.u, uv[order, 0], uv[order, 1])
        # leave out columns that see a rivet head (proud by 0.03 mm: not the plain skin)
        T = world.skin.base_frame(pose)
        pw = T.apply(th.pixel_to_plane(np.column_stack([sp.u, v_true]), band.name))[:, :2]
        d = np.min(np.linalg.norm(pw[:, None, :] - world.rivet_centres[None, :, :], axis=-1), axis=1)
        ok = sp.valid & (d > world.rivet_radius.max() + 0.5)
        errs.append(sp.v[ok] - v_true[ok])
    e = np.abs(np.concatenate(errs))
    # the paint's texture (4 % contrast, 0.5 mm grain) leaves a few hundredths of a
    # pixel of bias; the figure is 0.05 px
    assert np.percentile(e, 95) < 0.05


def _crb_px(sigma, amplitude, noise):
    """Per-column Cramér–Rao bound (px) of a Gaussian line's centre in white noise:
    sigma_n^2 / sum_i (d mu_i / dc)^2 over the pixels (amplitude and background
    decouple from the centre for a symmetric line)."""
    o = np.arange(-40, 41, dtype=float) + 0.3
    d = amplitude * o / sigma**2 * np.exp(-0.5 * (o / sigma) ** 2)
    return noise / np.sqrt((d * d).sum())


@pytest.mark.parametrize("sigma", [1.0, 1.5, 2.0, 2.5])
def test_centres_within_1_3_times_the_cramer_rao_bound(head, sigma):
    band = vision_geometry(head).band("b")
    rng = np.random.default_rng(int(sigma * 10))
    cam = head.camera
    amplitude, background, read = 300.0, 100.0, 4.0
    errs = []
    for _ in range(3):
        rows = band.v_nominal + rng.uniform(-2, 2, len(band.columns))
        v = np.arange(cam.height, dtype=float)[:, None]
        img = np.full((cam.height, cam.width), background)
        img[:, band.columns] += amplitude * np.exp(-0.5 * ((v - rows[None, :]) / sigma) ** 2)
        img += rng.normal(0.0, read, img.shape)
        sp = _extract(np.clip(np.rint(img), 0, 1023).astype(np.uint16), band)
        assert sp.sigma_px == pytest.approx(sigma, rel=0.1)
        errs.append((sp.v - rows)[sp.valid])
    e = np.concatenate(errs)
    assert len(e) > 0.95 * 3 * len(band.columns)
    # the bound with the read noise and the rounding to whole DN (1/12 DN^2);
    # ~2800 columns: the RMS is known to ~2 %, far inside the 1.3x asked for
    crb = _crb_px(sigma, amplitude, np.sqrt(read**2 + 1.0 / 12.0))
    assert np.sqrt(np.mean(e**2)) <= 1.3 * crb
    assert abs(np.mean(e)) < 0.3 * crb  # and no bias towards the whole pixel
