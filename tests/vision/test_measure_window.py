"""measure() refuses a height window or a narrowest gap that cannot be (issue 11 item 16)."""

from __future__ import annotations

import numpy as np
import pytest

from seamtrack.vision import measure


@pytest.mark.parametrize(
    "kw, why",
    [
        ({"z_min_mm": -1e9}, "out of the camera's view"),  # the stripe leaves the image long before
        ({"z_max_mm": 1e9}, "out of the camera's view"),
        ({"z_min_mm": -12.0, "z_max_mm": 12.0}, "too close"),  # the stripes' bands would cross
        ({"z_min_mm": 1.0}, "nominal skin"),  # the skin under the robot is at z = 0
        ({"z_min_mm": 2.0, "z_max_mm": -2.0}, "nominal skin"),
        ({"z_max_mm": float("nan")}, "finite"),
        ({"min_gap_mm": -0.5}, "min_gap_mm"),
        ({"min_gap_mm": 0.0}, "min_gap_mm"),
        ({"min_gap_mm": float("inf")}, "finite"),
    ],
)
def test_absurd_window_or_min_gap_is_refused_with_a_clear_message(head, kw, why):
    img = np.zeros((head.camera.height, head.camera.width), np.uint16)
    with pytest.raises(ValueError, match=why):
        measure(img, head, **kw)


def test_a_sensible_window_is_accepted(head):
    img = np.zeros((head.camera.height, head.camera.width), np.uint16)
    assert measure(img, head, z_min_mm=-1.0, z_max_mm=3.0, min_gap_mm=0.3).case == "none"
