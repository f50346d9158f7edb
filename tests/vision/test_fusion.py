"""Fusion along the seam: readings of one stretch combined, others kept apart."""

import math

import numpy as np
import pytest

from seamtrack.vision.fusion import RawReading, fuse_readings


def _along(n, step_mm, gap, flush, sigma, rng, direction=0.0, y0=0.0):
    return [
        RawReading(
            i,
            "ab"[i % 2],
            i * step_mm * math.cos(direction),
            y0 + i * step_mm * math.sin(direction),
            gap + sigma * rng.standard_normal(),
            flush + sigma * rng.standard_normal(),
            direction,
        )
        for i in range(n)
    ]


def test_fused_noise_falls_with_the_square_root_of_the_readings():
    rng = np.random.default_rng(1)
    raw = _along(4000, 2.5, 1.0, 0.1, 0.05, rng)  # 4 readings per 10 mm stretch
    fused = fuse_readings(raw, window_mm=10.0)
    n = np.array([f.n for f in fused])
    assert 3 <= np.median(n) <= 5
    err = np.array([f.gap_mm - 1.0 for f in fused])
    # ~1000 stretches: the std is known to ~2 %; sigma / sqrt(n) with n ~ 4-5
    assert np.std(err) == pytest.approx(0.05 / math.sqrt(np.mean(n)), rel=0.15)
    spread = np.array([f.gap_spread_mm for f in fused if f.n > 1])
    # the sample variance is unbiased: its mean over ~1000 stretches is sigma^2 to a few %
    assert math.sqrt(np.mean(spread**2)) == pytest.approx(0.05, rel=0.1)


def test_two_seam_lines_are_not_fused_together():
    rng = np.random.default_rng(2)
    a = _along(20, 2.0, 1.0, 0.0, 0.0, rng)
    b = _along(20, 2.0, 2.0, 0.3, 0.0, rng, direction=math.radians(80.0), y0=0.5)
    raw = sorted(a + b, key=lambda r: r.frame)
    for f in fuse_readings(raw):
        gaps = {raw[i].gap_mm for i in f.members}
        assert len(gaps) == 1  # each stretch holds one line's readings only


def test_an_outlier_is_left_out_of_the_mean_but_kept_as_a_member():
    raw = [RawReading(i, "a", 0.5 * i, 0.0, 1.0 + (0.8 if i == 3 else 0.001 * i), 0.1, 0.0) for i in range(8)]
    (f,) = fuse_readings(raw, window_mm=10.0)
    assert 3 in f.members and f.n == 7
    assert f.gap_mm == pytest.approx(1.0, abs=0.01)


def test_readings_without_a_gap_are_not_fused_and_bad_window_is_refused():
    raw = [RawReading(0, "a", 0.0, 0.0, None, 0.1), RawReading(1, "a", 1.0, 0.0, 1.0, 0.1)]
    (f,) = fuse_readings(raw)
    assert f.members == (1,) and f.gap_u_mm is None
    with pytest.raises(ValueError, match="window_mm"):
        fuse_readings(raw, window_mm=0.0)


def test_a_flush_both_stripes_share_in_a_frame_counts_once_in_its_uncertainty():
    # The vision gives both stripes' crossings of a line one flush (their fits combined), so
    # the two readings of a frame are one measurement: the mean's Type A is u / sqrt(frames),
    # and its error scatters so, whatever the number of stripes. The gap is each stripe's own.
    from seamtrack.uncertainty.budget import Component, combine

    rng = np.random.default_rng(4)
    u_a = 0.01
    u = combine([Component("fit", "A", u_a, "normal", 40.0)])
    raw = []
    for frame in range(3000):
        x = frame * 5.0  # one frame every 5 mm: two frames to a 10 mm stretch
        f = 0.1 + u_a * rng.standard_normal()
        for stripe, dx in (("a", 0.0), ("b", 2.5)):
            raw.append(RawReading(frame, stripe, x + dx, 0.0, 1.0 + 0.01 * rng.standard_normal(), f, 0.0, u, u))
    fused = fuse_readings(raw, window_mm=10.0)
    frames = np.array([len({raw[i].frame for i in f.members}) for f in fused])
    stated = np.array([f.flush_U.part("A") for f in fused])
    assert np.allclose(stated, u_a / np.sqrt(frames))  # not u_a / sqrt(2 frames)
    z = np.array([(f.flush_mm - 0.1) / s for f, s in zip(fused, stated, strict=True)])
    # ~1500 stretches: the z-scores' std is known to ~2 %
    assert np.std(z) == pytest.approx(1.0, rel=0.08)


def test_frames_of_a_robot_standing_still_count_as_one_reading():
    # A robot standing (or creeping) reads one line of skin in many frames: the speckle is
    # frozen while the skin does not move under the sensor, so the frames' errors are one
    # error. Their mean's Type A must stay that of one reading, and the stated U must cover
    # the error as often as it says; moving on, the frames count one by one again.
    from seamtrack.uncertainty.budget import Component, combine

    rng = np.random.default_rng(8)
    u_a = 0.01
    u = combine([Component("fit", "A", u_a, "normal", 40.0)])
    z_still, stated_moving = [], []
    for run in range(400):
        e_still = u_a * rng.standard_normal()  # one error, read in every frame
        raw = [RawReading(k, "a", 100.0 * run + 0.05 * k, 0.0, 1.0, 0.1 + e_still, 0.0, u, u) for k in range(8)]
        (f,) = fuse_readings(raw, window_mm=10.0)
        z_still.append((f.flush_mm - 0.1) / f.flush_U.part("A"))
        moving = [RawReading(k, "a", 2.5 * k, 0.0, 1.0, 0.1 + u_a * rng.standard_normal(), 0.0, u, u) for k in range(4)]
        (g,) = fuse_readings(moving, window_mm=10.0)
        stated_moving.append(g.flush_U.part("A"))
    # 400 runs: the z-scores' std is known to ~4 %; counting 8 frames as 8 readings would
    # make it sqrt(8) = 2.8
    assert np.std(z_still) == pytest.approx(1.0, rel=0.12)
    assert np.allclose(stated_moving, u_a / 2.0)  # four frames 2.5 mm apart: four readings
