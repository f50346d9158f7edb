"""The run's charts (seamtrack.charts): drawn from rows in the record vocabulary, inline SVG fit for a page."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from seamtrack import charts


def _images(n: int = 30, *, truth: bool = True, following: bool | None = None) -> list[dict]:
    """A robot driving a slow arc in odometry; its true poses are the odometry moved by a fixed
    world <- odom transform (x 100 mm, y -40 mm, yaw 30 degrees)."""
    c, s, tx, ty, dyaw = math.cos(math.radians(30)), math.sin(math.radians(30)), 100.0, -40.0, math.radians(30)
    rows = []
    for k in range(n):
        ox, oy, oyaw = 10.0 * k, 0.02 * k * k, 0.004 * k
        row = {
            "image_idx": k,
            "odom_x_mm": ox,
            "odom_y_mm": oy,
            "odom_yaw_rad": oyaw,
            "search": k == 7,
            "offset_mm": 0.3 * math.sin(k),
            "theta_rad": math.pi / 2 + 0.001 * k,
        }
        if truth:
            row.update(
                {
                    "true_x_mm": tx + c * ox - s * oy,
                    "true_y_mm": ty + s * ox + c * oy,
                    "true_yaw_rad": oyaw + dyaw,
                    "position_error_mm": 0.1 * math.cos(k),
                    "angle_error_rad": 0.001 * math.sin(k),
                    "straight": k > 5,
                }
            )
        if following is not None:
            row["following"] = following
        rows.append(row)
    return rows


def _line(chart: charts.Chart, label: str) -> np.ndarray:
    (line,) = [ln for ln in chart.fig.axes[0].lines if ln.get_label() == label]
    return np.column_stack(line.get_data())


def test_the_odometry_path_starts_where_the_first_image_truly_was():
    ch = charts.seam_map(_images())
    # the odometry here is the truth in another frame: placed at the first true pose, it is the true path
    np.testing.assert_allclose(_line(ch, "odometry path (from the true start)"), _line(ch, "true path of O"), atol=1e-9)


def test_without_truth_the_map_is_in_the_odometry_frame():
    ch = charts.seam_map(_images(truth=False))
    path = _line(ch, "path of O (odometry)")
    assert path[3] == pytest.approx((30.0, 0.18))
    assert ch.fig.axes[0].get_xlabel() == "x (odom), mm"


def test_charts_on_one_page_keep_their_ids_apart_and_fetch_nothing():
    rows = _images()
    readings = [
        {
            "s_mm": 5.0 * k,
            "gap_mm": 1.0,
            "flush_mm": 0.1,
            "verdict": "out" if k == 3 else "ok",
            "image_idx": k,
            "stripe": "a",
            "world_x_mm": 0.0,
            "world_y_mm": 0.0,
        }
        for k in range(12)
    ]
    svgs = [
        charts.seam_map(rows, readings).svg(),
        charts.gap_flush(readings, gap_band_mm=(0.5, 1.5)).svg(),
        charts.tracking(rows).svg(),
    ]
    ids = [re.findall(r'\sid="([^"]+)"', s) for s in svgs]
    every = [i for chart_ids in ids for i in chart_ids]
    assert len(every) == len(set(every))
    for s in svgs:
        assert s.startswith("<svg") and s.rstrip().endswith("</svg>")
        assert "http" not in s.replace('xmlns="http://www.w3.org/2000/svg"', "")
    # the out-of-tolerance reading carries its values as a hover title: on the map, and on both the
    # gap and the flush panel
    assert svgs[0].count("<title>image 3 stripe a") == 1 and svgs[1].count("<title>image 3 stripe a") == 2


@pytest.mark.parametrize("following, claims", [(True, True), (None, False)])
def test_a_straight_run_maximum_only_where_the_approach_is_marked(following, claims):
    texts = [t.get_text() for t in charts.tracking(_images(following=following)).fig.axes[0].texts]
    assert any(t.startswith("straight-run max") for t in texts) is claims
