"""The inspection report's process chart: readings against the band with U, capability as Pp/Ppk."""

from __future__ import annotations

import numpy as np
import pytest

from seamtrack.records.process import performance, process_chart


def test_pp_and_ppk_are_the_overall_spread_against_the_band():
    rng = np.random.default_rng(1)
    v = rng.normal(1.1, 0.05, 400)
    p = performance(v, 0.5, 1.5)
    s = float(np.std(v, ddof=1))
    assert p["pp"] == pytest.approx(1.0 / (6 * s))
    assert p["ppk"] == pytest.approx((1.5 - float(np.mean(v))) / (3 * s))  # the nearer limit is the upper
    assert performance([1.0], 0.5, 1.5)["pp"] is None  # one reading has no spread


def _rows(with_u: bool):
    rows = []
    for k, s in enumerate(np.linspace(0, 1000, 50)):
        r = {"s_mm": float(s), "gap_mm": 1.0 + 0.001 * k, "flush_mm": 0.1}
        if with_u:
            r["gap_U95_mm"], r["flush_U95_mm"] = 0.06, 0.05
        rows.append(r)
    return rows


def test_readings_with_u_get_error_bars_and_the_titles_say_pp_not_cpk():
    svg = process_chart(_rows(True), gap_band_mm=(0.5, 1.5), flush_band_mm=(-0.3, 0.3)).svg()
    assert "reading ± U (95 %)" in svg
    assert "Pp " in svg and "Ppk" in svg and "not Cpk" in svg
    bare = process_chart(_rows(False), gap_band_mm=(0.5, 1.5), flush_band_mm=(-0.3, 0.3)).svg()
    assert "no U recorded" in bare and "± U" not in bare
