"""summary.json says how true the readings' U were: coverage of +-U and the median U, raw and fused."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="module")
def outcome(tmp_path_factory):
    from seamtrack.assembly import RunSpec, run

    return run(
        RunSpec(
            world="straight",
            controller="continuous",
            noise="realistic",
            seed=2,
            max_images=30,
            write_folder=False,
            record=False,
            write_log=False,
            out_dir=tmp_path_factory.mktemp("u"),
        )
    )


def test_the_summary_reports_coverage_and_median_U_for_gap_and_flush(outcome):
    u = outcome.summary["uncertainty"]
    for q in ("gap", "flush"):
        for part in (u[q], u[q]["fused"]):
            assert part["n"] > 0
            assert 0.0 <= part["coverage"] <= 1.0
            assert part["median_U_mm"] > 0
    # a fused flush's U is below a single frame's (each frame's fit noise averaged down)
    assert u["flush"]["fused"]["median_U_mm"] < u["flush"]["median_U_mm"]
    # a gap read with the ambient image's dark line is mostly parts the stretch's frames
    # share (the declared edge break's tolerance, the line's own Type A): fused, it stays
    # about a frame's, never far above it (the medians are over different readings: a
    # few per cent either way)
    assert u["gap"]["fused"]["median_U_mm"] < 1.05 * u["gap"]["median_U_mm"]


def test_without_truth_the_coverage_is_null():
    from seamtrack.summary import uncertainty_section
    from seamtrack.uncertainty import Component, combine
    from seamtrack.vision import RawReading, fuse_readings

    u = combine([Component("a", "A", 0.02)])
    raw = [RawReading(i, "a", float(i), 0.0, 1.0, 0.1, 0.0, u, u) for i in range(4)]
    s = uncertainty_section(raw, fuse_readings(raw), None)
    assert s["gap"]["coverage"] is None and s["gap"]["median_U_mm"] == pytest.approx(u.U_mm)
    assert s["flush"]["fused"]["coverage"] is None
