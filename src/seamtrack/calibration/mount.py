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
  camera's yaw is measured against it). The heading random-walks a little
  while the base drives; that turns the body, not the rollers' direction
  relative to it, so each move's displacement is turned back by the heading
  the plate shows half way through it, and the direction is that of the
  body-frame path. Each move also slips sideways at random and the slips add
  up: the path's line is fitted with that random walk as its error model
  (:mod:`.random_walk`), which gives the direction's scatter with it. What is
  left of the creep (the path's scatter about a straight line) is reported;
- **turning in place**: every plate point turns about the vertical through
  O, so a point's positions, in base-aligned camera coordinates, against the
  plate's in-plane rotation give the camera's x, y from O (a linear fit).
  Slip makes the turn's centre wander: it steps when the turn reverses (one
  centre per sweep is fitted, the steps reported), creeps with the rotation
  done, and wanders at random from move to move — a random walk along and
  across the body, which every later view shares. The fit is a GLS with that
  walk as its error model (after a robust soft-L1 pass that sets misread
  poses aside), and it states the walk's share of the camera's x, y
  uncertainty, which a jackknife over views cannot see.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from seamtrack.calibration.errors import CalibrationError
from seamtrack.calibration.random_walk import RandomWalkFit, fit_random_walk, planar_walk_shapes, walk_shape
from seamtrack.geometry import Pose2, Rigid3
from seamtrack.sensor.head_file import mount_angles

__all__ = ["MountView", "MountFit", "fit_mount", "MIN_TURN_VIEWS", "MIN_DRIVE_VIEWS"]

MIN_TURN_VIEWS = 4
MIN_DRIVE_VIEWS = 3
#: The turns must span at least this much (deg) for the lever arm to be pinned down.
MIN_TURN_SPAN_DEG = 4.0
#: The drive must span at least this far (mm) for its direction.
MIN_DRIVE_SPAN_MM = 5.0
#: A turn view further off the robust fit than this many robust scales is a misread board pose.
OUTLIER_SCALES = 5.0
#: ... where the scale is at least this (mm): a board pose's own noise is a few um.
WANDER_FLOOR_MM = 0.005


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
    turn_cov_xy: np.ndarray  # the camera's x, y from O: the turn fit's covariance (mm^2), walk and views
    turn_walk_cov_xy: np.ndarray  # ... the part of it the centre's random walk makes
    turn_walk_mm_per_sqrt_rad: tuple[float, float]  # the centre's walk along the body's x, y: 1 sigma after 1 rad
    turn_sweep_shifts_mm: np.ndarray  # the turn centre's step at each reversal (sweep 1.. against sweep 0)
    turn_creep_mm_per_rad: np.ndarray  # the turn centre's creep per radian turned (base frame x, y)
    creep_rms_mm: float
    creep_max_mm: float
    drive_heading_change_deg: float
    drive_direction_var: float  # the driving direction's variance from the drive fit (rad^2)
    drive_direction_walk_var: float  # ... the part of it the sideways slip's random walk makes
    drive_walk_mm_per_sqrt_mm: float  # the sideways slip's walk: one sigma after driving 1 mm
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
    # The slip of each move adds to the centre's position and stays (a random walk over the
    # rotation done): refit by GLS with that error model (random_walk), on the views the
    # robust fit does not call outliers (a misread board pose).
    keep = np.hypot(r[:n], r[n:]) <= OUTLIER_SCALES * max(scale, WANDER_FLOOR_MM)
    rows = np.concatenate([keep, keep])
    cols = np.flatnonzero(np.any(A[rows] != 0, axis=0))  # a sweep left without views drops its step
    rw = fit_random_walk(A[rows][:, cols], b[rows], planar_walk_shapes(turned[keep], dphi[keep]))
    x = np.zeros(A.shape[1])
    x[cols] = rw.x
    i_xy = [int(np.flatnonzero(cols == 2)[0]), int(np.flatnonzero(cols == 3)[0])]
    r = A @ x - b
    wander = np.hypot(r[:n], r[n:])
    shifts = x[6:].reshape(-1, 2)
    return {
        "xy": x[2:4],
        "wander": wander,
        "cov": rw.cov[np.ix_(i_xy, i_xy)],
        "cov_walk": rw.cov_walk[np.ix_(i_xy, i_xy)],
        "walk_mm_per_sqrt_rad": tuple(math.sqrt(q) for q in rw.q),
        "dphi": dphi,
        "span_deg": span_deg,
        "sweep_shifts_mm": shifts,
        "creep_mm_per_rad": x[4:6],
    }


def _body_path(T: np.ndarray, dphi: np.ndarray) -> np.ndarray:
    """O's path with each move's displacement taken in the body's frame at that move (n, 2).

    ``T`` (n, 2) is O's position in the first view's base frame, ``dphi`` (n,) the plate's
    in-plane rotation against the first view (the body's heading is -dphi). The heading's
    own random walk turns the body while it drives (a fraction of a degree over a drive);
    the rollers drive in a fixed direction relative to the body, so each move is turned
    back by the heading half way through it (both ends are seen): the path is then what the
    robot would have driven without that walk, and its direction the driving direction.
    """
    h = 0.5 * (dphi[1:] + dphi[:-1])
    d = np.diff(T, axis=0)
    c, s = np.cos(h), np.sin(h)
    steps = np.column_stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1]])
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


def _drive_direction(path: np.ndarray) -> tuple[float, RandomWalkFit, np.ndarray]:
    """The direction (rad, against the current base x) of the body-frame drive ``path`` (n, 2).

    Each move's sideways slip is random and independent of the others', so the path strays
    from its line as a random walk over the distance driven; the board poses add their own
    noise to each view. The line ``y = a + tan(beta) x`` is fitted by GLS with those two
    components (:func:`fit_random_walk`). Returns beta, the fit, and the along-track positions.
    """
    along = path[:, 0]
    t = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(along)))])
    A = np.column_stack([np.ones(len(path)), along])
    rw = fit_random_walk(A, path[:, 1], [walk_shape(t)])
    return math.atan(float(rw.x[1])), rw, along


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
    heights = np.array([-(u @ v.T_cam_plate.t) for u, v in zip(ups, every, strict=False)])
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
    # position and the plate's rotation; each move turned back by the heading seen (the body
    # path, _body_path), its direction corrects the yaw; a few rounds converge.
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
        path = _body_path(Bk[0] - rot, dphi)  # Bk[0] - rot: O's displacement in the first view's frame
        beta, drive_fit, along = _drive_direction(path)
        x_c = R_base_cam.T @ np.array([math.cos(beta), math.sin(beta), 0.0])
        if abs(beta) < 1e-9:
            break
    x_c = x_c - (x_c @ z_c) * z_c
    x_c /= np.linalg.norm(x_c)
    R_base_cam = np.column_stack([x_c, np.cross(z_c, x_c), z_c]).T
    turn = _fit_turns(turns, turn_q, R_base_cam)
    cam_xy = turn["xy"]
    # the drive fit's slope variance is (nearly) the direction's, in rad^2 (beta ~ 0 by now)
    drive_var = float(drive_fit.cov[1, 1])
    drive_var_walk = float(drive_fit.cov_walk[1, 1])
    perp = np.abs(drive_fit.resid)
    drive_scale = abs(float(np.polyfit(odo, along, 1)[0])) if has_odo else math.nan
    heading_change = float(np.degrees(np.ptp(dphi)))
    legs = []
    steps = np.diff(along)
    sign = np.sign(steps)
    start = 0
    for i in range(1, len(steps) + 1):
        if i == len(steps) or sign[i] != sign[start]:
            seg = path[start : i + 1]
            if len(seg) >= 3:
                c_leg = np.polyfit(seg[:, 0], seg[:, 1], 1)[0]
                legs.append(math.degrees(math.atan(float(c_leg)) - beta))
            start = i
    span_deg = turn["span_deg"]
    wander = turn["wander"]
    cov = turn["cov"]
    dphi_t = turn["dphi"]
    odo_yaw = np.array([v.odometry.yaw if v.odometry is not None else np.nan for v in turns])
    turned = -dphi_t  # the robot turns opposite to the plate's image rotation
    turn_scale = (
        float(np.polyfit(np.unwrap(odo_yaw), turned, 1)[0])
        if np.all(np.isfinite(odo_yaw)) and np.ptp(odo_yaw) > 0
        else math.nan
    )
    T_base_cam = Rigid3(R_base_cam, np.array([cam_xy[0], cam_xy[1], height]))
    return MountFit(
        T_base_cam=T_base_cam,
        height_rms_mm=float(np.std(heights)),
        tilt_rms_deg=tilt_rms,
        turn_rms_mm=float(np.sqrt(np.mean(wander**2))),
        turn_max_mm=float(wander.max()),
        turn_cov_xy=cov,
        turn_walk_cov_xy=turn["cov_walk"],
        turn_walk_mm_per_sqrt_rad=turn["walk_mm_per_sqrt_rad"],
        turn_sweep_shifts_mm=turn["sweep_shifts_mm"],
        turn_creep_mm_per_rad=turn["creep_mm_per_rad"],
        creep_rms_mm=float(np.sqrt(np.mean(perp**2))),
        creep_max_mm=float(perp.max()),
        drive_heading_change_deg=heading_change,
        drive_direction_var=drive_var,
        drive_direction_walk_var=drive_var_walk,
        drive_walk_mm_per_sqrt_mm=math.sqrt(drive_fit.q[0]),
        drive_legs_deg=tuple(legs),
        drive_scale=drive_scale,
        turn_scale=turn_scale,
        turn_span_deg=span_deg,
        drive_span_mm=span,
    )
