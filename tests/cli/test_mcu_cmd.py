"""`seamtrack mcu`."""

import pytest
from click.testing import CliRunner

from seamtrack.cli import main


@pytest.mark.timeout(20)
def test_mcu_prints_a_device_path_and_stops():
    result = CliRunner().invoke(main, ["mcu", "--duration", "0.2"])
    assert result.exit_code == 0, result.output
    device = result.stdout.splitlines()[0]
    assert device.startswith("/dev/")


def test_a_bad_robot_file_is_one_line_not_a_traceback(tmp_path):
    bad = tmp_path / "robot.toml"
    bad.write_text("name = 3\n")
    result = CliRunner().invoke(main, ["mcu", "--robot", str(bad)])
    assert result.exit_code == 2
    assert "robot.toml: name: expected a string" in result.output
    assert "Traceback" not in result.output


def test_a_bad_profile_is_refused():
    result = CliRunner().invoke(main, ["mcu", "--profile", "rough"])
    assert result.exit_code == 2 and "rough" in result.output
