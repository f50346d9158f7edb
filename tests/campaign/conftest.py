"""Small campaigns for the campaign tests: short stop-and-go runs on the straight world."""

from __future__ import annotations

import pytest

# Six runs of three images each (a second or two of wall time each): enough for a campaign to
# be killed between runs and for two engines to share them out differently.
SMALL = """
[campaign]
name = "small"
worlds = ["straight"]
controllers = ["stepwise"]
noise = ["realistic"]
seeds = [1, 2, 3]
start_offsets_mm = [10, 25]
max_images = 3
"""

# The per-run fields that are timings, not results: they differ from one run of the same
# parameters to the next (machine load), everything else must not.
TIMING_SUMMARY = ("wall_time_s",)
TIMING_FIGURES = ("frame_ms_p50", "frame_ms_p95")


def _result_of(line: dict) -> dict:
    """A manifest line without its timings and where it ran: what a re-run must reproduce."""
    out = {"key": line["key"], "params": line["params"]}
    if "error" in line:
        out["error"] = line["error"]
        return out
    out["summary"] = {k: v for k, v in line["summary"].items() if k not in TIMING_SUMMARY}
    out["figures"] = {k: v for k, v in line["figures"].items() if k not in TIMING_FIGURES}
    return out


@pytest.fixture
def small_spec(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SMALL, encoding="utf-8")
    return path


@pytest.fixture
def result_of():
    """A manifest line -> what a re-run of it must reproduce (see _result_of)."""
    return _result_of
