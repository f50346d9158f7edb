"""Bad study specs: one line naming the key, nothing run (exit 2 through the CLI)."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from seamtrack.study.spec import StudySpecError, parse_study_spec

GOOD = """
name = "t"
world = "paper-sawtooth"
tolerances = "default"
trials = 3
[operators]
vary = "calibration"
draws = [1, 2, 3]
[[station]]
name = "A"
corner = 0
after_mm = 100
[[station]]
name = "B"
corner = 1
after_mm = 175
[[station]]
name = "C"
s_mm = 2500
"""


def _without(text: str, line: str) -> str:
    assert line in text
    return text.replace(line, "")


def test_the_good_spec_parses_and_places_its_stations_on_the_seam():
    spec = parse_study_spec(GOOD)
    assert [s.name for s in spec.stations] == ["A", "B", "C"]
    assert len(spec.operators) == 3 and spec.trials == 3
    # corner 1 of a run from the start (half way along the second zig-zag edge) is the vertex
    # (536.2, 700); 175 mm past it is half way down the third edge (350 mm long)
    from seamtrack.sim.world_file import load_world

    seam = load_world("paper-sawtooth").seams[0]
    p = seam.point_at(spec.stations[1].true_s_mm)
    mid = (seam.vertices[2] + seam.vertices[3]) / 2
    assert abs(p - mid).max() < 0.5  # the layout's vertices are given to 0.1 mm


@pytest.mark.parametrize(("text", "key"), [
    (GOOD.split("[[station]]")[0], "station"),                                   # no stations
    (GOOD.replace("draws = [1, 2, 3]", "draws = [1]"), "operators"),             # one operator
    (GOOD.replace("trials = 3", "trials = 1"), "trials"),                        # one trial
    (GOOD.replace("s_mm = 2500", "s_mm = 9000"), "station.C.s_mm"),              # off the seam
    (GOOD.replace("after_mm = 175", "after_mm = 400"), "station.B.after_mm"),    # past the leg's end
    (GOOD.replace("after_mm = 175", "after_mm = 10"), "station.B"),              # at a corner
    (_without(GOOD, 'tolerances = "default"\n'), "tolerances"),                  # tolerances missing
    (GOOD.replace("trials = 3", "trials = 3\ntrails = 3"), "trails"),            # unknown key
    (GOOD.replace('vary = "calibration"', 'vary = "weather"'), "operators.vary"),
    (GOOD.replace("corner = 1\n", ""), "station.B"),                              # after_mm without corner
])
def test_a_bad_spec_is_one_line_naming_the_key(text, key):
    with pytest.raises(StudySpecError) as err:
        parse_study_spec(text, label="s.toml")
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(f"s.toml: {key}"), msg


def test_the_cli_refuses_a_bad_spec_with_exit_2_and_runs_nothing(tmp_path, monkeypatch):
    from seamtrack.cli import main

    (tmp_path / "s.toml").write_text(GOOD.replace("trials = 3", "trials = 1"), encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(main, ["study", "s.toml"])
    assert res.exit_code == 2
    assert "trials" in res.output and len(res.output.strip().splitlines()) == 1
    assert not (tmp_path / "studies").exists()  # nothing was run or written
