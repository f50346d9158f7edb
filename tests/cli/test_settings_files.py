"""A bad settings file (sensor head, world, robot, tolerances) is bad input: exit code 2 and one
line naming the file and the field by its TOML path, never a traceback, and nothing run."""

from __future__ import annotations

from importlib import resources

import pytest
from click.testing import CliRunner

from seamtrack.cli import main


def _shipped(name: str) -> str:
    return resources.files("seamtrack").joinpath(f"data/{name}").read_text(encoding="utf-8")


W, T = "worlds/straight.toml", "tolerances.toml"

# (option, shipped file, text replaced, replacement, the message's start after "Error: ")
CASES = [
    # the sensor head
    ("--sensor", "sensor.toml", "fx = 1092.0", 'fx = "long"', "bad.toml: camera.fx: expected a number, got 'long'"),
    ("--sensor", "sensor.toml", "bit_depth = 10", "bit_depth = 20", "bad.toml: camera.bit_depth: must be at most 16"),
    (
        "--sensor",
        "sensor.toml",
        "yaw_deg = 0.0\nhalf",
        "yaw_deg = 0.0\ncolour = 3\nhalf",
        "bad.toml: laser[0].colour: unknown field",
    ),
    (
        "--sensor",
        "sensor.toml",
        'name = "b"\nx_mm = 70.0\ntilt_deg = 30.0',
        'name = "b"\nx_mm = 70.0\ntilt_deg = 80.0',
        "bad.toml: laser[1].tilt_deg: must be below 70, got 80.0",
    ),
    # a world
    ("--world", W, "[skin]", "[skin]\nalbedo = true", "bad.toml: skin.albedo: expected a number"),
    (
        "--world",
        W,
        "[skin]",
        "[skin]\nalbedo = 1.5",
        "bad.toml: skin.albedo: must be at most 0.95",
    ),
    (
        "--world",
        W,
        "y_mm = 30.0",
        "y_mm = 30.0\nspeed = 3",
        "bad.toml: start.speed: unknown field",
    ),
    (
        "--world",
        W,
        "[[0.25, 700.0, 20.0]",
        "[[0.25, 5.0, 20.0]",
        "bad.toml: seam[0].gap_mm.variation[0]: wavelength_mm must be at least 10 mm",
    ),
    # the robot
    ("--robot", "robot.toml", "retries = 3", "retries = 3.5", "bad.toml: link.retries: expected a whole number"),
    (
        "--robot",
        "robot.toml",
        "max_speed_mm_s = 150.0",
        "max_speed_mm_s = -1.0",
        "bad.toml: limits.max_speed_mm_s: expected a positive number",
    ),
    ("--robot", "robot.toml", "[battery]", "[battery]\ncells = 3", "bad.toml: battery.cells: unknown field"),
    (
        "--robot",
        "robot.toml",
        "max_wheel_speed_rpm = 120.0",
        "max_wheel_speed_rpm = 200.0",
        "bad.toml: limits.max_wheel_speed_rpm: must not exceed drive.free_speed_rpm (150)",
    ),
    # the tolerances
    (
        "--tolerances",
        "tolerances.toml",
        "max_abs_mm = 0.3",
        'max_abs_mm = "0.3"',
        "bad.toml: flush.max_abs_mm: expected a number, got '0.3'",
    ),
    (
        "--tolerances",
        "tolerances.toml",
        "min_readings = 3",
        "min_readings = 0",
        "bad.toml: leg.min_readings: must be at least 1",
    ),
    (
        "--tolerances",
        "tolerances.toml",
        "[leg]",
        "[leg]\nmax_readings = 9",
        "bad.toml: leg.max_readings: unknown field",
    ),
    (
        "--tolerances",
        "tolerances.toml",
        "min_mm = 0.5",
        "min_mm = 2.0",
        "bad.toml: gap.min_mm: (2) must be below gap.max_mm (1.5)",
    ),
]


@pytest.mark.parametrize("option,shipped,old,new,message", CASES, ids=[f"{c[0]}:{c[4].split(':')[1]}" for c in CASES])
def test_a_bad_settings_file_is_one_line_naming_the_field_and_exit_code_2(tmp_path, option, shipped, old, new, message):
    text = _shipped(shipped)
    assert old in text, "the shipped file changed: update the case"
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(old, new, 1))
    db, out = tmp_path / "runs.db", tmp_path / "run"
    args = ["run", "--db", str(db), "--out", str(out), option, str(bad)]
    r = CliRunner().invoke(main, args if option == "--world" else args + ["--world", "straight"])
    assert r.exit_code == 2, r.output
    lines = r.output.strip().splitlines()
    assert lines[-1].startswith(f"Error: {message}"), r.output
    assert "Traceback" not in r.output and not out.exists()
