"""Exposure control: from dark primer to gloss white the stripe's peak is brought into range."""

from dataclasses import replace

import numpy as np
import pytest

from seamtrack.geometry import Pose2
from seamtrack.mission import _control_exposure
from seamtrack.sim.camera import SimCamera
from seamtrack.sim.noise import PROFILES
from seamtrack.sim.render import Renderer
from seamtrack.sim.world_file import load_world
from seamtrack.vision import measure
from seamtrack.vision.exposure import TARGET_FRACTION, next_exposure


def test_step_is_bounded_and_dead_band_holds():
    full = 1023
    e, p = next_exposure(TARGET_FRACTION * full * 1.05, max_value=full, exposure_s=1e-3, exposure_limits_s=(1e-4, 1e-2))
    assert e == 1e-3 and p is None
    e, _ = next_exposure(10.0, max_value=full, exposure_s=1e-3, exposure_limits_s=(1e-4, 1e-2))
    assert e == pytest.approx(2e-3)  # at most doubled per frame
    # at the exposure's limit the laser's power takes the rest
    e, p = next_exposure(900.0, max_value=full, exposure_s=1e-4, exposure_limits_s=(1e-4, 1e-2), laser_power=1.0)
    assert e == 1e-4 and p == pytest.approx(TARGET_FRACTION * full / 900.0)


@pytest.mark.parametrize("paint", [0.2, 1.6])  # dark primer (albedo ~0.11) .. gloss white (~0.88)
def test_peak_converges_into_range_on_any_paint(head, paint):
    world = load_world("straight")
    prof = replace(PROFILES["realistic"], paint=paint)
    cam = SimCamera(Renderer(world, head, prof, seed=3), lambda: Pose2(400.0, 10.0, 0.0))
    levels, clipped = [], []
    for _ in range(8):
        img = cam.capture().image
        m = measure(img, head)
        levels.append(max((s.level for s in m.stripes), default=0.0))
        clipped.append(float(np.mean(img >= head.camera.max_value)))
        _control_exposure(cam, m, head, img)
    target = TARGET_FRACTION * head.camera.max_value
    # the loop's dead band is +-15 %; speckle moves one frame's median peak by a few %
    assert abs(levels[-1] / target - 1.0) < 0.25, levels
    # it did have something to correct: a stripe far too faint, or clipped
    assert abs(levels[0] / target - 1.0) > 0.3 or clipped[0] > 3 * max(clipped[-1], 1e-4)
