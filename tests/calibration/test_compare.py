"""Comparing heads where it matters: the stripes' pixel -> skin mapping, θ and offset."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from seamtrack.calibration.compare import compare_heads
from seamtrack.geometry import Rigid3
from seamtrack.sensor import reference_head


def test_a_head_against_itself_differs_by_nothing():
    h = reference_head()
    d = compare_heads(h, h)
    assert d.mapping_max_mm < 1e-9 and d.theta_max_deg < 1e-9 and d.offset_max_mm < 1e-9


def test_a_whole_head_moved_sideways_maps_every_point_that_far_off():
    h = reference_head()
    shift = 0.05
    moved = replace(
        h,
        T_base_cam=Rigid3(h.T_base_cam.R, h.T_base_cam.t + np.array([0.0, shift, 0.0])),
        lasers=tuple(replace(l, yaw=l.yaw) for l in h.lasers),
    )
    # the sheets do not move with the camera here: the camera's shift changes where pixels map on them
    d = compare_heads(moved, h)
    assert d.mapping_max_mm > 0.5 * shift
    assert d.offset_max_mm == pytest.approx(shift, rel=0.2)


def test_json_has_the_mapping_figures():
    h = reference_head()
    j = compare_heads(h, replace(h, camera=replace(h.camera, fx=h.camera.fx * 1.001))).to_json()
    assert set(j["mapping_mm"]) == {"p95", "max"} and j["mapping_mm"]["max"] >= j["mapping_mm"]["p95"] > 0
