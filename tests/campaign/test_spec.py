"""Campaign specs: what runs they stand for, and one clear line for each kind of mistake."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from seamtrack.campaign.spec import SpecError, parse_spec, run_key
from seamtrack.cli import main

SIMPLEST = """
[campaign]
worlds = ["straight"]
controllers = ["continuous", "stepwise"]
noise = ["realistic"]
seeds = [1, 2]
"""


def test_the_simplest_spec_is_four_runs():
    runs = parse_spec(SIMPLEST).runs()
    assert len(runs) == 4
    assert {(r["controller"], r["seed"]) for r in runs} == {(c, s) for c in ("continuous", "stepwise") for s in (1, 2)}
    assert all(r["world"] == "straight" and r["noise"] == "realistic" for r in runs)


def test_a_run_is_known_by_its_parameters_alone():
    a, b = parse_spec(SIMPLEST).runs(), parse_spec(SIMPLEST.replace("seeds = [1, 2]", "seeds = [2, 1]")).runs()
    assert {run_key(r) for r in a} == {run_key(r) for r in b}
    assert len({run_key(r) for r in a}) == 4
    # the order of keys in a mapping does not change the run
    r = a[0]
    assert run_key(dict(reversed(list(r.items())))) == run_key(r)


def test_ranges_include_both_ends_and_multiply():
    spec = parse_spec(
        SIMPLEST + "start_offsets_mm = {from = -60, to = 60, step = 15}\n"
        "start_yaws_deg = {from = -45, to = 45, step = 7.5}\n"
    )
    assert spec.dimensions["start_offset_mm"] == tuple(float(v) for v in range(-60, 61, 15))
    assert spec.dimensions["start_yaw_deg"][0] == -45.0 and spec.dimensions["start_yaw_deg"][-1] == 45.0
    assert len(spec.runs()) == 4 * 9 * 13


def test_draws_are_seeded_and_within_their_bounds():
    text = SIMPLEST + "start_offsets_mm = {uniform = [-60, 60]}\ndraws = 25\ndraw_seed = 7\n"
    a, b = parse_spec(text).runs(), parse_spec(text).runs()
    assert a == b and len(a) == 25
    assert all(-60 <= r["start_offset_mm"] <= 60 for r in a)
    assert len({r["start_offset_mm"] for r in a}) == 25  # a continuous draw: no two alike
    other = parse_spec(text.replace("draw_seed = 7", "draw_seed = 8")).runs()
    assert [r["start_offset_mm"] for r in other] != [r["start_offset_mm"] for r in a]


def test_the_run_settings_reach_every_run():
    spec = parse_spec(SIMPLEST + "max_seam_mm = 150\nmax_time_s = 10\n")
    assert spec.partial
    assert all(r["max_seam_mm"] == 150 and r["max_time_s"] == 10 for r in spec.runs())


@pytest.mark.parametrize(
    "change, key",
    [
        (('worlds = ["straight"]', 'worlds = ["nowhere"]'), "campaign.worlds"),
        (("seeds = [1, 2]", "seeds = []"), "campaign.seeds"),
        (('controllers = ["continuous", "stepwise"]', "controllers = []"), "campaign.controllers"),
        (("seeds = [1, 2]", "seeds = {from = 5, to = 1}"), "campaign.seeds"),
        (('noise = ["realistic"]', 'noise = ["realistic"]\nwrolds = ["straight"]'), "campaign.wrolds"),
        (("[campaign]", "[campaing]"), "campaing"),
        (('controllers = ["continuous", "stepwise"]', 'controllers = ["pid"]'), "campaign.controllers"),
        (('noise = ["realistic"]', 'noise = ["loud"]'), "campaign.noise"),
        (("seeds = [1, 2]", "seeds = [1, 1]"), "campaign.seeds"),
        (("seeds = [1, 2]", "seeds = [1.5]"), "campaign.seeds"),
        (("seeds = [1, 2]", "seeds = [1]\nstart_offsets_mm = {uniform = [-1, 1]}"), "campaign.start_offsets_mm"),
        (("seeds = [1, 2]", "seeds = [1]\nframe_rates_hz = [100]"), "campaign.frame_rates_hz"),
        (("seeds = [1, 2]", 'seeds = [1]\nedge_breaks = ["Z3"]'), "campaign.edge_breaks"),
        (("seeds = [1, 2]", "seeds = [1]\nmax_time_s = -1"), "campaign.max_time_s"),
        (("seeds = [1, 2]", "seeds = [1]\n[success]\nposition_error_mm = 1"), "success.position_error_mm"),
    ],
)
def test_a_bad_spec_names_the_key(change, key):
    text = SIMPLEST.replace(*change)
    with pytest.raises(SpecError) as info:
        parse_spec(text, label="bad.toml")
    msg = str(info.value)
    assert msg.startswith(f"bad.toml: {key}:"), msg
    assert "\n" not in msg


def test_the_kinds_of_mistake_say_what_is_wrong():
    def err(change):
        with pytest.raises(SpecError) as info:
            parse_spec(SIMPLEST.replace(*change))
        return str(info.value)

    assert "unknown world 'nowhere'" in err(('"straight"]', '"nowhere"]'))
    assert "empty" in err(("seeds = [1, 2]", "seeds = []"))
    assert "has no values" in err(("seeds = [1, 2]", "seeds = {from = 5, to = 1}"))
    assert "unknown key" in err(("seeds = [1, 2]", "seeds = [1]\nspeeds = [100]"))


def test_a_bad_spec_exits_2_with_one_line_and_runs_nothing(tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text(SIMPLEST.replace('"straight"]', '"nowhere"]'), encoding="utf-8")
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["campaign", str(spec), "--out", str(out)])
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "campaign.worlds" in lines[0], res.output
    assert not out.exists()


def test_world_files_are_read_relative_to_the_spec(tmp_path):
    from importlib import resources

    text = resources.files("seamtrack").joinpath("data/worlds/straight.toml").read_text(encoding="utf-8")
    (tmp_path / "mine.toml").write_text(text, encoding="utf-8")
    spec = parse_spec(SIMPLEST.replace('"straight"]', '"mine.toml"]'), base_dir=tmp_path)
    assert {r["world"] for r in spec.runs()} == {"mine.toml"}
    with pytest.raises(SpecError, match="campaign.worlds"):
        parse_spec(SIMPLEST.replace('"straight"]', '"mine.toml"]'), base_dir=tmp_path / "elsewhere")


PARTS = (
    SIMPLEST
    + """
[[part]]
name = "reference"

[[part]]
name = "harsh"
controllers = ["continuous"]
noise = ["harsh"]
seeds = [1, 2, 3]

[part.success]
position_error_max_mm = 2.0

[[part]]
name = "again"
controllers = ["stepwise"]
"""
)


def test_parts_are_the_union_of_their_products_each_run_once():
    spec = parse_spec(PARTS)
    runs = spec.runs()
    # reference: 2 controllers x 2 seeds; harsh: 3 seeds; "again" is inside the reference part
    assert len(runs) == 4 + 3
    assert len({run_key(r) for r in runs}) == len(runs)
    harsh = next(p for p in spec.parts if p.name == "harsh")
    assert {r["noise"] for r in spec.part_runs(harsh)} == {"harsh"}
    assert harsh.success.position_error_max_mm == 2.0
    assert spec.parts[0].success == spec.success  # the campaign's criteria where a part gives none
    assert spec.dimensions["noise"] == ("realistic", "harsh")


def test_a_bad_part_names_the_part_and_the_key():
    with pytest.raises(SpecError, match=r"^spec: part.harsh: noise: unknown noise profile 'loud'"):
        parse_spec(PARTS.replace('noise = ["harsh"]', 'noise = ["loud"]'))
    with pytest.raises(SpecError, match=r"^spec: part.harsh.nosie: unknown key"):
        parse_spec(PARTS.replace('noise = ["harsh"]', 'nosie = ["harsh"]'))


def test_the_speed_dimensions_reach_each_run_and_its_run_spec(tmp_path):
    from seamtrack.campaign.execute import run_spec_of

    spec = parse_spec(
        SIMPLEST.replace('"continuous", "stepwise"', '"continuous"') + "speeds_mm_s = [300.0]\n"
        "accels_mm_s2 = [1000.0]\nyaw_accels_deg_s2 = [270.0]\nframe_rates_hz = [60.0]\nlatencies_ms = [10.0]\n"
        "frame_timing = [true]\nclock_skews_ms = [0.0, 5.0]\nblur_limits_px = [1.0]\n"
    )
    runs = spec.runs()
    assert len(runs) == 4 and {r["clock_skew_ms"] for r in runs} == {0.0, 5.0}
    rs = run_spec_of(next(r for r in runs if r["clock_skew_ms"] == 5.0), tmp_path)
    assert (rs.max_accel_mm_s2, rs.max_yaw_accel_deg_s2, rs.latency_ms) == (1000.0, 270.0, 10.0)
    assert rs.frame_timing and rs.clock_skew_ms == 5.0 and rs.blur_limit_px == 1.0


def test_an_acceleration_beyond_the_wheels_traction_is_refused_naming_the_key():
    # the reference robot's rollers (mu 0.5) slide at 2450 mm/s²; its margin of 2 allows half
    with pytest.raises(SpecError, match=r"campaign\.accels_mm_s2: .*friction"):
        parse_spec(SIMPLEST + "accels_mm_s2 = [1000.0, 2000.0]\n")


def test_a_latency_longer_than_the_frame_period_is_refused_naming_the_key():
    # 60 frames/s leave 16.7 ms a frame: a 20 ms capture-to-command loop cannot keep up
    with pytest.raises(SpecError, match=r"campaign\.latencies_ms: 20 ms: need .*latency_s < frame_period_s"):
        parse_spec(SIMPLEST + "frame_rates_hz = [60.0]\nlatencies_ms = [20.0]\n")
    with pytest.raises(SpecError, match=r"campaign\.frame_rates_hz: 80 Hz"):  # the default 15 ms at 12.5 ms
        parse_spec(SIMPLEST + "frame_rates_hz = [80.0]\n")
