"""The camera's pose on the base from the robot's own moves over a plate lying on the skin.

Planar motion leaves classic hand-eye calibration underdetermined (nothing
moves the base out of the skin's plane), so the mount is found from what a
Mecanum base can do:

- **the plate's plane** (every view): the plate lies on the skin, so its
  normal is the base's z axis seen from the camera (the camera's roll and
  pitch), and the camera's distance to its face plus its thickness is the
  camera's height;
- **driving straight** forward and back: a plate point moves through the
  camera frame along the direction the base really drives — the base's x
  axis *as tracking uses it*, which includes the rollers' sideways creep (the
  camera's yaw is measured against it). What is left of the creep (the path's
  scatter about a straight line, the heading change) is reported;
- **turning in place**: every plate point turns about the vertical through
  O, so a point's positions, in base-aligned camera coordinates, against the
  plate's in-plane rotation give the camera's x, y from O (a linear fit).
  Slip makes the turn's centre wander: it steps when the turn reverses (one
  centre per sweep is fitted, the steps reported) and wanders a little from
  move to move (the fit's loss is robust, soft L1; its residual is that
  wander).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from seamtrack.calibration.errors import CalibrationError
from seamtrack.geometry import Pose2, Rigid3
from seamtrack.sensor.head_file import mount_angles
from seamtrack.sensor.model import Camera

__all__ = ["MountView", "MountFit", "fit_mount", "MIN_TURN_VIEWS", "MIN_DRIVE_VIEWS"]

MIN_TURN_VIEWS = 4
MIN_DRIVE_VIEWS = 3
#: The turns must span at least this much (deg) for the lever arm to be pinned down.
MIN_TURN_SPAN_DEG = 4.0
#: The drive must span at least this far (mm) for its direction.
MIN_DRIVE_SPAN_MM = 5.0


@dataclass(frozen=True)
class MountView:
    """One turn or drive view: the plate's pose in the camera frame and the base's odometry."""

    name: str
    kind: str
    T_cam_plate: Rigid3
    odometry: Pose2 | None = None


@dataclass(frozen=True)
class MountFit:
    """The camera's pose on the base and the fit's residuals.

    ``T_base_cam`` puts the base's x axis along the measured driving direction.
    """

    T_base_cam: Rigid3
    height_rms_mm: float
    tilt_rms_deg: float
    turn_rms_mm: float
    turn_max_mm: float
    turn_cov_xy: np.ndarray
    turn_sweep_shifts_mm: np.ndarray  # the turn centre's step at each reversal (sweep 1.. against sweep 0)
    turn_creep_mm_per_rad: np.ndarray  # the turn centre's creep per radian turned (base frame x, y)
    creep_rms_mm: float
    creep_max_mm: float
    drive_heading_change_deg: float
    drive_legs_deg: tuple[float, ...]
    drive_scale: float
    turn_scale: float
    turn_span_deg: float
    drive_span_mm: float

    @property
    def angles_deg(self) -> tuple[float, float, float]:
        return tuple(math.degrees(a) for a in mount_angles(self.T_base_cam.R))


def _axis_point(T: Rigid3) -> np.ndarray:
    """The plate-frame point of the plate's face on the optical axis."""
    n, t = T.R[:, 2], T.t
    s = (n @ t) / n[2]
    return T.R.T @ (np.array([0.0, 0.0, s]) - t)


def _robust_line(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Direction (unit), a point and the perpendicular residuals of a line through 3-D points."""
    c = np.median(points, axis=0)
    _, _, vt = np.linalg.svd(points - points.mean(axis=0), full_matrices=False)
    d0 = vt[0]
    e1 = vt[1]
    e2 = vt[2]

    def resid(x):
        d = d0 + x[0] * e1 + x[1] * e2
        d = d / np.linalg.norm(d)
        p0 = c + x[2] * e1 + x[3] * e2
        r = points - p0
        perp = r - np.outer(r @ d, d)
        return perp.ravel()

    fit = optimize.least_squares(resid, np.zeros(4), loss="soft_l1", f_scale=0.02)
    d = d0 + fit.x[0] * e1 + fit.x[1] * e2
    d /= np.linalg.norm(d)
    p0 = c + fit.x[2] * e1 + fit.x[3] * e2
    r = points - p0
    perp = np.linalg.norm(r - np.outer(r @ d, d), axis=1)
    return d, p0, perp


def _in_plane(views: list[MountView], R_base_cam: np.ndarray) -> np.ndarray:
    """The plate's in-plane rotation in each view against the first (rad, base-aligned)."""
    phi = np.unwrap([math.atan2(*(R_base_cam @ v.T_cam_plate.R[:, 0])[[1, 0]]) for v in views])
    return phi - phi[0]


def _sweeps(dphi: np.ndarray) -> np.ndarray:
    """Sweep index of each view: a new sweep starts where the turn reverses (view k belongs to
    the sweep of the move that led to it; the first view to the first sweep)."""
    steps = np.sign(np.diff(dphi))
    seg = np.zeros(len(dphi), int)
    for k in range(1, len(dphi)):
        seg[k] = seg[k - 1] + (1 if k >= 2 and steps[k - 1] != 0 and steps[k - 1] != steps[k - 2] else 0)
    return seg


def _fit_turns(turns: list[MountView], q: np.ndarray, R_base_cam: np.ndarray) -> dict:
    """The camera's x, y from O: a plate point's base-aligned positions P_k against the
    plate's rotation dphi_k, ``P_k = Rz(dphi_k) (B0 - T_s) - c`` — linear in the point's
    first position B0, the camera's position c, a creep of the centre proportional to the
    rotation done so far (T = v * sum |dphi|: the rollers scrub sideways whichever way the
    base turns) and one step T_s of the centre per sweep (a Mecanum base's centre of rotation
    steps when the turn reverses: backlash, roller play). Left out, a creep or step that
    follows the turn's progress would bias c by creep / span; the there-and-back sweeps keep
    them apart from c. Fitted with a robust soft-L1 loss for what wander is left."""
    P = np.array([(R_base_cam @ v.T_cam_plate.apply(q))[:2] for v in turns])
    dphi = _in_plane(turns, R_base_cam)
    span_deg = float(np.degrees(np.ptp(dphi)))
    if span_deg < MIN_TURN_SPAN_DEG:
        raise CalibrationError(f"the turns in place span only {span_deg:.1f} deg (need {MIN_TURN_SPAN_DEG} deg)")
    seg = _sweeps(dphi)
    n, n_seg = len(P), int(seg.max()) + 1
    # each sweep must itself turn, or its shift and c cannot be told apart
    for k in range(1, n_seg):
        if np.ptp(dphi[seg == k]) < math.radians(MIN_TURN_SPAN_DEG) / 2 and np.sum(seg == k) > 0:
            seg[seg == k] = k - 1
    _, seg = np.unique(seg, return_inverse=True)
    n_seg = int(seg.max()) + 1
    c, s = np.cos(dphi), np.sin(dphi)
    # the centre's creep while turning, proportional to the rotation done so far (whatever its sign)
    turned = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(dphi)))])
    A = np.zeros((2 * n, 6 + 2 * (n_seg - 1)))
    A[:n, 0], A[:n, 1], A[:n, 2] = c, -s, -1.0
    A[n:, 0], A[n:, 1], A[n:, 3] = s, c, -1.0
    A[:n, 4], A[:n, 5] = -c * turned, s * turned
    A[n:, 4], A[n:, 5] = -s * turned, -c * turned
    for k in range(n):
        if seg[k] > 0:
            j = 6 + 2 * (seg[k] - 1)
            A[k, j], A[k, j + 1] = -c[k], s[k]
            A[n + k, j], A[n + k, j + 1] = -s[k], -c[k]
    b = np.concatenate([P[:, 0], P[:, 1]])
    x0, *_ = np.linalg.lstsq(A, b, rcond=None)
    scale = max(1.4826 * float(np.median(np.abs(A @ x0 - b))), 1e-3)
    fit = optimize.least_squares(lambda x: A @ x - b, x0, loss="soft_l1", f_scale=2.0 * scale)
    r = A @ fit.x - b
    wander = np.hypot(r[:n], r[n:])
    sigma2 = float(np.sum(np.minimum(r**2, (3 * scale) ** 2)) / max(2 * n - A.shape[1], 1))
    cov = np.linalg.pinv(A.T @ A) * sigma2
    shifts = fit.x[6:].reshape(-1, 2)
    return {"xy": fit.x[2:4], "wander": wander, "cov": cov[2:4, 2:4], "dphi": dphi, "span_deg": span_deg,
            "sweep_shifts_mm": shifts, "creep_mm_per_rad": fit.x[4:6]}


def fit_mount(views: list[MountView], *, thickness_mm: float) -> MountFit:
    """The mount from turn and drive views of a plate lying flat on the skin.

    Raises :class:`CalibrationError` when the moves do not pin the mount down.
    """
    turns = [v for v in views if v.kind == "turn"]
    drives = [v for v in views if v.kind == "drive"]
    if len(turns) < MIN_TURN_VIEWS:
        raise CalibrationError(f"too few turn-in-place images with the board: {len(turns)} (need {MIN_TURN_VIEWS})")
    if len(drives) < MIN_DRIVE_VIEWS:
        raise CalibrationError(f"too few straight-drive images with the board: {len(drives)} (need {MIN_DRIVE_VIEWS})")
    every = turns + drives
    # --- the skin's plane: base z in the camera frame, the camera's height
    ups = np.array([-v.T_cam_plate.R[:, 2] for v in every])
    z_c = ups.mean(axis=0)
    z_c /= np.linalg.norm(z_c)
    heights = np.array([-(u @ v.T_cam_plate.t) for u, v in zip(ups, every)])
    tilt_rms = float(np.degrees(np.sqrt(np.mean(np.arccos(np.clip(ups @ z_c, -1, 1)) ** 2))))
    height = float(np.mean(heights)) + thickness_mm

    # --- driving straight, first guess: the direction a plate point moves in (opposite to the base's x)
    q = _axis_point(drives[0].T_cam_plate)
    p = np.array([v.T_cam_plate.apply(q) for v in drives])
    p_flat = p - np.outer(p @ z_c, z_c)
    d, p0, perp = _robust_line(p_flat)
    along = (p_flat - p0) @ d
    span = float(along.max() - along.min())
    if span < MIN_DRIVE_SPAN_MM:
        raise CalibrationError(f"the straight drive moved the board only {span:.1f} mm (need {MIN_DRIVE_SPAN_MM} mm)")
    odo = np.array([v.odometry.x if v.odometry is not None else np.nan for v in drives])
    has_odo = bool(np.all(np.isfinite(odo)) and np.ptp(odo) > 0)
    slope = float(np.polyfit(odo, along, 1)[0]) if has_odo else (-1.0 if along[-1] < along[0] else 1.0)
    x_c = -d * math.copysign(1.0, slope)
    turn_q = _axis_point(turns[0].T_cam_plate)
    # The base turns a little while it drives (heading noise, drift): a plate point then also
    # swings about O. So: the turn's fit gives the camera's x, y from O; with it, each drive
    # view's displacement of O itself (in the first view's base frame) follows from the point's
    # position and the plate's rotation; its direction corrects the yaw; three rounds converge.
    for _ in range(4):
        x_c = x_c - (x_c @ z_c) * z_c
        x_c /= np.linalg.norm(x_c)
        R_base_cam = np.column_stack([x_c, np.cross(z_c, x_c), z_c]).T
        turn = _fit_turns(turns, turn_q, R_base_cam)
        cam_xy = turn["xy"]
        Bk = np.array([(R_base_cam @ v.T_cam_plate.apply(q))[:2] for v in drives]) + cam_xy
        dphi = _in_plane(drives, R_base_cam)
        cs, sn = np.cos(-dphi), np.sin(-dphi)
        rot = np.column_stack([cs * Bk[:, 0] - sn * Bk[:, 1], sn * Bk[:, 0] + cs * Bk[:, 1]])
        T = Bk[0] - rot  # O's displacement in the first drive view's base frame
        T3 = np.column_stack([T, np.zeros(len(T))])
        dd, t0, perp = _robust_line(T3)
        along = (T3 - t0) @ dd
        sgn = math.copysign(1.0, float(np.polyfit(odo, along, 1)[0])) if has_odo else (1.0 if along[-1] > along[0] else -1.0)
        beta = math.atan2(dd[1] * sgn, dd[0] * sgn)  # the drive's direction in the current base frame
        x_c = R_base_cam.T @ np.array([math.cos(beta), math.sin(beta), 0.0])
        if abs(beta) < 1e-9:
            break
    x_c = x_c - (x_c @ z_c) * z_c
    x_c /= np.linalg.norm(x_c)
    R_base_cam = np.column_stack([x_c, np.cross(z_c, x_c), z_c]).T
    turn = _fit_turns(turns, turn_q, R_base_cam)
    cam_xy = turn["xy"]
    drive_scale = abs(float(np.polyfit(odo, along, 1)[0])) if has_odo else math.nan
    heading_change = float(np.degrees(np.ptp(dphi)))
    legs = []
    steps = np.diff(along)
    sign = np.sign(steps)
    start = 0
    for i in range(1, len(steps) + 1):
        if i == len(steps) or sign[i] != sign[start]:
            seg = T3[start:i + 1]
            if len(seg) >= 3:
                ld, _, _ = _robust_line(seg)
                ld = ld if ld @ dd >= 0 else -ld
                legs.append(math.degrees(math.atan2(float(ld[1] * dd[0] - ld[0] * dd[1]), float(ld @ dd))))
            start = i
    span_deg = turn["span_deg"]
    wander = turn["wander"]
    cov = turn["cov"]
    dphi_t = turn["dphi"]
    odo_yaw = np.array([v.odometry.yaw if v.odometry is not None else np.nan for v in turns])
    turned = -dphi_t  # the robot turns opposite to the plate's image rotation
    turn_scale = (float(np.polyfit(np.unwrap(odo_yaw), turned, 1)[0])
                  if np.all(np.isfinite(odo_yaw)) and np.ptp(odo_yaw) > 0 else math.nan)
    T_base_cam = Rigid3(R_base_cam, np.array([cam_xy[0], cam_xy[1], height]))
    return MountFit(
        T_base_cam=T_base_cam, height_rms_mm=float(np.std(heights)), tilt_rms_deg=tilt_rms,
        turn_rms_mm=float(np.sqrt(np.mean(wander**2))), turn_max_mm=float(wander.max()), turn_cov_xy=cov, turn_sweep_shifts_mm=turn["sweep_shifts_mm"],
        turn_creep_mm_per_rad=turn["creep_mm_per_rad"],
        creep_rms_mm=float(np.sqrt(np.mean(perp**2))), creep_max_mm=float(perp.max()),
        drive_heading_change_deg=heading_change, drive_legs_deg=tuple(legs), drive_scale=drive_scale,
        turn_scale=turn_scale, turn_span_deg=span_deg, drive_span_mm=span)
