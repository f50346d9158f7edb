"""A whole study end to end on a small L-shaped seam (slow: four simulated runs)."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

ELL = """
name = "ell"
description = "an L of two 400 mm legs"
[skin]
kind = "flat"
extent_mm = [-300.0, -300.0, 700.0, 700.0]
[[seam]]
name = "l"
points_mm = [[0.0, 0.0], [400.0, 0.0], [400.0, 400.0]]
edge = "round"
edge_mm = 0.1
[seam.gap_mm]
mean = 1.0
variation = [[0.3, 500.0, 0.0]]
[seam.flush_mm]
mean = 0.1
variation = [[0.1, 600.0, 30.0]]
[start]
x_mm = 40.0
y_mm = 0.0
yaw_deg = 0.0
"""

STUDY = """
name = "ell"
world = "ell.toml"
controller = "continuous"
noise = "realistic"
tolerances = "default"
trials = 2
max_time_s = 30
[operators]
vary = "calibration"
draws = [11, 12]
[[station]]
name = "A"
corner = 0
after_mm = 150
[[station]]
name = "B"
corner = 1
after_mm = 100
[[station]]
name = "C"
corner = 1
after_mm = 250
"""


@pytest.mark.slow
def test_a_study_runs_finds_its_stations_again_and_reports(tmp_path, monkeypatch):
    from seamtrack.cli import main

    (tmp_path / "ell.toml").write_text(ELL, encoding="utf-8")
    (tmp_path / "s.toml").write_text(STUDY, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(main, ["study", "s.toml", "--json", "--report", "r.html"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.output.strip().splitlines()[-1])
    for q in ("gap", "flush"):
        assert out[q]["n_parts"] == 3 and out[q]["n_operators"] == 2 and out[q]["n_trials"] == 2
        assert out[q]["grr_percent_tolerance"] > 0 and out[q]["ndc"] >= 0
    # found again from the corner by the robot's own readings: within a few mm of the truth
    # (odometry over a few hundred mm drifts by 1-2 %, the fused window is 10 mm)
    assert out["refind"]["max_abs_mm"] < 8.0
    assert (tmp_path / "r.html").stat().st_size > 10_000
    assert len((tmp_path / "studies" / "ell" / "trials.jsonl").read_text().splitlines()) == 4
