"""`seamtrack measure`: JSON Lines, the summary, errors per file."""

from __future__ import annotations

import json
import math

import cv2
import pytest
from click.testing import CliRunner

from seamtrack.cli import main
from seamtrack.geometry import Pose2
from seamtrack.sensor import reference_head


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    from seamtrack.sim.render import Renderer
    from seamtrack.sim.world_file import load_world

    d = tmp_path_factory.mktemp("frames")
    head = reference_head()
    seam = d / "seam.png"
    cv2.imwrite(
        str(seam),
        Renderer(load_world("straight"), head, "realistic", seed=1).render(Pose2(300.0, 10.0, math.radians(-20.0))),
    )
    plain = d / "plain.png"
    cv2.imwrite(str(plain), Renderer(load_world("plain"), head, "realistic", seed=1).render(Pose2(100.0, 0.0, 0.2)))
    junk = d / "junk.png"
    junk.write_text("not an image")
    return seam, plain, junk


def test_json_lines_one_object_per_image(frames):
    seam, plain, _ = frames
    res = CliRunner().invoke(main, ["measure", "--json", str(seam), str(plain)])
    assert res.exit_code == 0, res.output
    lines = [json.loads(l) for l in res.output.splitlines()]
    assert [l["image"] for l in lines] == [str(seam), str(plain)]
    assert lines[0]["case"] == "single" and lines[0]["seams"][0]["crossings"]
    assert lines[1]["case"] == "none" and lines[1]["seams"] == []


def test_unreadable_file_is_named_and_others_still_measured(frames):
    seam, _, junk = frames
    res = CliRunner().invoke(main, ["measure", str(junk), str(seam), "missing.png"])
    assert res.exit_code == 2
    assert f"{seam}: single" in res.stdout
    errors = [l for l in res.stderr.splitlines() if l.startswith("Error:")]
    assert len(errors) == 2 and str(junk) in errors[0] and "missing.png" in errors[1]


def test_edge_break_narrows_each_gap_by_twice_the_model_offset(frames):
    from seamtrack.vision import EdgeBreak

    seam, _, _ = frames
    runs = [CliRunner().invoke(main, ["measure", "--json", *opt, str(seam)]) for opt in ([], ["--edge-break", "R0.1"])]
    assert all(r.exit_code == 0 for r in runs), [r.output for r in runs]
    sharp, rounded = ([c["gap_mm"] for c in json.loads(r.output)["seams"][0]["crossings"]] for r in runs)
    # the same picture and edges: only the declared finish's correction differs (gaps printed to
    # 1e-4 mm): twice the offset on the stripe's reading, twice the offset over the dark line's
    # contrast on the ambient image's (its floor lit by the hangar: the contrast above 0.9 here),
    # the combined gap in between
    off = 2 * EdgeBreak("round", 0.1).optical_offset_mm
    for a, b in zip(sharp, rounded, strict=True):
        assert off - 2e-4 <= a - b <= off / 0.9 + 2e-4


@pytest.mark.parametrize("spec", ["X0.1", "R", "R-0.1", "C0", "round"])
def test_bad_edge_break_is_one_line_exit_2(frames, spec):
    seam, _, _ = frames
    res = CliRunner().invoke(main, ["measure", "--edge-break", spec, str(seam)])
    assert res.exit_code == 2 and "edge break" in res.output and "Traceback" not in res.output


def test_a_png_header_bomb_is_one_line_and_never_decoded(tmp_path):
    # issue 11, item 13: 40 000 x 40 000 gave an OpenCV traceback, 30 000 x 30 000 was decoded (GBs) first
    import importlib.util
    import subprocess
    import sys
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("_imf", Path(__file__).parents[1] / "test_image_file.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    paths = []
    for side in (30_000, 40_000):
        p = tmp_path / f"bomb{side}.png"
        p.write_bytes(mod.png_bomb(side, side))
        paths.append(str(p))
    src = str(Path(__file__).parents[2] / "src")
    out = subprocess.run(
        [sys.executable, "-m", "seamtrack", "measure", *paths],
        capture_output=True,
        text=True,
        env={"PYTHONPATH": src, "PATH": "/usr/bin:/bin"},
        timeout=120,
    )
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    errors = out.stderr.strip().splitlines()
    assert len(errors) == 2 and all(e.startswith("Error: cannot measure") and "not decoded" in e for e in errors)
