"""`seamtrack calibrate`: bad sets give one line naming the cause, exit code 2, and write nothing."""

from __future__ import annotations

import shutil

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from seamtrack.calibration.board import Board, board_toml
from seamtrack.calibration.dataset import SetImage, manifest_toml
from seamtrack.cli import main
from seamtrack.geometry import Pose2
from seamtrack.sensor.model import reference_head
from seamtrack.calibration.capture import plan_steps
from seamtrack.sim.targets import Placement, TargetRenderer, draw_true_head, plate_pose

BOARD = Board()


@pytest.fixture(scope="module")
def one_height_set(tmp_path_factory):
    """A small set: camera views and laser views all with the plate's face at one height."""
    root = tmp_path_factory.mktemp("set")
    (root / "images").mkdir()
    true = draw_true_head(reference_head(), 11)
    target = TargetRenderer(BOARD, true, "realistic", 11)
    images = []
    t = BOARD.thickness_mm
    cams = [s for s in plan_steps(BOARD) if s.kind == "camera"][:10]
    for k, st in enumerate(cams):
        place, note = Placement(st.x_mm, st.y_mm, st.face_mm, st.yaw_deg, st.roll_deg, st.pitch_deg), st.note
        rel = f"images/camera_{k:02d}.png"
        cv2.imwrite(str(root / rel), target.render(plate_pose(BOARD, place), Pose2(), laser=False))
        images.append(SetImage(rel, "camera", False, None, note))
    x_mid = float(np.mean([true.stripe_on_plane(l, 0.0, t)[0] for l in true.lasers]))
    for k, dy in enumerate((-6.0, -2.0, 2.0, 6.0)):  # moved across, never up or down, never tilted
        rel = f"images/laser_{k:02d}.png"
        img = target.render(plate_pose(BOARD, Placement(x_mid, dy, t)), Pose2(), laser=True, exposure=0.5)
        cv2.imwrite(str(root / rel), img)
        images.append(SetImage(rel, "laser", True, None, "on the skin"))
    (root / "board.toml").write_text(board_toml(BOARD))
    (root / "set.toml").write_text(manifest_toml(images))
    return root


def _run(args):
    return CliRunner().invoke(main, args)


def _assert_one_line_error(res, *words):
    assert res.exit_code == 2, res.output
    lines = [l for l in res.output.splitlines() if l.strip()]
    assert len(lines) == 1 and lines[0].startswith("Error:"), res.output
    for w in words:
        assert w in lines[0], lines[0]


def _copy(src, dst):
    shutil.copytree(src, dst)
    return dst


def test_one_height_only_is_refused_and_no_head_written(one_height_set, tmp_path):
    out = tmp_path / "head.toml"
    res = _run(["calibrate", "all", str(one_height_set), "--out", str(out), "--groups", "0"])
    _assert_one_line_error(res, "not pinned down")
    assert not out.exists()


def test_unreadable_folder(tmp_path):
    out = tmp_path / "head.toml"
    _assert_one_line_error(_run(["calibrate", "all", str(tmp_path / "nope"), "--out", str(out)]), "no such folder")
    _assert_one_line_error(_run(["calibrate", "camera", str(tmp_path)]), "no set.toml")
    assert not out.exists()


def test_too_few_images(one_height_set, tmp_path):
    d = _copy(one_height_set, tmp_path / "s")
    text = (d / "set.toml").read_text()
    keep = text.split("[[image]]")[:4]  # the header and three images
    (d / "set.toml").write_text("[[image]]".join(keep))
    _assert_one_line_error(_run(["calibrate", "camera", str(d)]), "too few usable board images")


def test_images_of_the_wrong_size(one_height_set, tmp_path):
    d = _copy(one_height_set, tmp_path / "s")
    img = cv2.imread(str(d / "images/camera_03.png"), cv2.IMREAD_UNCHANGED)
    cv2.imwrite(str(d / "images/camera_03.png"), img[:, :512])
    _assert_one_line_error(_run(["calibrate", "camera", str(d)]), "camera_03.png", "512x256", "1024x256")


def test_no_board_in_any_image(one_height_set, tmp_path):
    d = _copy(one_height_set, tmp_path / "s")
    for p in (d / "images").glob("*.png"):
        cv2.imwrite(str(p), np.full((256, 1024), 300, np.uint16))
    _assert_one_line_error(_run(["calibrate", "camera", str(d)]), "no board found")


def test_board_file_of_another_dictionary(one_height_set, tmp_path):
    d = _copy(one_height_set, tmp_path / "s")
    (d / "board.toml").write_text(board_toml(Board(dictionary="DICT_5X5_250")))
    _assert_one_line_error(_run(["calibrate", "camera", str(d)]), "board.toml")


def test_board_file_with_fewer_squares_than_the_printed_board(one_height_set, tmp_path):
    d = _copy(one_height_set, tmp_path / "s")
    (d / "board.toml").write_text(board_toml(Board(squares_x=12)))
    _assert_one_line_error(_run(["calibrate", "camera", str(d)]), "board file does not match")


def test_compare_json_has_mapping_p95_and_max(tmp_path):
    import json

    from seamtrack.sensor.head_file import head_toml

    a = tmp_path / "a.toml"
    b = tmp_path / "b.toml"
    a.write_text(head_toml(reference_head()))
    b.write_text(head_toml(draw_true_head(reference_head(), 3)))
    res = _run(["calibrate", "compare", str(a), str(b), "--json"])
    assert res.exit_code == 0, res.output
    j = json.loads(res.output)
    assert j["mapping_mm"]["max"] >= j["mapping_mm"]["p95"] > 0.1  # build tolerances move the mapping by mm
