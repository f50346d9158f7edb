"""Calibration of the sensor head from images of a ChArUco board.

Three steps, each a pure function of a calibration set (images, board, odometry):

- :mod:`~seamtrack.calibration.camera` — intrinsics and distortion from board views;
- :mod:`~seamtrack.calibration.lasers` — each laser sheet from board views with the laser on;
- :mod:`~seamtrack.calibration.mount` — the camera's pose on the base from turns in place
  and straight drives over a board lying on the skin.

:mod:`~seamtrack.calibration.pipeline` runs the three and their uncertainty;
:mod:`~seamtrack.calibration.head_file` writes the result as a ``--sensor`` head file.
This package never imports ``seamtrack.sim``: a real robot's set and a simulated
one go through the same code.
"""

from seamtrack.calibration.board import Board, load_board
from seamtrack.calibration.errors import CalibrationError

__all__ = ["Board", "load_board", "CalibrationError"]
