"""Tolerances from configuration, and the verdicts of readings, legs and runs."""

from __future__ import annotations

import pytest

from seamtrack.configfile import ConfigError
from seamtrack.records.tolerances import Tolerances, leg_verdicts, load_tolerances, reading_verdict, run_verdict


def test_defaults_file_gives_the_wing_skin_tolerances():
    t = load_tolerances(None)
    assert (t.gap_min_mm, t.gap_max_mm, t.flush_max_abs_mm) == (0.5, 1.5, 0.3)
    assert t == Tolerances()


def test_user_file_is_read_and_a_bad_one_named(tmp_path):
    p = tmp_path / "tol.toml"
    p.write_text('name = "tight"\n[gap]\nmin_mm = 0.8\nmax_mm = 1.2\n[flush]\nmax_abs_mm = 0.1\n')
    t = load_tolerances(p)
    assert (t.gap_min_mm, t.gap_max_mm, t.flush_max_abs_mm, t.name) == (0.8, 1.2, 0.1, "tight")
    p.write_text("[gap]\nmin_mm = 1.2\nmax_mm = 0.8\n[flush]\nmax_abs_mm = 0.1\n")
    with pytest.raises(ConfigError, match="gap.min_mm"):
        load_tolerances(p)
    p.write_text("[gap]\nmin_mm = 0.5\nmax_mm = 1.5\n[flush]\nmax_abs_mm = 0.1\nmaxx = 1\n")
    with pytest.raises(ConfigError, match=r"tol.toml: flush\.maxx: unknown field"):
        load_tolerances(p)


@pytest.mark.parametrize(
    "gap, flush, verdict",
    [
        (1.0, 0.0, "ok"),
        (0.5, 0.3, "ok"),
        (1.5, -0.3, "ok"),  # the limits are in tolerance
        (0.49, 0.0, "out"),
        (1.51, 0.0, "out"),
        (1.0, 0.31, "out"),
        (1.0, -0.31, "out"),
        (None, 0.1, "unknown"),
        (None, 0.4, "out"),  # a flush out needs no gap
    ],
)
def test_reading_verdict(gap, flush, verdict):
    assert reading_verdict(Tolerances(), gap, flush) == verdict


def test_leg_fails_on_any_reading_out_and_needs_enough_readings_to_pass():
    t = Tolerances(min_readings=3)
    rs = (
        [{"seam": 0, "leg": 0, "gap_mm": 1.0, "flush_mm": 0.0}] * 3
        + [{"seam": 0, "leg": 1, "gap_mm": 1.0, "flush_mm": 0.0}] * 2
        + [{"seam": 0, "leg": 2, "gap_mm": 1.0, "flush_mm": 0.0}] * 5
        + [{"seam": 0, "leg": 2, "gap_mm": 2.0, "flush_mm": 0.0}]
    )
    legs = leg_verdicts(t, rs)
    assert [legs[(0, k)]["verdict"] for k in range(3)] == ["pass", "not measured", "fail"]
    assert run_verdict(legs, completed=True) == "fail"
    del legs[(0, 2)]
    assert run_verdict(legs, completed=True) == "incomplete"
    del legs[(0, 1)]
    assert run_verdict(legs, completed=True) == "pass"
    assert run_verdict(legs, completed=False) == "incomplete"
