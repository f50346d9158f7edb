"""The coverage benchmark keeps every finished run: a run cut off loses only the runs in flight.

The missions themselves are replaced by a stand-in (their physics is not what is
tested here: the bookkeeping of finished runs, the resume and the table's printing).
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_coverage.py"


@pytest.fixture
def bench(monkeypatch):
    spec = importlib.util.spec_from_file_location("bench_coverage_under_test", _PATH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    calls: list[tuple] = []

    def fake_run(job):
        world, noise, controller, seed, seam_mm = job
        calls.append(job)
        if getattr(mod, "_fail_at", None) == len(calls):
            raise KeyboardInterrupt  # the run cut off (Ctrl-C, a timeout's signal)
        pairs = [(0.05, 0.01 * ((seed + i) % 7 - 3)) for i in range(10)]
        return {
            "world": world,
            "noise": noise,
            "controller": controller,
            "seed": seed,
            "seam_mm": seam_mm,
            "ended": "limit",
            "images": 10,
            "wall_s": 0.0,
            **{f"{q}_{k}": pairs for q in ("gap", "flush") for k in ("raw", "fused")},
        }

    monkeypatch.setattr(mod, "one_run", fake_run)
    mod.calls = calls
    return mod


ARGS = ["--seeds", "3", "--worlds", "straight", "--noises", "realistic", "--controllers", "continuous,stepwise"]


def test_a_cut_off_run_keeps_what_finished_and_resume_runs_only_the_rest(bench, tmp_path, capsys):
    out = tmp_path / "cov.json"
    bench._fail_at = 4  # the fourth of six runs is cut off
    with pytest.raises(KeyboardInterrupt):
        bench.main([*ARGS, "--out", str(out)])
    lines = (tmp_path / "cov.runs.jsonl").read_text().splitlines()
    assert len(lines) == 3  # the three finished runs were on disk before the fourth began
    assert not out.exists()

    # without --resume an existing runs file is refused, not overwritten
    assert bench.main([*ARGS, "--out", str(out)]) == 2
    assert len((tmp_path / "cov.runs.jsonl").read_text().splitlines()) == 3

    bench._fail_at = None
    bench.calls.clear()
    capsys.readouterr()
    # the table of what finished, running nothing
    assert bench.main([*ARGS, "--out", str(out), "--no-run"]) == 0
    partial = json.loads(capsys.readouterr().out)
    assert not bench.calls and partial["runs_missing"] == 3
    assert sum(c["seeds"] for c in partial["cells"]) == 3
    assert bench.main([*ARGS, "--out", str(out), "--resume"]) == 0
    assert len(bench.calls) == 3  # only the missing runs
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads(out.read_text())
    assert printed["resumed_runs"] == 3
    assert {c["controller"] for c in printed["cells"]} == {"continuous", "stepwise"}
    assert all(c["gap_raw"]["runs"] == 3 for c in printed["cells"])


def test_a_torn_last_line_is_run_again(bench, tmp_path, capsys):
    out = tmp_path / "cov.json"
    bench._fail_at = None
    assert bench.main([*ARGS, "--out", str(out)]) == 0
    runs = tmp_path / "cov.runs.jsonl"
    text = runs.read_text()
    runs.write_text(text[: len(text) - 40])  # the last run's line cut mid-write
    bench.calls.clear()
    assert bench.main([*ARGS, "--out", str(out), "--resume"]) == 0
    assert len(bench.calls) == 1
    assert len(bench.read_runs(runs)) == 6  # the run again is on a line of its own


def test_the_as_built_draws_cover_the_tolerance_evenly_across_a_block_of_seeds(bench):
    # ten seeds: one draw in each tenth of [0, 1), every one of them inside [0, 1); the
    # next block of ten seeds is stratified again, in another order
    for world in ("straight", "curve"):
        first = [bench.stratified_uniform(world, s, 2) for s in range(1, 11)]
        for k in range(2):
            tenths = sorted(int(d[k] * 10) for d in first)
            assert tenths == list(range(10))
        second = [bench.stratified_uniform(world, s, 1)[0] for s in range(11, 21)]
        assert sorted(int(d * 10) for d in second) == list(range(10))
        assert [int(d[0] * 10) for d in first] != [int(d * 10) for d in second]
