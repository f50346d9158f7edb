"""The calibration's part of a reading's uncertainty: the Jacobians against the head model itself."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from seamtrack.sensor.config import load_sensor_config
from seamtrack.sensor.uncertainty import HeadUncertainty
from seamtrack.uncertainty.calibration import _measure, calibration_sensitivity, parameter_value, perturbed_head


@pytest.fixture(scope="module")
def head():
    h = load_sensor_config(None)
    std = {
        "camera.fx": 2.0,
        "camera.cx": 0.5,
        "mount.z_mm": 0.2,
        "mount.roll_deg": 0.05,
        "laser.a.tilt_deg": 0.1,
        "laser.a.x_mm": 0.05,
        "camera.dist[0]": 0.002,
    }
    return replace(h, uncertainty=HeadUncertainty(tuple(std.items())))


@pytest.mark.parametrize(
    "name, delta",
    [
        ("camera.fx", 3.0),
        ("mount.yaw_deg", 0.2),
        ("laser.b.tilt_deg", -0.5),
        ("camera.dist[1]", 0.01),
        ("mount.x_mm", 1.0),
    ],
)
def test_a_parameter_moves_by_what_it_was_moved(head, name, delta):
    moved = perturbed_head(head, name, delta)
    assert parameter_value(moved, name) == pytest.approx(parameter_value(head, name) + delta, abs=1e-9)


def test_a_focal_length_error_scales_the_gap():
    # seen through a head whose focal length is 0.1 % too long, a skin 160 mm below reads
    # 0.1 % smaller: the gap's error is the gap times the relative error (the height of
    # the laser sheet barely changes it)
    h = load_sensor_config(None)
    long = perturbed_head(perturbed_head(h, "camera.fx", h.camera.fx * 1e-3), "camera.fy", h.camera.fy * 1e-3)
    g_true, _ = _measure(h, h, "a", 1.0, 0.0)
    g_long, _ = _measure(long, h, "a", 1.0, 0.0)
    mid = len(g_true) // 2
    assert (g_long[mid] - g_true[mid]) / g_true[mid] == pytest.approx(-1e-3, rel=0.1)


def test_the_stated_spread_is_what_heads_drawn_from_it_read(head):
    sens = calibration_sensitivity(head)
    rng = np.random.default_rng(3)
    std = dict(head.uncertainty.std)
    g0, f0 = _measure(head, head, "a", 1.0, 0.4)
    dg, df = [], []
    for _ in range(300):
        h = head
        for name, s in std.items():
            h = perturbed_head(h, name, s * rng.standard_normal())
        g, f = _measure(h, head, "a", 1.0, 0.4)
        dg.append(g - g0)
        df.append(f - f0)
    k = 7  # y = 0 on the grid
    ug, uf = sens.u("a", 0.0, 1.0, 0.4)
    # the sample std of 300 normal draws is within 8 % of the true one at 2 sigma; the
    # linearisation adds far less at these small errors
    assert float(np.std(np.array(dg)[:, k])) == pytest.approx(ug, rel=0.12)
    assert float(np.std(np.array(df)[:, k])) == pytest.approx(uf, rel=0.12)


def test_a_head_without_stated_uncertainty_adds_none():
    sens = calibration_sensitivity(load_sensor_config(None))
    assert sens.u("a", 10.0, 1.0, 0.2) == (0.0, 0.0)
    assert not math.isnan(sens.u("a", 10.0, None, 0.2)[1])
