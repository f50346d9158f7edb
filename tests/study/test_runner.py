"""The study's analysis and report from its runs' lines (synthetic lines: no simulation here)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from seamtrack.study.runner import StudyError, StudyResult, analyse, capability, study_json
from seamtrack.study.spec import parse_study_spec


def _lines(spec, rng, *, ev=0.01, av=0.02, missing=False):
    """Lines of a study whose readings are the truth + an operator offset + repeatability noise."""
    from seamtrack.sim.world_file import load_world

    seam = load_world("paper-sawtooth").seams[0]
    op_off = rng.normal(0, av, len(spec.operators))
    lines = []
    for j, name in enumerate(spec.operator_names):
        for t in range(spec.trials):
            stations = []
            for st in spec.stations:
                g = float(seam.gap(st.true_s_mm)) + op_off[j] + rng.normal(0, ev)
                f = float(seam.flush(st.true_s_mm)) + op_off[j] + rng.normal(0, ev)
                stations.append(
                    {
                        "station": st.name,
                        "kind": "fused",
                        "gap_mm": g,
                        "flush_mm": f,
                        "gap_u_mm": ev,
                        "flush_u_mm": ev,
                        "n": 4,
                        "point_odom_xy": (0.0, 0.0),
                        "distance_mm": 1.0,
                        "true_s_mm": st.true_s_mm + rng.normal(0, 0.5),
                    }
                )
            if missing and j == 1 and t == 0:
                stations[0]["gap_mm"] = None
            lines.append(
                {
                    "params": {
                        "operator": j,
                        "operator_name": name,
                        "trial": t,
                        "seed": t,
                        "vision_head": f"/x/calibration-{j}.toml",
                    },
                    "summary": {"ended": "finished", "images": 100},
                    "stations": stations,
                    "traceability": {"calibration_sha256": "ab" * 32},
                    "wall_s": 1.0,
                    "legs_found": 10,
                }
            )
    return lines


def test_a_study_of_a_gauge_with_known_spreads_finds_them(good_spec):
    spec = parse_study_spec(good_spec)
    a = analyse(spec, _lines(spec, np.random.default_rng(1), ev=0.01, av=0.0))
    for q in ("gap", "flush"):
        # EV estimated with 3 x 3 x 2 = 18 degrees of freedom: within a factor 0.6-1.4 of the truth (χ² 95 %)
        assert 0.006 < a[q]["ev_mm"] < 0.014
        assert a[q]["repeatability_check"]["agrees"] in (True, False)
        assert set(a[q]) >= {"grr_percent_tolerance", "grr_percent_tv", "ndc", "bias"}
    # the re-found offsets were drawn with sd 0.5 mm
    assert 0.25 < a["refind"]["sd_mm"] < 0.8


def test_a_missing_station_reading_stops_the_analysis_with_its_name(good_spec):
    spec = parse_study_spec(good_spec)
    with pytest.raises(StudyError, match="A .calibration 2, trial 1"):
        analyse(spec, _lines(spec, np.random.default_rng(2), missing=True))


def test_capability_of_a_station_across_runs_uses_rbar_over_d2():
    x = np.array([[1.00, 1.02, 0.98], [1.01, 0.99, 1.00], [1.02, 1.00, 0.98]])
    c = capability(x, None, 0.5, 1.5)
    rbar = np.mean([0.04, 0.02, 0.04])
    assert c["sigma_within_mm"] == pytest.approx(rbar / 1.693)
    assert c["cp"] == pytest.approx(1.0 / (6 * rbar / 1.693))
    assert c["cpk"] <= c["cp"]


def test_the_study_report_is_one_page_with_its_charts_and_tables(good_spec, tmp_path):
    from seamtrack.study.report import write_study_report

    spec = parse_study_spec(good_spec)
    lines = _lines(spec, np.random.default_rng(3))
    res = StudyResult(spec, lines, analyse(spec, lines), 12.0, Path(tmp_path))
    html = write_study_report(res, tmp_path / "r.html").read_text(encoding="utf-8")
    for chart in ("study-range", "study-mean", "study-interaction", "study-spread", "xbar-r-gap-A"):
        assert f'data-chart="{chart}' in html
    assert "ANOVA" in html and "Cp/Cpk" in html and "http" not in html.replace("http://www.w3.org", "")
    out = study_json(res)
    assert set(out) >= {"gap", "flush", "refind", "study"}
    assert out["gap"]["grr_percent_tolerance"] > 0


def test_resume_runs_only_the_trials_the_folder_lacks(good_spec, tmp_path, monkeypatch):
    import json as _json

    from seamtrack.study import runner

    spec = parse_study_spec(good_spec)
    lines = _lines(spec, np.random.default_rng(4))
    out = tmp_path / "s"
    out.mkdir()
    (out / "spec.toml").write_text(spec.text, encoding="utf-8")
    # 8 of 9 runs done, the last line cut by a kill
    (out / "trials.jsonl").write_text(
        "".join(_json.dumps(ln) + "\n" for ln in lines[:8]) + '{"params": {"op', encoding="utf-8"
    )
    asked = []

    class Engine:
        def map_unordered(self, todo, base_dir, fn):
            asked.extend((p["operator"], p["trial"]) for p in todo)
            yield from (lines[8],)

        def close(self, kill=False):
            pass

    monkeypatch.setattr(runner, "operator_heads", lambda spec, out_dir: ["h"] * len(spec.operators))
    res = runner.run_study(spec, out, Engine, resume=True)
    assert asked == [(2, 2)]
    assert len(res.lines) == 9 and res.analysis["gap"]["n_trials"] == 3
    with pytest.raises(StudyError, match="another study"):
        (out / "spec.toml").write_text("other", encoding="utf-8")
        runner.run_study(spec, out, Engine, resume=True)


def test_every_run_renders_with_the_one_physical_head_and_each_operator_measures_with_its_own(good_spec, tmp_path):
    from seamtrack.sensor.config import load_sensor_config
    from seamtrack.study.runner import operator_heads, plan_trials

    spec = parse_study_spec(good_spec)
    heads = operator_heads(spec, tmp_path)
    runs = plan_trials(spec, heads)
    assert len(runs) == 9 and len({r["seed"] for r in runs}) == 9
    assert len({r["true_head"] for r in runs}) == 1 and runs[0]["true_head"] is not None
    # three calibrations, each shared by that operator's trials, and each off the physical head
    assert len({r["vision_head"] for r in runs}) == 3
    true = load_sensor_config(runs[0]["true_head"])
    for h in heads:
        assert not np.allclose(load_sensor_config(h).T_base_cam.t, true.T_base_cam.t)
