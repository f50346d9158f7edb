"""The whole calibration: camera, lasers, mount, and the uncertainty of the head they make.

:func:`measure_set` reads and detects once (the slow part: images, markers,
stripe centres); :func:`solve` turns those measurements into a head;
:func:`calibrate` does both and then finds the head's uncertainty by
leaving groups of the set's views out in turn (a jackknife of the whole
chain: the intrinsics' errors reach the laser planes and the mount through
the board poses, as they do in reality, which no per-step covariance shows).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from seamtrack.calibration.camera import CameraCalibration, board_pose, calibrate_camera
from seamtrack.calibration.dataset import CalibrationSet
from seamtrack.calibration.detect import detect_board
from seamtrack.calibration.errors import CalibrationError
from seamtrack.calibration.lasers import (
    MIN_LASER_VIEWS,
    LaserFit,
    StripeView,
    band_mask,
    find_stripes,
    fit_laser_plane,
    stripe_points_3d,
)
from seamtrack.calibration.mount import MountFit, MountView, fit_mount
from seamtrack.geometry import Rigid3, rotation_xyz
from seamtrack.sensor.head_file import laser_from_plane, mount_angles
from seamtrack.sensor.model import SensorHead
from seamtrack.sensor.uncertainty import HeadUncertainty

__all__ = [
    "SetMeasurements",
    "Calibration",
    "measure_set",
    "solve",
    "solve_camera",
    "solve_lasers",
    "solve_mount",
    "calibrate",
    "walk_covariance",
    "head_parameters",
    "ASSIGNMENT_TOLERANCE_MM",
    "ASSIGNMENT_TOLERANCE_DEG",
]

#: A fitted sheet further than this from the drawing's is taken for a wrong stripe <-> laser assignment
#: (several times the build tolerances of the sheets and the mount).
ASSIGNMENT_TOLERANCE_MM = 3.0
ASSIGNMENT_TOLERANCE_DEG = 4.0
INTRINSIC_KINDS = ("camera", "laser")


@dataclass(frozen=True)
class SetMeasurements:
    """What the images give once: board corners per view, stripe pixels per laser view."""

    nominal: SensorHead
    board_thickness_mm: float
    band_rect_mm: tuple
    detections: dict  # name -> BoardDetection
    kinds: dict  # name -> kind
    odometry: dict  # name -> Pose2 | None
    stripes: dict  # name -> StripeView (laser views)
    images: dict = field(default_factory=dict, repr=False)  # name -> the frame (laser views, for the report)

    def names(self, *kinds: str) -> list[str]:
        return [n for n, k in self.kinds.items() if k in kinds]


@dataclass(frozen=True)
class Calibration:
    """A calibrated head and everything the report shows about it."""

    head: SensorHead
    camera: CameraCalibration
    lasers: dict  # name -> LaserFit (camera frame)
    mount: MountFit
    stripe_views: dict  # name -> StripeView
    params: dict  # head_parameters(head)
    std: dict  # one sigma per parameter (jackknife), {} without it
    covariance: np.ndarray | None
    n_replicates: int  # jackknife replicates behind std (0: none)


def head_parameters(head: SensorHead) -> dict:
    """The head's calibrated parameters by head-file name (units of the file: mm, deg, px)."""
    cam = head.camera
    out = {"camera.fx": cam.fx, "camera.fy": cam.fy, "camera.cx": cam.cx, "camera.cy": cam.cy}
    out.update({f"camera.dist[{i}]": v for i, v in enumerate(cam.dist)})
    t = head.T_base_cam.t
    roll, pitch, yaw = mount_angles(head)
    out.update(
        {
            "mount.x_mm": t[0],
            "mount.y_mm": t[1],
            "mount.z_mm": t[2],
            "mount.roll_deg": math.degrees(roll),
            "mount.pitch_deg": math.degrees(pitch),
            "mount.yaw_deg": math.degrees(yaw),
        }
    )
    for las in head.lasers:
        out.update(
            {
                f"laser.{las.name}.x_mm": las.x_mm,
                f"laser.{las.name}.tilt_deg": math.degrees(las.tilt),
                f"laser.{las.name}.yaw_deg": math.degrees(las.yaw),
            }
        )
    return {k: float(v) for k, v in out.items()}


def measure_set(cset: CalibrationSet, nominal: SensorHead, *, progress=None) -> SetMeasurements:
    """Read every image (checking its size), find the board in each, and the stripes in the laser views.

    The stripes are found with a first camera calibration (they lie where the
    board's blank band is, which needs the board's pose).
    """
    size = (nominal.camera.width, nominal.camera.height)
    dets, kinds, odo, frames = {}, {}, {}, {}
    for im in cset.images:
        img = cset.read(im, size=size)
        dets[im.name] = detect_board(img, cset.board)
        kinds[im.name] = im.kind
        odo[im.name] = im.odometry
        if im.kind == "laser":
            frames[im.name] = img
        if progress is not None:
            progress(im.name)
    found = [n for n, d in dets.items() if d.n > 0 or d.n_markers > 0]
    if not found:
        raise CalibrationError(
            f"no board found in any of the {len(dets)} images of {cset.folder} "
            "(does board.toml match the printed board?)"
        )
    foreign = sum(d.foreign_markers for d in dets.values())
    own = sum(d.n_markers for d in dets.values())
    if foreign > own:
        raise CalibrationError(
            f"the images show markers that are not on the board file's board ({foreign} foreign "
            f"against {own} of its own): the board file does not match the images"
        )
    m = SetMeasurements(nominal, cset.board.thickness_mm, cset.board.band_rect_mm, dets, kinds, odo, {}, frames)
    cam = _camera(m, list(range(len(m.names(*INTRINSIC_KINDS)))))
    stripes = {}
    for name in m.names("laser"):
        det = dets[name]
        if not det:
            stripes[name] = StripeView(name, {}, det.reason)
            continue
        T, _ = board_pose(det, cam.camera)
        mask = band_mask(T, cam.camera, cset.board.band_rect_mm)
        stripes[name] = find_stripes(frames[name], mask, nominal, cam.camera, name)
    return replace(m, stripes=stripes)


def _camera(m: SetMeasurements, pick: list[int]) -> CameraCalibration:
    names = m.names(*INTRINSIC_KINDS)
    return calibrate_camera([(names[i], m.detections[names[i]]) for i in pick], m.nominal.camera)


def _lasers(m: SetMeasurements, cam: CameraCalibration, pick: list[int]) -> dict:
    names = [n for n in m.names("laser") if m.stripes.get(n) and m.detections[n]]
    if len(names) < MIN_LASER_VIEWS:
        reasons = [f"{n}: {m.stripes[n].reason}" for n in m.names("laser") if n in m.stripes and not m.stripes[n]]
        raise CalibrationError(
            f"too few usable laser images: {len(names)} (need {MIN_LASER_VIEWS})"
            + (f"; {reasons[0]}" if reasons else "")
        )
    chosen = [names[i % len(names)] for i in pick] if pick else names
    fits = {}
    poses = {n: board_pose(m.detections[n], cam.camera)[0] for n in set(chosen)}
    for las in m.nominal.lasers:
        pts = [stripe_points_3d(m.stripes[n].pixels[las.name], cam.camera, poses[n]) for n in chosen]
        fits[las.name] = fit_laser_plane(las.name, pts, chosen)
    return fits


def _mount(m: SetMeasurements, cam: CameraCalibration, pick_turn=None, pick_drive=None) -> MountFit:
    views = []
    for kind, pick in (("turn", pick_turn), ("drive", pick_drive)):
        names = [n for n in m.names(kind) if m.detections[n]]
        chosen = [names[i] for i in pick] if pick is not None else names
        for n in chosen:
            views.append(MountView(n, kind, board_pose(m.detections[n], cam.camera)[0], m.odometry[n]))
    return fit_mount(views, thickness_mm=m.board_thickness_mm)


def _assemble(
    m: SetMeasurements, cam: CameraCalibration, lasers: dict, mount: MountFit, *, check: bool = True
) -> SensorHead:
    nominal = m.nominal
    T = mount.T_base_cam
    out = []
    for las in nominal.lasers:
        f: LaserFit = lasers[las.name]
        n_b = T.R @ f.normal
        d_b = f.offset + n_b @ T.t
        fitted = laser_from_plane(las, n_b, d_b)
        if check:
            dx = fitted.x_mm - las.x_mm
            da = math.degrees(math.acos(min(1.0, abs(float(fitted.normal @ las.normal)))))
            if abs(dx) > ASSIGNMENT_TOLERANCE_MM or da > ASSIGNMENT_TOLERANCE_DEG:
                raise CalibrationError(
                    f"stripe <-> laser assignment failed: the sheet fitted for laser {las.name} meets the skin at "
                    f"x = {fitted.x_mm:.2f} mm and leans {da:.1f} deg off the drawing's (x = {las.x_mm:g} mm): "
                    "is the head file the right one, or are the stripes swapped?"
                )
        out.append(fitted)
    return replace(
        nominal,
        camera=cam.camera,
        T_base_cam=T,
        lasers=tuple(out),
        name=f"{nominal.name} (calibrated)",
        base_frame="driving",  # the mount's yaw is measured against the direction the base drives
        uncertainty=None,
    )


def solve_camera(m: SetMeasurements) -> CameraCalibration:
    """Step 1: the intrinsics from every camera and laser view."""
    return _camera(m, list(range(len(m.names(*INTRINSIC_KINDS)))))


def solve_lasers(m: SetMeasurements, cam: CameraCalibration) -> dict:
    """Step 2: each laser's plane in the camera frame (name -> LaserFit)."""
    return _lasers(m, cam, [])


def solve_mount(m: SetMeasurements, cam: CameraCalibration) -> MountFit:
    """Step 3: the camera's pose on the base."""
    return _mount(m, cam)


def solve(m: SetMeasurements) -> tuple[SensorHead, CameraCalibration, dict, MountFit]:
    """The head from a set's measurements (no uncertainty)."""
    cam = _camera(m, list(range(len(m.names(*INTRINSIC_KINDS)))))
    lasers = _lasers(m, cam, [])
    mount = _mount(m, cam)
    return _assemble(m, cam, lasers, mount), cam, lasers, mount


def _leave_out(n: int, group: int, groups: int) -> list[int]:
    """Indices 0..n-1 without those of one group (views dealt round-robin into ``groups``)."""
    return [i for i in range(n) if i % groups != group]


#: Finite-difference steps for carrying the mount's random-walk errors into the head's
#: parameters (mm for the camera's x, y from O; rad for the driving direction): far below
#: the errors themselves, far above rounding.
_WALK_STEP_MM = 1e-3
_WALK_STEP_RAD = 1e-5


def walk_covariance(
    m: SetMeasurements, cam: CameraCalibration, lasers: dict, mount: MountFit, keys: list[str]
) -> np.ndarray:
    """The head parameters' covariance (``keys`` order, head-file units) from the slip's random
    walks, which every view of a move sequence shares and no leave-views-out replicate sees:
    the turn centre's wander in the camera's x, y from O (``mount.turn_walk_cov_xy``) and the
    drive's sideways slip in the driving direction (``mount.drive_direction_walk_var``), carried
    through the assembled head by central differences. The two walks come from different moves
    (turning, driving), so they are taken as independent."""

    def params(dx: float, dy: float, dyaw: float) -> np.ndarray:
        T = mount.T_base_cam
        # an error in the driving direction turns the whole base frame about O (as
        # sim.truth.head_in_drive_frame does): the camera's x, y from O are measured in it
        Rz = rotation_xyz(0.0, 0.0, -dyaw)
        moved = Rigid3(Rz @ T.R, Rz @ (T.t + np.array([dx, dy, 0.0])))
        p = head_parameters(_assemble(m, cam, lasers, replace(mount, T_base_cam=moved), check=False))
        return np.array([p[k] for k in keys])

    h, a = _WALK_STEP_MM, _WALK_STEP_RAD
    J = np.column_stack(
        [
            (params(h, 0, 0) - params(-h, 0, 0)) / (2 * h),
            (params(0, h, 0) - params(0, -h, 0)) / (2 * h),
            (params(0, 0, a) - params(0, 0, -a)) / (2 * a),
        ]
    )
    S = np.zeros((3, 3))
    S[:2, :2] = mount.turn_walk_cov_xy
    S[2, 2] = mount.drive_direction_walk_var
    return J @ S @ J.T


def calibrate(m: SetMeasurements, *, groups: int = 10, progress=None) -> Calibration:
    """The head, and (``groups`` >= 3) the standard deviation of every parameter: a
    delete-a-group jackknife for the errors that differ from view to view, plus the
    mount's random walks, which all views share.

    The jackknife: the views of each kind are dealt round-robin into ``groups``
    groups, the whole chain is solved again without each group in turn, and

        var = (G - 1) / G * sum_g (theta_g - mean theta)^2

    (Kish & Frankel's grouped jackknife). Unlike a bootstrap, no replicate loses
    the few wedge views that pin the focal length down, so it stays stable on
    sets of twenty views; unlike the fit's own covariance, it sees the errors that
    differ from view to view (the board's pose, blur, speckle) and carries the
    intrinsics' errors into the lasers and the mount.

    What it cannot see is an error every view shares. The robot's slip is one: each
    move's slip stays, so the turn centre wanders and the drive's path strays as
    random walks over the move sequence, and a replicate that leaves a tenth of the
    views out keeps the walk in all the others. The mount's fits model the walks
    (:mod:`.random_walk`: a variance component estimated from the residuals'
    correlation along the sequence), and their share of the camera's x, y from O and
    of the driving direction is added, carried into every parameter
    (:func:`walk_covariance`).
    """
    head, cam, lasers, mount = solve(m)
    params = head_parameters(head)
    std, cov = {}, None
    n_done = 0
    if groups >= 3:
        n_cam = len(m.names(*INTRINSIC_KINDS))
        n_las = len([n for n in m.names("laser") if m.stripes.get(n) and m.detections[n]])
        n_turn = len([n for n in m.names("turn") if m.detections[n]])
        n_drive = len([n for n in m.names("drive") if m.detections[n]])
        samples = []
        for g in range(groups):
            try:
                c = _camera(m, _leave_out(n_cam, g, groups))
                la = _lasers(m, c, _leave_out(n_las, g, groups))
                mo = _mount(m, c, _leave_out(n_turn, g, groups), _leave_out(n_drive, g, groups))
                samples.append(head_parameters(_assemble(m, c, la, mo, check=False)))
            except CalibrationError:
                continue  # a replicate without enough views left: skipped, as the count says
            if progress is not None:
                progress(g)
        n_done = len(samples)
        if n_done >= 3:
            keys = list(params)
            X = np.array([[s[k] for k in keys] for s in samples])
            D = X - X.mean(axis=0)
            cov = (n_done - 1) / n_done * (D.T @ D) + walk_covariance(m, cam, lasers, mount, keys)
            std = {k: float(math.sqrt(max(cov[i, i], 0.0))) for i, k in enumerate(keys)}
    unc = HeadUncertainty(
        tuple(std.items()),
        tuple(params) if cov is not None else (),
        tuple(tuple(float(v) for v in row) for row in cov) if cov is not None else (),
    )
    head = replace(head, uncertainty=unc if std else None)
    return Calibration(head, cam, lasers, mount, dict(m.stripes), params, std, cov, n_done)
