"""Speckle: derived from the optics, a function of the skin, frozen when still, renewed with travel."""

import math

import numpy as np
import pytest

from seamtrack.geometry import Pose2
from seamtrack.sensor import reference_head
from seamtrack.sim.noise import PROFILES, RandomizedProfile, head_speckle, speckle_optics
from seamtrack.sim.render import Renderer
from seamtrack.sim.scene import speckle_field
from seamtrack.sim.world_file import load_world


def test_grain_follows_the_textbook_formula():
    opt = speckle_optics(660.0, 8.0, 0.04, 5.5)
    assert opt.grain_um == pytest.approx(1.22 * 0.66 * 1.04 * 8.0)
    # a pixel far larger than the grain averages many cells: contrast ~ 1/sqrt(cells)
    big = speckle_optics(660.0, 1.0, 0.04, 50.0)
    assert big.contrast < 0.1
    # a pixel far smaller than the grain: fully developed speckle (depolarised: 1/sqrt 2)
    small = speckle_optics(660.0, 32.0, 0.04, 1.0, depolarised=False)
    assert small.contrast == pytest.approx(1.0, abs=0.05)


def test_reference_head_speckle_is_contrasty():
    h = reference_head()
    c = head_speckle(h, h.lasers[0]).contrast
    # issue 13: a laser line on paint at this magnification: tens of per cent, not ~8 %
    assert 0.25 < c < 0.8


def test_field_statistics_match_the_contrast():
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-500, 500, (2, 200_000)).astype(np.float32)
    f = speckle_field(x, y, grain_mm=0.12, contrast=0.5, travel_mm=3.3, decorrelation_mm=0.5, key=9)
    # 200k samples: the std of the std is well under 1 %
    assert f.mean() == pytest.approx(1.0, abs=0.01)
    assert f.std() == pytest.approx(0.5, rel=0.05)


def test_field_is_frozen_without_travel_and_renews_with_it():
    x = np.linspace(0, 100, 5000, dtype=np.float32)
    y = np.zeros_like(x)
    kw = {"grain_mm": 0.12, "contrast": 0.6, "decorrelation_mm": 0.5, "key": 1}
    a = speckle_field(x, y, travel_mm=10.0, **kw)
    b = speckle_field(x, y, travel_mm=10.0, **kw)
    near = speckle_field(x, y, travel_mm=10.02, **kw)
    far = speckle_field(x, y, travel_mm=13.0, **kw)
    assert np.array_equal(a, b)
    assert np.corrcoef(a, near)[0, 1] > 0.95
    assert abs(np.corrcoef(a, far)[0, 1]) < 0.1


def _stripe_contrast(img, head, name):
    from seamtrack.vision.calib import vision_geometry

    band = vision_geometry(head).band(name)
    k = np.arange(band.rows)[:, None]
    B = img[band.row0[None, :] + k, band.columns[None, :]].astype(float)
    peak = B.max(axis=0) - np.median(B, axis=0)
    mid = peak[200:-200]
    return float(mid.std() / mid.mean())


def test_realistic_frames_show_the_speckle_and_repeat_when_still():
    head = reference_head()
    world = load_world("plain")
    pose = Pose2(300.0, 0.0, 0.0)
    r = Renderer(world, head, "realistic", seed=5)
    a = r.render(pose)
    b = r.render(pose)  # standing still: the same pattern, only shot and read noise differ
    c = r.render(Pose2(310.0, 0.0, 0.0))
    ca = _stripe_contrast(a, head, "b")
    # the peak row's brightness varies by the speckle (~0.44 from the optics),
    # less what the blur across the line's few pixels averages: far above 8 %
    assert ca > 0.2
    diff_still = np.abs(a.astype(float) - b).mean()
    diff_moved = np.abs(a.astype(float) - c).mean()
    assert diff_moved > 1.5 * diff_still


def test_randomized_draws_per_run_within_the_issue_ranges():
    fam = PROFILES["randomized"]
    assert isinstance(fam, RandomizedProfile)
    draws = [fam.draw(s) for s in range(200)]
    assert fam.draw(7) == fam.draw(7)
    sp = [d.speckle for d in draws]
    assert min(sp) < 0.3 and max(sp) > 0.9
    amb_dn = [d.ambient * 0.55 * 1023 for d in draws]
    assert min(amb_dn) <= 5.0 and max(amb_dn) > 250
    assert {d.stripe_shape for d in draws} == {"gaussian", "tophat", "skewed"}
    assert max(d.floor_reflectance for d in draws) > 0.25
    assert min(d.stripe_width_mm for d in draws) < 0.25 and max(d.stripe_width_mm for d in draws) > 0.65
    assert all(not math.isnan(d.laser) for d in draws)
