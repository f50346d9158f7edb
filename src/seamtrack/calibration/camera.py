"""Camera intrinsics and distortion from ChArUco views (``cv2.calibrateCameraExtended``).

The model is the head file's: a pinhole with Brown–Conrady distortion (k1, k2,
p1, p2, k3), started from the drawing's values. Views whose board cannot be
used are rejected with the reason; a view whose reprojection error stands far
above the others' (a blurred or mis-detected frame) is rejected after a first
fit and the fit repeated. Warnings say when the corners do not cover the
image or the board never tilts enough to separate the focal length from the
distance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np

from seamtrack.calibration.detect import BoardDetection
from seamtrack.calibration.errors import CalibrationError
from seamtrack.geometry import Rigid3
from seamtrack.sensor.model import Camera

__all__ = ["ViewFit", "CameraCalibration", "calibrate_camera", "board_pose", "MIN_VIEWS", "PARAM_NAMES"]

MIN_VIEWS = 6
#: Coverage grid (columns x rows of the image) and the fraction of cells that must hold a corner.
COVERAGE_GRID = (16, 4)
MIN_COVERAGE = 0.75
#: Below this largest tilt of the board against the optical axis the focal length is weakly pinned.
MIN_TILT_DEG = 10.0
#: A view is an outlier when its RMS reprojection error exceeds this many times the median view's.
OUTLIER_FACTOR = 3.0
PARAM_NAMES = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3")
_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)


@dataclass(frozen=True)
class ViewFit:
    """One view in the intrinsic fit: its board pose (T_cam_plate) and reprojection error."""

    name: str
    n_corners: int
    rms_px: float
    T_cam_plate: Rigid3
    tilt_deg: float


@dataclass(frozen=True)
class CameraCalibration:
    """The calibrated camera and what the fit says about itself.

    ``std`` holds one standard deviation of each of :data:`PARAM_NAMES` (OpenCV's,
    from the residuals and the fit's Jacobian).
    """

    camera: Camera
    std: dict
    rms_px: float
    views: tuple[ViewFit, ...]
    rejected: tuple[tuple[str, str], ...]
    warnings: tuple[str, ...]
    coverage: float
    max_tilt_deg: float

    def params(self) -> dict:
        c = self.camera
        return dict(zip(PARAM_NAMES, (c.fx, c.fy, c.cx, c.cy, *c.dist)))


def _pose(rvec, tvec) -> Rigid3:
    R, _ = cv2.Rodrigues(np.asarray(rvec, dtype=float))
    return Rigid3(R, np.asarray(tvec, dtype=float).reshape(3))


def _tilt_deg(T: Rigid3) -> float:
    """Angle between the plate's normal and the optical axis."""
    return math.degrees(math.acos(min(1.0, abs(float(T.R[2, 2])))))


def board_pose(det: BoardDetection, camera: Camera) -> tuple[Rigid3, float]:
    """T_cam_plate of one view by ``solvePnP`` with the calibrated camera, and its RMS error (px)."""
    obj = det.object_points.astype(np.float64)
    img = det.image_points.astype(np.float64)
    ok, rvec, tvec = cv2.solvePnP(obj, img, camera.K, np.array(camera.dist), flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        ok, rvec, tvec = cv2.solvePnP(obj, img, camera.K, np.array(camera.dist), flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        raise CalibrationError("solvePnP found no board pose")
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, camera.K, np.array(camera.dist), rvec, tvec)
    proj, _ = cv2.projectPoints(obj, rvec, tvec, camera.K, np.array(camera.dist))
    rms = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - img) ** 2, axis=1))))
    return _pose(rvec, tvec), rms


def _coverage(points: list[np.ndarray], camera: Camera) -> float:
    gx, gy = COVERAGE_GRID
    hit = np.zeros((gy, gx), bool)
    for p in points:
        i = np.clip((p[:, 0] / camera.width * gx).astype(int), 0, gx - 1)
        j = np.clip((p[:, 1] / camera.height * gy).astype(int), 0, gy - 1)
        hit[j, i] = True
    return float(hit.mean())


def _fit(dets, nominal: Camera):
    obj = [d.object_points.astype(np.float32) for _, d in dets]
    img = [d.image_points.astype(np.float32).reshape(-1, 1, 2) for _, d in dets]
    K0 = nominal.K.copy()
    d0 = np.array(nominal.dist, dtype=np.float64).reshape(1, 5)
    flags = cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_FIX_K3
    return cv2.calibrateCameraExtended(obj, img, (nominal.width, nominal.height), K0, d0, flags=flags,
                                       criteria=_CRITERIA)


def calibrate_camera(detections: list[tuple[str, BoardDetection]], nominal: Camera, *,
                     min_views: int = MIN_VIEWS) -> CameraCalibration:
    """Intrinsics from the views' detections (name, detection), starting from ``nominal``.

    Raises :class:`CalibrationError` when fewer than ``min_views`` views are usable.
    """
    rejected = [(name, d.reason) for name, d in detections if not d]
    usable = [(name, d) for name, d in detections if d]
    if len(usable) < min_views:
        raise CalibrationError(f"too few usable board images: {len(usable)} of {len(detections)} "
                               f"(need {min_views})" + (f"; e.g. {rejected[0][0]}: {rejected[0][1]}" if rejected else ""))
    # the worst view out, one at a time, while it stands far above the others (a bad view
    # distorts the first fit, so rejecting every view over the limit at once would take good ones)
    for _ in range(max(len(usable) - min_views, 0) + 1):
        rms, K, dist, rvecs, tvecs, std_intr, _, per_view = _fit(usable, nominal)
        per_view = np.asarray(per_view, dtype=float).reshape(-1)
        worst = int(np.argmax(per_view))
        others = np.delete(per_view, worst)
        limit = max(OUTLIER_FACTOR * float(np.median(others)), 0.3)
        if per_view[worst] <= limit or len(usable) <= min_views:
            break
        rejected.append((usable[worst][0], f"reprojection error {per_view[worst]:.2f} px, over {limit:.2f} px "
                                           f"(the other views' median x {OUTLIER_FACTOR:g})"))
        usable = usable[:worst] + usable[worst + 1:]
    dist = np.asarray(dist, dtype=float).reshape(-1)[:5]
    camera = replace(nominal, fx=float(K[0, 0]), fy=float(K[1, 1]), cx=float(K[0, 2]), cy=float(K[1, 2]),
                     dist=tuple(float(v) for v in dist))
    std = np.asarray(std_intr, dtype=float).reshape(-1)
    std_map = dict(zip(PARAM_NAMES, (float(s) for s in std[:9])))
    views = tuple(ViewFit(name, d.n, float(e), _pose(r, t), _tilt_deg(_pose(r, t)))
                  for (name, d), e, r, t in zip(usable, per_view, rvecs, tvecs))
    coverage = _coverage([d.image_points for _, d in usable], camera)
    max_tilt = max(v.tilt_deg for v in views)
    warnings = []
    if coverage < MIN_COVERAGE:
        warnings.append(f"the board's corners cover only {coverage:.0%} of the image (grid {COVERAGE_GRID[0]}x"
                        f"{COVERAGE_GRID[1]}): the distortion towards the uncovered parts is extrapolated")
    if max_tilt < MIN_TILT_DEG:
        warnings.append(f"the board never tilts more than {max_tilt:.1f} deg against the optical axis: the focal "
                        f"length and the distance are weakly separated (add views on a 10-20 deg wedge)")
    return CameraCalibration(camera, std_map, float(rms), views, tuple(rejected), tuple(warnings), coverage, max_tilt)
