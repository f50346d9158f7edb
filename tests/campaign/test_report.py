"""The campaign report: success judged from the criteria, the envelope on its grid, one self-contained page."""

from __future__ import annotations

import json

from seamtrack.campaign.manifest import Manifest
from seamtrack.campaign.report import campaign_table, judge, write_report
from seamtrack.campaign.spec import parse_spec, run_key

ENVELOPE = """
[campaign]
name = "env"
worlds = ["straight"]
controllers = ["continuous", "stepwise"]
start_offsets_mm = [-30, 0, 30]
start_yaws_deg = [-20, 20]
max_seam_mm = 100

[success]
final_position_error_max_mm = 5.0
"""


def _line(params, *, ended="limit", reason="partial lap: 100 mm of seam followed", final=1.0, pos=0.5, images=10):
    straight = {
        "images": images,
        "position_error_mm": {"max": pos, "rms": pos / 2, "mean": pos / 2},
        "position_error_at_o_mm": {"max": pos, "rms": pos / 2, "mean": pos / 2},
        "angle_error_deg": {"max": 0.1, "rms": 0.05, "mean": 0.05},
    }
    summary = {
        "world": params["world"],
        "controller": params["controller"],
        "noise": "realistic",
        "seed": 1,
        "completed": ended == "finished",
        "lost": ended == "lost",
        "ended": ended,
        "reason": reason,
        "images": 20,
        "sim_time_s": 5.0,
        "searches": 0,
        "straight": straight,
        "coverage": {"fraction": 0.5},
        "corners": {"passed": 0, "total": 0},
    }
    figures = {
        "frame_ms_p50": 5.0,
        "frame_ms_p95": 7.0,
        "searches_at_corners": 0,
        "final_position_error_mm": final,
        "final_position_error_at_o_mm": final,
        "final_angle_error_deg": 0.2,
    }
    return {"key": run_key(params), "params": params, "summary": summary, "figures": figures, "wall_s": 1.0}


def test_success_follows_the_criteria():
    spec = parse_spec(ENVELOPE)
    p = spec.runs()[0]
    assert judge(_line(p), spec) == (True, "")
    assert judge(_line(p, final=7.0), spec) == (False, "off the seam at the end")
    assert judge(_line(p, ended="lost", reason="lost"), spec) == (False, "lost")
    # the partial lap's time ran out before its length was done: not a success
    assert judge(_line(p, reason="image or time limit reached"), spec) == (False, "too slow")
    assert judge({"key": "k", "params": p, "error": "ValueError: x"}, spec) == (False, "error")
    strict = parse_spec(ENVELOPE.replace("final_position_error_max_mm = 5.0", "position_error_max_mm = 0.4"))
    assert judge(_line(p), strict) == (False, "position error")
    assert judge(_line(p, images=0), strict) == (False, "no straight run")


def test_the_envelope_is_the_success_rate_on_the_offset_yaw_grid():
    spec = parse_spec(ENVELOPE)
    lines = [
        _line(p, final=7.0 if (p["controller"] == "stepwise" and p["start_offset_mm"] == 30) else 1.0)
        for p in spec.runs()
    ]
    t = campaign_table(spec, lines)
    assert t["overall"]["runs"] == 12 and t["overall"]["success"] == 10
    env = {e["group"]["controller"]: e for e in t["envelope"]}
    assert env["continuous"]["success"] == 6
    # rows are yaws, columns offsets; the stepwise method fails only at +30 mm
    assert env["stepwise"]["success_rate"] == [[1.0, 1.0, 0.0], [1.0, 1.0, 0.0]]
    by_off = {r["value"]: r["success_rate"] for r in t["by_dimension"]["start_offset_mm"]}
    assert by_off == {-30.0: 1.0, 0.0: 1.0, 30.0: 0.5}
    assert t["overall"]["failures"] == {"off the seam at the end": 2}


def test_the_page_is_self_contained_and_the_table_is_json(tmp_path):
    spec = parse_spec(ENVELOPE)
    with Manifest(tmp_path / "manifest.jsonl") as m:
        for p in spec.runs():
            m.append(_line(p))
    table = write_report(spec, tmp_path)
    assert json.loads((tmp_path / "report.json").read_text(encoding="utf-8"))["overall"] == table["overall"]
    html = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert "data:image/png;base64," in html  # the envelope picture inlined
    assert 'src="http' not in html and 'href="http' not in html  # nothing fetched from elsewhere
    assert (tmp_path / "envelope-start.png").stat().st_size > 1000


def test_the_start_envelope_judges_when_o_came_onto_the_seam():
    spec = parse_spec(ENVELOPE.replace("final_position_error_max_mm = 5.0", "acquire_within_mm = 80"))
    p = spec.runs()[0]

    def at(mm):
        line = _line(p)
        line["figures"]["acquired_at_mm"] = mm
        return line

    assert judge(at(30.0), spec) == (True, "")
    assert judge(at(95.0), spec) == (False, "on the seam too late")
    assert judge(at(None), spec) == (False, "never on the seam")
