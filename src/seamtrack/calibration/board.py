"""The calibration board: two ChArUco fields either side of a blank band, from its TOML file.

The head's camera is a narrow strip (1024 x 256 px: 150 mm across, 37 mm
along the robot) and both laser stripes lie in its middle, 5 mm apart. A
stripe must be read on plain white (across the black squares its centre is
pulled towards the white ones), and the board's pose must be known where the
stripe lies: so the plate carries two ChArUco fields, ``front`` and ``back``,
of ``squares_x`` x ``squares_y`` squares each, with a blank band of
``band_mm`` between them. Laid with the band under the stripes, the camera
sees a row of corners on either side of them (the plane is interpolated,
not extrapolated); laid anywhere else it is an ordinary target.

Plate frame (OpenCV's board convention): origin at the front field's outer
top-left corner, x along the ``squares_x`` squares, y across them towards the
back field, z into the plate (a plate lying face up has z pointing down into
the skin). The front field's corners are at ``(i * square_mm, j * square_mm,
0)``; the back field's are the same shifted by ``back_offset_mm`` along y. The
back field's markers follow the front's (ids ``n .. 2n-1``), and so do its
corner ids. A plain border of ``border_mm`` runs round the plate.

A board file::

    [board]
    squares_x = 34
    squares_y = 5
    square_mm = 5.0
    marker_mm = 3.6
    dictionary = "DICT_4X4_250"
    thickness_mm = 1.5
    border_mm = 3.0
    band_mm = 12.0
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import cv2
import numpy as np

from seamtrack.calibration.errors import CalibrationError
from seamtrack.configfile import ConfigError, load_toml

__all__ = ["Board", "load_board", "board_toml", "DICTIONARIES"]

#: The ArUco dictionaries a board file may name (OpenCV's predefined ones).
DICTIONARIES = tuple(name for name in dir(cv2.aruco) if name.startswith("DICT_") and "APRILTAG" not in name)


@dataclass(frozen=True)
class Board:
    """A plate of two ChArUco fields either side of a blank band (lengths in mm)."""

    squares_x: int = 34
    squares_y: int = 5
    square_mm: float = 5.0
    marker_mm: float = 3.6
    dictionary: str = "DICT_4X4_250"
    thickness_mm: float = 1.5
    border_mm: float = 3.0
    band_mm: float = 12.0

    def __post_init__(self) -> None:
        if self.squares_x < 3 or self.squares_y < 3:
            raise ValueError("a board needs at least 3 x 3 squares")
        if not 0 < self.marker_mm < self.square_mm:
            raise ValueError("marker_mm must be positive and smaller than square_mm")
        if self.dictionary not in DICTIONARIES:
            raise ValueError(f"unknown ArUco dictionary {self.dictionary!r}")
        for name in ("thickness_mm", "border_mm", "band_mm"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must not be negative")
        size = int(self.dictionary.split("_")[-1])
        if 2 * self.markers_per_field > size:
            raise ValueError(f"two fields of {self.squares_x} x {self.squares_y} squares need "
                             f"{2 * self.markers_per_field} markers; {self.dictionary} has {size}")

    @cached_property
    def aruco_dictionary(self):
        return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))

    @property
    def markers_per_field(self) -> int:
        return (self.squares_x * self.squares_y) // 2

    @property
    def corners_per_field(self) -> int:
        return (self.squares_x - 1) * (self.squares_y - 1)

    @property
    def n_corners(self) -> int:
        return 2 * self.corners_per_field

    @property
    def n_markers(self) -> int:
        return 2 * self.markers_per_field

    @property
    def field_size_mm(self) -> tuple[float, float]:
        return self.squares_x * self.square_mm, self.squares_y * self.square_mm

    @property
    def back_offset_mm(self) -> float:
        """Shift of the back field along the plate's y."""
        return self.field_size_mm[1] + self.band_mm

    @property
    def pattern_size_mm(self) -> tuple[float, float]:
        w, h = self.field_size_mm
        return w, 2.0 * h + self.band_mm

    @property
    def extent_mm(self) -> tuple[float, float, float, float]:
        """The plate's (x0, y0, x1, y1) in the plate frame."""
        w, h = self.pattern_size_mm
        return -self.border_mm, -self.border_mm, w + self.border_mm, h + self.border_mm

    @property
    def band_rect_mm(self) -> tuple[float, float, float, float]:
        """The blank band's (x0, y0, x1, y1) in the plate frame."""
        x0, _, x1, _ = self.extent_mm
        h = self.field_size_mm[1]
        return x0, h, x1, h + self.band_mm

    @cached_property
    def fields(self) -> tuple["cv2.aruco.CharucoBoard", "cv2.aruco.CharucoBoard"]:
        """OpenCV's boards of the front and back fields (marker ids 0..n-1 and n..2n-1)."""
        n = self.markers_per_field
        size = (self.squares_x, self.squares_y)
        return tuple(cv2.aruco.CharucoBoard(size, self.square_mm, self.marker_mm, self.aruco_dictionary,
                                            np.arange(k * n, (k + 1) * n, dtype=np.int32)) for k in range(2))

    def corner_points(self) -> np.ndarray:
        """Every chessboard corner in the plate frame, shape (n_corners, 3), in corner-id order."""
        one = np.asarray(self.fields[0].getChessboardCorners(), dtype=float).reshape(-1, 3)
        return np.vstack([one, one + np.array([0.0, self.back_offset_mm, 0.0])])

    def pattern_image(self, px_per_square: int) -> np.ndarray:
        """The printed plate inside its border (uint8, 255 white), ``px_per_square``
        pixels per square, covering exactly [0, W] x [0, H] of the plate frame
        (``band_mm`` must be a whole number of pixels at that scale, to the nearest)."""
        w = self.squares_x * px_per_square
        h = self.squares_y * px_per_square
        band = int(round(self.band_mm / self.square_mm * px_per_square))
        front, back = (f.generateImage((w, h), marginSize=0, borderBits=1) for f in self.fields)
        return np.vstack([front, np.full((band, w), 255, np.uint8), back])


def load_board(path: str | Path) -> Board:
    """Read a board file; raises :class:`CalibrationError` naming the file and the field."""
    try:
        doc = load_toml(path)
        sec = doc.table("board", required=True)
        values = dict(
            squares_x=sec.integer("squares_x", min=3, max=200),
            squares_y=sec.integer("squares_y", min=3, max=200),
            square_mm=sec.number("square_mm", positive=True),
            marker_mm=sec.number("marker_mm", positive=True),
            dictionary=sec.string("dictionary", choices=DICTIONARIES),
            thickness_mm=sec.number("thickness_mm", min=0.0),
            border_mm=sec.number("border_mm", 3.0, min=0.0),
            band_mm=sec.number("band_mm", min=0.0),
        )
        sec.finish()
        doc.finish()
    except ConfigError as exc:
        raise CalibrationError(str(exc)) from None
    try:
        return Board(**values)
    except ValueError as exc:
        raise CalibrationError(f"{Path(path).name}: board: {exc}") from None


def board_toml(board: Board) -> str:
    """The board file's text (what :func:`load_board` reads back)."""
    return (
        "# ChArUco calibration plate: two fields of squares_x x squares_y squares (the\n"
        "# back field's marker ids follow the front's) with a blank band between them,\n"
        "# where the laser stripes are read; the printed marker size, the ArUco\n"
        "# dictionary, the plate's thickness (its top above the skin when it lies on\n"
        "# it) and its plain border. Lengths in mm, as measured on the printed plate.\n"
        "[board]\n"
        f"squares_x = {board.squares_x}\n"
        f"squares_y = {board.squares_y}\n"
        f"square_mm = {board.square_mm!r}\n"
        f"marker_mm = {board.marker_mm!r}\n"
        f'dictionary = "{board.dictionary}"\n'
        f"thickness_mm = {board.thickness_mm!r}\n"
        f"border_mm = {board.border_mm!r}\n"
        f"band_mm = {board.band_mm!r}\n"
    )
