"""Whole-head checks (sensor/checks.py): absurd heads whose every field is in range are refused,
by the field, before any measurement (issue 11 item 7)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from seamtrack.sensor.checks import check_head
from seamtrack.sensor.config import ConfigError, default_sensor_text, load_sensor_config


def _load(tmp_path, old, new):
    text = default_sensor_text()
    assert old in text
    p = tmp_path / "head.toml"
    p.write_text(text.replace(old, new, 1))
    return load_sensor_config(p)


def test_the_reference_head_has_no_problem():
    assert check_head(load_sensor_config(None)) == []


@pytest.mark.parametrize(
    "old, new, field, why",
    [
        ("cx = 511.5", "cx = 100000000.0", "camera.cx", "off the axis"),  # principal point 100 m off
        ("z_mm = 160.0", "z_mm = 1000000000.0", "tilt_deg", "resolve the flush"),  # camera 1000 km up
        ("x_mm = 65.0", "x_mm = 5000.0", "laser[0]", "out of the camera's view"),  # a laser 5 m ahead
        ("x_mm = 70.0", "x_mm = 65.0", "laser[", "too close"),  # two lasers on one line
        ("tilt_deg = 30.0", "tilt_deg = 0.0", "laser[0].tilt_deg", "resolve the flush"),  # no triangulation
        ("fx = 1092.0", "fx = 1e-300", "camera.fx", "off the axis"),
        ("dist = [-0.06, 0.01, 0.0, 0.0, 0.0]", "dist = [1e6, 0.0, 0.0, 0.0, 0.0]", "camera.dist", "fisheye"),
        ("dist = [-0.06, 0.01, 0.0, 0.0, 0.0]", "dist = [-2.0, 0.0, 0.0, 0.0, 0.0]", "camera.dist", "fisheye"),
    ],
)
def test_an_absurd_head_is_refused_naming_the_field(tmp_path, old, new, field, why):
    with pytest.raises(ConfigError) as err:
        _load(tmp_path, old, new)
    msg = str(err.value)
    assert msg.startswith("head.toml: ") and field in msg and why in msg and "\n" not in msg


def test_flush_resolution_follows_the_sheet_tilt():
    # a 0.03 mm step moves a stripe by 0.03 tan(tilt) / 0.147 px on the reference head:
    # 0.118 px at 30 deg, under the 0.05 px needed below about 14 deg
    head = load_sensor_config(None)
    lean = dataclasses.replace(head, lasers=tuple(dataclasses.replace(l, tilt=math.radians(10)) for l in head.lasers))
    assert any("resolve the flush" in p.message for p in check_head(lean))
    assert check_head(lean, flush_resolution_mm=0.1) == []  # a coarser flush is resolved at 10 deg


def test_a_non_monotonic_distortion_is_not_invertible():
    head = load_sensor_config(None)
    # k1 = -0.3 folds the radius back (r (1 - 0.3 r^2) peaks at r = 1.05) inside this image only if the
    # image reaches that far: widen the view with a short focal length so that it does
    wide = head.with_camera(fx=300.0, fy=300.0, dist=(-0.3, 0.0, 0.0, 0.0, 0.0))
    assert any(p.field == "camera.dist" for p in check_head(wide))
