"""The renderer against the sensor model: geometry first, then noise."""

import math

import numpy as np
import pytest

from seamtrack.geometry import Pose2
from seamtrack.sensor import reference_head
from seamtrack.sim.render import Motion, Renderer
from seamtrack.sim.truth import truth_at
from seamtrack.sim.world import Seam, Skin, Variation, World
from seamtrack.sim.world_file import load_world

HEAD = reference_head()


def flat_world(seams=()):
    return World("test", Skin(extent=(-2000.0, -2000.0, 2000.0, 2000.0)), seams=tuple(seams))


def stripe_centres(image, v_guess, half=4):
    """Per column, the sub-pixel row of the stripe peak near v_guess: a Gaussian
    (log-parabola) through the peak and its neighbours, background removed."""
    img = image.astype(np.float64)
    cols = np.arange(img.shape[1])
    out = np.full(img.shape[1], np.nan)
    for u in cols:
        vg = v_guess[u]
        if not np.isfinite(vg):
            continue
        v0 = int(round(vg))
        lo, hi = v0 - half, v0 + half + 1
        if lo < 12 or hi > img.shape[0] - 12:
            continue
        col = img[:, u]
        bg = np.median(np.r_[col[lo - 10 : lo - 5], col[hi + 5 : hi + 10]])
        w = col[lo:hi] - bg
        k = int(np.argmax(w))
        if k == 0 or k == len(w) - 1 or np.any(w[k - 1 : k + 2] <= 0):
            continue
        a, b, c = np.log(w[k - 1 : k + 2])
        out[u] = lo + k + 0.5 * (a - c) / (a - 2 * b + c)
    return out


def predicted_rows(head, laser, z_mm=0.0):
    """Row of the stripe at every column, from the sensor model (projected sheet on z = z_mm)."""
    y = np.linspace(-69.0, 69.0, 4000)
    px = head.project_base(head.stripe_on_plane(laser, y, z_mm))
    order = np.argsort(px[:, 0])
    u = np.arange(head.camera.width)
    v = np.interp(u, px[order, 0], px[order, 1], left=np.nan, right=np.nan)
    return v


@pytest.mark.parametrize("laser", ["a", "b"])
def test_ideal_stripe_centres_lie_where_the_sensor_model_projects_the_sheet(laser):
    r = Renderer(flat_world(), HEAD, "ideal", seed=0)
    img = r.render(Pose2(0.0, 0.0, 0.3))
    pred = predicted_rows(r.true_head, laser)
    got = stripe_centres(img, pred)
    ok = np.isfinite(got) & np.isfinite(pred)
    assert ok.sum() > 900  # nearly every column of the 140 mm stripe
    err = np.abs(got[ok] - pred[ok])
    # the bound: 0.05 px (10-bit quantisation alone moves a 3-point estimate by ~0.005 px)
    assert err.max() < 0.05, err.max()


def test_a_flush_step_moves_the_stripe_by_the_triangulated_amount():
    flush = 0.4
    seam = Seam("s", np.array([(-1000.0, 0.0), (1000.0, 0.0)]), gap=Variation(1.0), flush=Variation(flush))
    r = Renderer(flat_world([seam]), HEAD, "ideal", seed=0)
    img = r.render(Pose2(0.0, 0.0, 0.0))  # the seam runs along the centre line, under both stripes
    las = r.true_head.laser("a")
    got = stripe_centres(img, predicted_rows(r.true_head, las, 0.0))
    # right of travel (robot's right too, image right) stands +flush/2, left -flush/2
    right = predicted_rows(r.true_head, las, +flush / 2)
    left = predicted_rows(r.true_head, las, -flush / 2)
    u = np.arange(img.shape[1])
    cu = HEAD.camera.cx
    rs = (u > cu + 40) & (u < cu + 400)
    ls = (u < cu - 40) & (u > cu - 400)
    step_seen = np.nanmean(got[rs] - got[ls])
    step_model = np.nanmean(right[rs] - left[ls])
    # the step is ~0.4 * tan 30° = 0.23 mm ~ 1.6 px; averaged over hundreds of columns the
    # estimate is good to a few thousandths of a pixel
    assert abs(step_model) > 1.0
    assert abs(step_seen - step_model) < 0.02


def test_the_gap_is_a_break_in_the_stripe_as_wide_as_the_true_gap():
    gap = 1.5
    seam = Seam("s", np.array([(-1000.0, 0.0), (1000.0, 0.0)]), gap=Variation(gap), flush=Variation(0.0))
    world = flat_world([seam])
    r = Renderer(world, HEAD, "ideal", seed=0)
    yaw = math.radians(25.0)  # oblique crossing: the break is gap / sin(theta) long on the stripe
    pose = Pose2(-60.0, 0.0, yaw)
    img = r.render(pose).astype(float)
    truth = truth_at(world, r.true_head, pose)
    cross = [c for c in truth.seams[0].crossings if c.stripe == "b"][0]
    las = r.true_head.laser("b")
    rows = predicted_rows(r.true_head, las)
    u = np.arange(img.shape[1])
    peak = np.array(
        [img[int(round(rows[k])) - 2 : int(round(rows[k])) + 3, k].max() if np.isfinite(rows[k]) else np.nan for k in u]
    )
    ambient = np.median(img[20:40, :])
    lit = np.nanmedian(peak)
    dark = peak < ambient + 0.5 * (lit - ambient)
    # the break: the run of dark columns around the crossing's column
    uc = int(round(r.true_head.project_base([cross.x_mm, cross.y_mm, 0.0])[0]))
    lo, hi = uc, uc
    while dark[lo - 1]:
        lo -= 1
    while dark[hi + 1]:
        hi += 1
    width_px = hi - lo + 1
    theta = truth.seams[0].theta
    # pixels per mm along the stripe at the crossing, from the model
    p0 = r.true_head.project_base(r.true_head.stripe_on_plane(las, cross.y_mm - 0.5, 0.0))
    p1 = r.true_head.project_base(r.true_head.stripe_on_plane(las, cross.y_mm + 0.5, 0.0))
    px_per_mm = float(np.linalg.norm(p1 - p0))
    expected_px = gap / math.sin(theta) * px_per_mm
    assert abs(width_px - expected_px) <= 1.0, (width_px, expected_px)


def test_frames_are_reproducible_by_seed_and_differ_between_seeds():
    w = load_world("straight")
    pose = Pose2(400.0, 5.0, 0.1)
    a = Renderer(w, HEAD, "realistic", seed=4).render(pose)
    b = Renderer(w, HEAD, "realistic", seed=4).render(pose)
    c = Renderer(w, HEAD, "realistic", seed=5).render(pose)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_realistic_frames_have_noise_of_the_stated_size():
    w = flat_world()
    r = Renderer(w, HEAD, "realistic", seed=1)
    img = r.render(Pose2(0, 0, 0)).astype(float)
    patch = img[10:40, 300:700]
    # shot noise of ~2500 e- behind ~250 DN plus read noise: sigma ~ sqrt(2500)/10000*1023 ~ 5 DN,
    # with the paint texture (4 %, ~10 DN) on top. Row-to-row differences remove the texture's slow part.
    diff = np.diff(patch, axis=1).std() / math.sqrt(2)
    assert 3.0 < diff < 15.0


def test_motion_blur_smears_the_stripe_along_the_motion():
    w = flat_world()
    r = Renderer(w, HEAD, "realistic", seed=1)
    pose = Pose2(0, 0, 0)
    still = r.irradiance(pose)
    moving = r.irradiance(pose, motion=Motion(vx=800.0))  # 0.4 mm in 0.5 ms: ~2.7 px across the stripe

    def stripe_height(im):
        rows = im[:, 300:700].mean(axis=1)
        return rows.max() - np.median(rows)

    # a 2.7 px box blur over a Gaussian of sigma ~1.1 px keeps erf(2.7 / (2 sqrt 2 * 1.1)) * ... ~ 80 %
    # of the peak; the sheet's halo and the PSF make it a little more
    assert stripe_height(moving) < 0.9 * stripe_height(still)


def test_harsh_frames_saturate_somewhere_on_the_stripes():
    r = Renderer(flat_world(), HEAD, "harsh", seed=2)
    img = r.render(Pose2(0, 0, 0))
    assert (img == HEAD.camera.max_value).sum() > 50


def test_beyond_the_skin_edge_is_dark():
    w = World("edge", Skin(extent=(-1000.0, -1000.0, 67.5, 1000.0)))  # the skin ends under the camera
    img = Renderer(w, HEAD, "ideal", seed=0).render(Pose2(0, 0, 0)).astype(float)
    top, bottom = img[:100].mean(), img[160:].mean()
    assert top < 0.2 * bottom


def test_curved_skin_bends_the_stripe_the_way_the_surface_drops():
    w = load_world("curved-skin")
    r = Renderer(w, HEAD, "ideal", seed=0)
    img = r.render(Pose2(500.0, 0.0, 0.0))
    las = r.true_head.laser("a")
    flat_rows = predicted_rows(r.true_head, las, 0.0)
    got = stripe_centres(img, flat_rows, half=6)
    cu = int(HEAD.camera.cx)
    # 60 mm to the side the skin is 60^2 / (2 * 2500) = 0.72 mm lower: the stripe moves away
    # from the sheet's source (forward, image up) by 0.72 * tan 30° = 0.42 mm, about 2.8 px
    side = np.nanmean(got[cu + 380 : cu + 420] - flat_rows[cu + 380 : cu + 420])
    centre = np.nanmean(got[cu - 20 : cu + 20] - flat_rows[cu - 20 : cu + 20])
    assert -4.5 < side - centre < -1.5
