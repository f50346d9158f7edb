"""Finding the board in an image: ArUco markers, then the ChArUco corners of both fields."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from seamtrack.calibration.board import Board

__all__ = ["BoardDetection", "detect_board", "MIN_CORNERS"]

#: Fewest corners for a view to count (two rows of a strip view have ~60).
MIN_CORNERS = 12


@dataclass(frozen=True)
class BoardDetection:
    """The board's corners found in one image; falsy (with ``reason``) when unusable.

    Attributes
    ----------
    ids : ndarray, shape (N,), int
        Corner ids (:meth:`Board.corner_points` order).
    image_points : ndarray, shape (N, 2), px
    object_points : ndarray, shape (N, 3), mm, plate frame
    n_markers : int
        Markers of this board found.
    foreign_markers : int
        Markers of the dictionary whose ids are not on this board (a board file
        that does not match the printed board).
    reason : str
    """

    ids: np.ndarray
    image_points: np.ndarray
    object_points: np.ndarray
    n_markers: int
    foreign_markers: int
    reason: str = ""

    def __bool__(self) -> bool:
        return not self.reason

    @property
    def n(self) -> int:
        return len(self.ids)


def _to_gray8(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    if img.dtype != np.uint8:
        # stretch to the frame's own range (10- or 12-bit frames in 16-bit files)
        lo, hi = np.percentile(img, (0.5, 99.5))
        img = np.clip((img.astype(np.float32) - lo) * (255.0 / max(hi - lo, 1.0)), 0, 255).astype(np.uint8)
    return img


def detect_board(image: np.ndarray, board: Board) -> BoardDetection:
    """The ChArUco corners of ``board`` in ``image`` (any bit depth, mono or colour)."""
    gray = _to_gray8(image)
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_NONE  # the ChArUco corners are refined instead
    markers, ids, _ = cv2.aruco.ArucoDetector(board.aruco_dictionary, params).detectMarkers(gray)
    empty = BoardDetection(np.zeros(0, int), np.zeros((0, 2)), np.zeros((0, 3)), 0, 0)
    if ids is None or len(ids) == 0:
        return BoardDetection(empty.ids, empty.image_points, empty.object_points, 0, 0, "no board markers found")
    ids = ids.reshape(-1)
    own = ids < board.n_markers
    n_own, n_foreign = int(own.sum()), int((~own).sum())
    all_points = board.corner_points()
    got_ids, got_px = [], []
    cparams = cv2.aruco.CharucoParameters()
    cparams.minMarkers = 2
    for k, field in enumerate(board.fields):
        det = cv2.aruco.CharucoDetector(field, cparams, params)
        cc, ci, _, _ = det.detectBoard(gray, markerCorners=markers, markerIds=ids.reshape(-1, 1))
        if ci is None or len(ci) == 0:
            continue
        got_ids.append(ci.reshape(-1) + k * board.corners_per_field)
        got_px.append(cc.reshape(-1, 2).astype(float))
    if not got_ids:
        reason = (
            "markers of another board found (ids not on this board file)"
            if n_foreign > n_own
            else "markers found but no ChArUco corners between them"
        )
        return BoardDetection(empty.ids, empty.image_points, empty.object_points, n_own, n_foreign, reason)
    cid = np.concatenate(got_ids).astype(np.intp)  # corner ids: integers
    px = np.vstack(got_px)
    reason = ""
    if n_foreign > n_own:
        reason = f"{n_foreign} markers are not on this board file (ids up to {int(ids.max())})"
    elif len(cid) < MIN_CORNERS:
        reason = f"only {len(cid)} board corners found (need {MIN_CORNERS})"
    else:
        obj = all_points[cid, :2]
        spread = np.linalg.svd(obj - obj.mean(axis=0), compute_uv=False)[1] / np.sqrt(len(obj))
        if spread < 0.25 * board.square_mm:
            reason = (
                f"the {len(cid)} corners found lie almost on one line (spread {spread:.1f} mm across it): "
                "the board's pose is not pinned down"
            )
    return BoardDetection(cid, px, all_points[cid], n_own, n_foreign, reason)
