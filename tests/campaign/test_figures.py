"""A campaign run's extra figures for the speed envelope: errors judged at speed, the seam the stripes swept."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from seamtrack.campaign.execute import AT_SPEED, _at_speed, swept_seam_mm
from seamtrack.geometry import Pose2
from seamtrack.sensor.config import load_sensor_config
from seamtrack.sim.world_file import load_world


def _drive(xs, dt_s: float, y_mm: float = 0.2):
    """Records of a robot on the straight seam's line (y_mm to its left), at x = xs at dt_s a picture."""
    return SimpleNamespace(
        records=[
            SimpleNamespace(t_s=i * dt_s, truth=SimpleNamespace(pose=Pose2(x, y_mm, 0.0))) for i, x in enumerate(xs)
        ]
    )


def test_only_the_images_at_speed_are_judged():
    # 0.2 mm to the left throughout; a run-up at a third of the speed, then 300 mm/s: of the images past
    # the approach and on the straight, only those at speed count, and their error is the 0.2 mm
    world, head = load_world("straight"), load_sensor_config(None)
    dt, v = 1 / 60, 300.0
    xs, x = [], 200.0
    for i in range(300):
        x += (v / 3 if i < 100 else v) * dt
        xs.append(x)
    fig = _at_speed(_drive(xs, dt), world, head.image_centre_x_mm, v)
    assert 0 < fig["images"] < fig["straight_images"]
    assert max(xs) < world.seams[0].length - 100.0  # clear of the seam's end: every image from the 100th on
    assert fig["images"] == 200
    assert fig["position_error_mm"]["max"] == pytest.approx(0.2, abs=1e-3)
    # the straight seam is one leg, of its whole length: every image judged is on it
    (leg,) = fig["by_leg"]
    assert leg["length_mm"] == pytest.approx(world.seams[0].length) and leg["images"] == 200
    assert leg["position_error_max_mm"] == pytest.approx(0.2, abs=1e-3)
    # no image reaches a speed above the one driven
    assert _at_speed(_drive(xs, dt), world, head.image_centre_x_mm, v / AT_SPEED * 1.01)["images"] == 0


def test_the_swept_seam_is_what_lay_ahead_of_the_stripes_at_their_rearmost():
    world, head = load_world("straight"), load_sensor_config(None)
    rear = min(l.x_mm for l in head.lasers)
    swept = swept_seam_mm(_drive([300.0, 310.0, 305.0, 400.0], 0.1, y_mm=0.0), world, head)
    seam = world.seams[0]
    assert swept == pytest.approx(seam.length - (300.0 + rear - float(seam.point_at(0.0)[0])), abs=0.6)
