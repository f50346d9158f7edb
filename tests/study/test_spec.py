"""Bad study specs: one line naming the key, nothing run (exit 2 through the CLI)."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from seamtrack.study.spec import StudySpecError, parse_study_spec


def _without(text: str, line: str) -> str:
    assert line in text
    return text.replace(line, "")


def test_the_good_spec_parses_and_places_its_stations_on_the_seam(good_spec):
    spec = parse_study_spec(good_spec)
    assert [s.name for s in spec.stations] == ["A", "B", "C"]
    assert len(spec.operators) == 3 and spec.trials == 3
    # corner 1 of a run from the start (half way along the second zig-zag edge) is the vertex
    # (536.2, 700); 175 mm past it is half way down the third edge (350 mm long)
    from seamtrack.sim.world_file import load_world

    seam = load_world("paper-sawtooth").seams[0]
    p = seam.point_at(spec.stations[1].true_s_mm)
    mid = (seam.vertices[2] + seam.vertices[3]) / 2
    assert abs(p - mid).max() < 0.5  # the layout's vertices are given to 0.1 mm


@pytest.mark.parametrize(
    ("break_it", "key"),
    [
        (lambda t: t.split("[[station]]")[0], "station"),  # no stations
        (lambda t: t.replace("draws = [1, 2, 3]", "draws = [1]"), "operators"),  # one operator
        (lambda t: t.replace("trials = 3", "trials = 1"), "trials"),  # one trial
        (lambda t: t.replace("s_mm = 2500", "s_mm = 9000"), "station.C.s_mm"),  # off the seam
        (lambda t: t.replace("after_mm = 175", "after_mm = 400"), "station.B.after_mm"),  # past the leg's end
        (lambda t: t.replace("after_mm = 175", "after_mm = 10"), "station.B"),  # at a corner
        (lambda t: _without(t, 'tolerances = "default"\n'), "tolerances"),  # tolerances missing
        (lambda t: t.replace("trials = 3", "trials = 3\ntrails = 3"), "trails"),  # unknown key
        (lambda t: t.replace('vary = "calibration"', 'vary = "weather"'), "operators.vary"),
        (lambda t: t.replace("corner = 1\n", ""), "station.B"),  # after_mm without corner
        (lambda t: t.replace("trials = 3", "trials = 3\nmax_seam_mm = 1000"), "station.C"),  # beyond a partial lap
    ],
)
def test_a_bad_spec_is_one_line_naming_the_key(good_spec, break_it, key):
    text = break_it(good_spec)
    with pytest.raises(StudySpecError) as err:
        parse_study_spec(text, label="s.toml")
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(f"s.toml: {key}"), msg


def test_the_cli_refuses_a_bad_spec_with_exit_2_and_runs_nothing(good_spec, tmp_path, monkeypatch):
    from seamtrack.cli import main

    (tmp_path / "s.toml").write_text(good_spec.replace("trials = 3", "trials = 1"), encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(main, ["study", "s.toml"])
    assert res.exit_code == 2
    assert "trials" in res.output and len(res.output.strip().splitlines()) == 1
    assert not (tmp_path / "studies").exists()  # nothing was run or written
