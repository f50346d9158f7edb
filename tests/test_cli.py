import json
import subprocess
import sys

import cv2
import pytest
from click.testing import CliRunner

from seamtrack.cli import main


def run(*args):
    return CliRunner().invoke(main, list(args))


def test_worlds_lists_one_name_a_line():
    r = run("worlds")
    assert r.exit_code == 0
    assert "paper-sawtooth" in r.output.splitlines()


def test_render_writes_the_image_and_its_truth(tmp_path):
    out, truth = tmp_path / "f.png", tmp_path / "t.json"
    r = run(
        "render",
        "--world",
        "paper-sawtooth",
        "--pose",
        "402,587,40",
        "--out",
        str(out),
        "--truth",
        str(truth),
        "--seed",
        "3",
    )
    assert r.exit_code == 0, r.output
    img = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)
    assert img.shape == (256, 1024) and img.dtype.name == "uint16"
    t = json.loads(truth.read_text())
    assert t["case"] == "single" and abs(t["seams"][0]["theta_deg"] - 90.0) < 0.01


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--world", "atlantis"], "unknown world"),
        (["--pose", "1,2"], "malformed pose"),
        (["--pose", "a,b,c"], "malformed pose"),
        (["--noise", "loud"], "loud"),
    ],
)
def test_render_bad_arguments_exit_2_with_one_line(tmp_path, args, needle):
    r = run("render", "--out", str(tmp_path / "x.png"), *args)
    assert r.exit_code == 2
    assert needle in r.output


def test_render_to_an_unwritable_place_exits_2(tmp_path):
    r = run("render", "--out", str(tmp_path / "no" / "such" / "x.png"))
    assert r.exit_code == 2 and "cannot write" in r.output


def test_the_installed_command_runs():
    r = subprocess.run([sys.executable, "-m", "seamtrack", "worlds"], capture_output=True, text=True)
    assert r.returncode == 0 and "straight" in r.stdout
