"""A calibration set on disk: its manifest (``set.toml``), the board file and the images.

Layout of a set folder::

    DIR/set.toml       the manifest (below)
    DIR/board.toml     the plate (seamtrack.calibration.board)
    DIR/images/*.png   the frames, raw pixel values (16-bit PNG for deep cameras)

``set.toml``::

    format = "seamtrack-calibration-set/1"
    board = "board.toml"
    [[image]]
    file = "images/camera_00.png"
    kind = "camera"        # camera | laser | turn | drive
    laser = false          # were the laser sheets on
    note = "flat on the skin"
    [[image]]
    file = "images/turn_03.png"
    kind = "turn"
    laser = false
    odometry = [0.0, 0.0, 6.0]   # x_mm, y_mm, yaw_deg in the odom frame when the image was taken

``camera`` images calibrate the intrinsics (any placement of the plate, laser
off); ``laser`` images the laser sheets (the blank band under the stripes,
several heights or tilts); ``turn`` and ``drive`` images the mount (the plate
lying flat on the skin, the robot turning in place, then driving straight
forward and back). The camera and laser images together serve the intrinsics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from seamtrack.calibration.board import Board, load_board
from seamtrack.calibration.errors import CalibrationError
from seamtrack.configfile import ConfigError, load_toml
from seamtrack.geometry import Pose2

__all__ = ["SetImage", "CalibrationSet", "load_set", "manifest_toml", "KINDS", "FORMAT"]

FORMAT = "seamtrack-calibration-set/1"
KINDS = ("camera", "laser", "turn", "drive")


@dataclass(frozen=True)
class SetImage:
    """One frame of a set and what was done when it was taken."""

    file: str
    kind: str
    laser: bool = False
    odometry: Pose2 | None = None
    note: str = ""

    @property
    def name(self) -> str:
        return Path(self.file).stem


@dataclass(frozen=True)
class CalibrationSet:
    """A set's manifest, board and folder (images are read when asked for)."""

    folder: Path
    board: Board
    images: tuple[SetImage, ...]

    def of_kind(self, kind: str) -> tuple[SetImage, ...]:
        return tuple(im for im in self.images if im.kind == kind)

    def read(self, image: SetImage, *, size: tuple[int, int] | None = None) -> np.ndarray:
        """The raw frame; ``size`` (width, height) is checked. Raises :class:`CalibrationError`."""
        path = self.folder / image.file
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise CalibrationError(f"{path}: not a readable image")
        if img.ndim == 3:
            img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
        if size is not None and (img.shape[1], img.shape[0]) != tuple(size):
            raise CalibrationError(f"{path}: image is {img.shape[1]}x{img.shape[0]}, the head's camera is "
                                   f"{size[0]}x{size[1]}")
        return img


def load_set(folder: str | Path) -> CalibrationSet:
    """Read a set folder's manifest and board file; raises :class:`CalibrationError` with the cause."""
    root = Path(folder)
    if not root.is_dir():
        raise CalibrationError(f"cannot read the set {root}: no such folder")
    manifest = root / "set.toml"
    if not manifest.is_file():
        raise CalibrationError(f"cannot read the set {root}: no set.toml in it")
    try:
        doc = load_toml(manifest)
        fmt = doc.string("format")
        if fmt != FORMAT:
            raise doc.error("format", f"expected {FORMAT!r}, got {fmt!r}")
        board_file = doc.string("board", "board.toml")
        images = []
        for sec in doc.tables("image", required=True):
            odo = None
            if sec.has("odometry"):
                x, y, yaw_deg = sec.numbers("odometry", length=3)
                odo = Pose2(x, y, math.radians(yaw_deg))
            images.append(SetImage(file=sec.string("file"), kind=sec.string("kind", choices=KINDS),
                                   laser=sec.boolean("laser", False), odometry=odo, note=sec.string("note", "")))
            sec.finish()
        doc.finish()
    except ConfigError as exc:
        raise CalibrationError(str(exc)) from None
    if not images:
        raise CalibrationError(f"{manifest}: lists no images")
    missing = [im.file for im in images if not (root / im.file).is_file()]
    if missing:
        raise CalibrationError(f"{root}: {len(missing)} listed image(s) missing, first {missing[0]}")
    board_path = root / board_file
    if not board_path.is_file():
        raise CalibrationError(f"{root}: no board file {board_file}")
    return CalibrationSet(root, load_board(board_path), tuple(images))


def manifest_toml(images: list[SetImage], *, board_file: str = "board.toml", comment: str = "") -> str:
    """The text of ``set.toml`` for ``images``."""
    out = [f"# {line}" for line in comment.splitlines()]
    out += [f'format = "{FORMAT}"', f'board = "{board_file}"']
    for im in images:
        out += ["", "[[image]]", f'file = "{im.file}"', f'kind = "{im.kind}"', f"laser = {str(im.laser).lower()}"]
        if im.odometry is not None:
            o = im.odometry
            out.append(f"odometry = [{o.x!r}, {o.y!r}, {math.degrees(o.yaw)!r}]")
        if im.note:
            out.append(f'note = "{im.note}"')
    return "\n".join(out) + "\n"
