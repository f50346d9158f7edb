"""The board file: round trip, checks, and the plate's geometry."""

from __future__ import annotations

import pytest

from seamtrack.calibration.board import Board, board_toml, load_board
from seamtrack.calibration.errors import CalibrationError


def test_board_file_round_trips(tmp_path):
    b = Board(squares_x=20, squares_y=4, square_mm=6.0, marker_mm=4.5, band_mm=10.0, thickness_mm=2.0)
    p = tmp_path / "board.toml"
    p.write_text(board_toml(b))
    assert load_board(p) == b


@pytest.mark.parametrize(
    "field,value,word",
    [("dictionary", '"DICT_NOPE"', "dictionary"), ("marker_mm", "7.0", "marker_mm"), ("squares_x", "2", "squares_x")],
)
def test_bad_board_file_names_the_field(tmp_path, field, value, word):
    text = board_toml(Board()).replace(f"{field} = ", f"{field} = {value}\n#", 1)
    p = tmp_path / "board.toml"
    p.write_text(text)
    with pytest.raises(CalibrationError, match=word):
        load_board(p)


def test_back_field_corners_follow_the_front_by_the_band():
    b = Board()
    pts = b.corner_points()
    n = b.corners_per_field
    assert len(pts) == 2 * n
    # the same corner of both fields lies one field height plus the band apart along y
    assert pts[n + 5, 1] - pts[5, 1] == pytest.approx(b.field_size_mm[1] + b.band_mm)
    assert pts[n + 5, 0] == pts[5, 0]


def test_too_many_markers_for_the_dictionary_is_refused():
    with pytest.raises(ValueError, match="markers"):
        Board(squares_x=30, squares_y=8, dictionary="DICT_4X4_100")
