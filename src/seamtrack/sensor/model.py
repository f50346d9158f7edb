"""The dual-line structured-light sensor head: camera, laser planes, mounting.

Frames (DESIGN.md section 2): ``base`` has x forward, y left, z up out of the
skin, origin O at the robot's centre on the skin; ``camera`` is OpenCV's (x
right, y down, z along the optical axis). ``T_base_cam`` maps camera-frame
points into the base frame.

Everything here is a pure function of the head's parameters: the simulator
renders with the TRUE head, the vision measures with the CALIBRATED one, and
both are instances of :class:`SensorHead`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property

import cv2
import numpy as np

from seamtrack.configfile import default_of
from seamtrack.geometry import Rigid3, rotation_xyz
from seamtrack.sensor.head_schema import CameraTable, LaserTable
from seamtrack.sensor.uncertainty import HeadUncertainty

__all__ = ["PinholeCamera", "Camera", "LaserPlane", "SensorHead", "camera_looking_down", "BASE_FRAMES"]

# The undistortion iterates to convergence (OpenCV's default stops after five
# fixed iterations, which leaves a visible error towards the corners).
_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10)


@dataclass(frozen=True)
class PinholeCamera:
    """The camera's lens model: pinhole with Brown–Conrady distortion (OpenCV's model).

    Not to be confused with a frame source (:class:`seamtrack.camera.Camera`,
    which delivers images); this is the geometry of how pixels see.

    ``dist`` is (k1, k2, p1, p2, k3). Pixel coordinates are (u, v) with the
    centre of the top-left pixel at (0, 0).

    The defaults and the bounds a head file may give are declared once, in
    :class:`~seamtrack.sensor.head_schema.CameraTable` (in the file's units:
    ``exposure_ms``); this type checks only what its own arithmetic needs.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    dist: tuple[float, float, float, float, float] = tuple(default_of(CameraTable, "dist"))
    bit_depth: int = default_of(CameraTable, "bit_depth")
    exposure_s: float = default_of(CameraTable, "exposure_ms") / 1000.0
    # the lens's working f-number and the sensor's pixel pitch (um): what sets
    # the laser speckle's grain (sim.noise.speckle_optics)
    f_number: float = default_of(CameraTable, "f_number")
    pixel_um: float = default_of(CameraTable, "pixel_um")

    def __post_init__(self) -> None:
        if self.width < 1 or self.height < 1:
            raise ValueError("camera width and height must be at least one pixel")
        if not (self.fx > 0 and self.fy > 0):
            raise ValueError("camera fx and fy must be positive")
        if len(self.dist) != 5:
            raise ValueError("camera dist must have five coefficients (k1, k2, p1, p2, k3)")
        if not 1 <= self.bit_depth <= 16:
            raise ValueError("camera bit_depth must be between 1 and 16 (the pixels are uint8 or uint16)")
        if not (self.exposure_s > 0 and self.f_number > 0 and self.pixel_um > 0):
            raise ValueError("camera exposure_s, f_number and pixel_um must be positive")
        object.__setattr__(self, "dist", tuple(float(d) for d in self.dist))

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def max_value(self) -> int:
        """Largest pixel value at this bit depth."""
        return (1 << self.bit_depth) - 1

    @property
    def dtype(self) -> np.dtype:
        return np.dtype(np.uint8) if self.bit_depth <= 8 else np.dtype(np.uint16)

    def distort(self, xn: np.ndarray) -> np.ndarray:
        """Normalised undistorted coordinates (..., 2) -> normalised distorted."""
        k1, k2, p1, p2, k3 = self.dist
        x, y = xn[..., 0], xn[..., 1]
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        return np.stack([xd, yd], axis=-1)

    def project(self, points_cam) -> np.ndarray:
        """Camera-frame points (..., 3) -> pixels (..., 2). Points must have z > 0."""
        p = np.asarray(points_cam, dtype=float)
        xn = p[..., :2] / p[..., 2:3]
        xd = self.distort(xn)
        return np.stack([self.fx * xd[..., 0] + self.cx, self.fy * xd[..., 1] + self.cy], axis=-1)

    def undistort(self, pixels) -> np.ndarray:
        """Pixels (..., 2) -> normalised undistorted coordinates (..., 2)."""
        px = np.asarray(pixels, dtype=np.float64)
        shape = px.shape
        flat = np.ascontiguousarray(px.reshape(-1, 1, 2))
        if flat.shape[0] == 0:
            return np.zeros(shape)
        out = cv2.undistortPoints(flat, self.K, np.array(self.dist), criteria=_UNDISTORT_CRITERIA)
        return out.reshape(shape)

    def rays(self, pixels) -> np.ndarray:
        """Pixels (..., 2) -> unit ray directions (..., 3) in the camera frame."""
        xn = self.undistort(pixels)
        d = np.concatenate([xn, np.ones(xn.shape[:-1] + (1,))], axis=-1)
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def pixel_grid(self) -> np.ndarray:
        """All pixel centres, shape (height, width, 2)."""
        u, v = np.meshgrid(np.arange(self.width, dtype=float), np.arange(self.height, dtype=float))
        return np.stack([u, v], axis=-1)


@dataclass(frozen=True)
class LaserPlane:
    """One laser light sheet.

    The sheet meets the nominal skin (base z = 0) along the line
    ``x = x_mm`` (rotated by ``yaw`` about z), and leans by ``tilt`` about the
    base y axis with its source behind and above, so that on a surface at
    height z the stripe lies at ``x = x_mm - z * tan(tilt)`` — the
    triangulation that turns a height step into a stripe shift in the image.
    It is lit for |y| <= ``half_length_mm``; its thickness is the full width
    at half maximum of the sheet, perpendicular to it.

    The defaults and the bounds a head file may give are declared once, in
    :class:`~seamtrack.sensor.head_schema.LaserTable` (in degrees); this type
    checks only what its own geometry needs.
    """

    name: str
    x_mm: float
    tilt: float = math.radians(default_of(LaserTable, "tilt_deg"))
    yaw: float = math.radians(default_of(LaserTable, "yaw_deg"))
    half_length_mm: float = default_of(LaserTable, "half_length_mm")
    thickness_mm: float = default_of(LaserTable, "thickness_mm")
    edge_falloff: float = default_of(LaserTable, "edge_falloff")
    wavelength_nm: float = default_of(LaserTable, "wavelength_nm")

    def __post_init__(self) -> None:
        if not self.wavelength_nm > 0:
            raise ValueError("laser wavelength_nm must be positive")
        if not self.name:
            raise ValueError("laser name must not be empty")
        if not abs(self.tilt) < math.pi / 2:
            raise ValueError("laser tilt must be within ±90° (a sheet that leans flat never meets the skin)")
        if not self.half_length_mm > 0 or not self.thickness_mm > 0:
            raise ValueError("laser half_length_mm and thickness_mm must be positive")
        if not 0.0 <= self.edge_falloff < 1.0:
            raise ValueError("laser edge_falloff must be in [0, 1)")

    @property
    def normal(self) -> np.ndarray:
        """Unit normal of the sheet in the base frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        n0 = np.array([math.cos(self.tilt), 0.0, math.sin(self.tilt)])
        return np.array([c * n0[0], s * n0[0], n0[2]])

    @property
    def offset(self) -> float:
        """The sheet is {p : normal . p = offset} in the base frame."""
        return self.x_mm * math.cos(self.tilt)

    @property
    def sigma_mm(self) -> float:
        """Gaussian sigma of the sheet's thickness."""
        return self.thickness_mm / (2.0 * math.sqrt(2.0 * math.log(2.0)))

    @property
    def along(self) -> np.ndarray:
        """Unit direction of the stripe on the nominal skin (base +y rotated by yaw)."""
        return np.array([-math.sin(self.yaw), math.cos(self.yaw), 0.0])

    def power(self, y_mm) -> np.ndarray:
        """Relative power along the stripe (1 at the middle, 1 - edge_falloff at the ends,
        falling to zero over half a millimetre beyond them)."""
        y = np.asarray(y_mm, dtype=float)
        r = np.clip(np.abs(y) / self.half_length_mm, 0.0, None)
        p = 1.0 - self.edge_falloff * np.minimum(r, 1.0) ** 2
        beyond = np.clip((np.abs(y) - self.half_length_mm) / 0.5, 0.0, 1.0)
        return p * (1.0 - beyond)

    def signed_distance(self, points_base) -> np.ndarray:
        """Perpendicular distance of base-frame points (..., 3) from the sheet."""
        return np.asarray(points_base, dtype=float) @ self.normal - self.offset


# The lens model's former name, kept for code and head files written before the
# frame source took the name ``Camera``.
Camera = PinholeCamera


def camera_looking_down(x_mm: float, y_mm: float, z_mm: float, roll=0.0, pitch=0.0, yaw=0.0) -> Rigid3:
    """Camera pose on the base: at (x, y, z), looking straight down, image up = forward.

    The camera's x axis (image right) is the robot's right (-y), its y axis
    (image down) is backwards (-x), its z axis is down (-z). ``roll``,
    ``pitch`` and ``yaw`` (radians) tilt it further about the base axes.
    """
    R_down = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    return Rigid3(rotation_xyz(roll, pitch, yaw) @ R_down, np.array([x_mm, y_mm, z_mm]))


#: The frames a head's base x axis can be given in (see :attr:`SensorHead.base_frame`).
BASE_FRAMES = ("body", "driving")


@dataclass(frozen=True)
class SensorHead:
    """Camera plus laser sheets, mounted on the base."""

    camera: PinholeCamera
    T_base_cam: Rigid3
    lasers: tuple[LaserPlane, ...]
    name: str
    #: what the base frame's x axis is: ``"body"``, the body's centre line (a drawing's head), or
    #: ``"driving"``, the direction the base really drives when told to go straight, rollers'
    #: sideways creep included (a head calibrated on the robot, which measured that direction);
    #: both rotate about O. Tracking and every figure in the base frame follow it.
    base_frame: str = "body"
    #: a calibrated head's parameter uncertainties (its file's optional [uncertainty] table)
    uncertainty: HeadUncertainty | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if len(self.lasers) < 1:
            raise ValueError("a sensor head needs at least one laser")
        names = [l.name for l in self.lasers]
        if len(set(names)) != len(names):
            raise ValueError(f"laser names must be unique, got {names}")
        if self.base_frame not in BASE_FRAMES:
            raise ValueError(f"base_frame must be one of {', '.join(BASE_FRAMES)}, got {self.base_frame!r}")
        object.__setattr__(self, "lasers", tuple(self.lasers))

    def laser(self, name: str) -> LaserPlane:
        for las in self.lasers:
            if las.name == name:
                return las
        raise KeyError(f"no laser named {name!r} (have {[l.name for l in self.lasers]})")

    @property
    def laser_names(self) -> tuple[str, ...]:
        return tuple(l.name for l in self.lasers)

    @property
    def image_centre_x_mm(self) -> float:
        """x of the reference method's image centre: the last (front) stripe, b."""
        return max(l.x_mm for l in self.lasers)

    @cached_property
    def T_cam_base(self) -> Rigid3:
        return self.T_base_cam.inverse()

    # --- conversions -------------------------------------------------------
    def project_base(self, points_base) -> np.ndarray:
        """Base-frame points (..., 3) -> pixels (..., 2)."""
        return self.camera.project(self.T_cam_base.apply(points_base))

    def rays_base(self, pixels) -> np.ndarray:
        """Pixels (..., 2) -> unit ray directions (..., 3) in the base frame."""
        return self.T_base_cam.rotate(self.camera.rays(pixels))

    def pixel_to_plane(self, pixels, laser: LaserPlane | str) -> np.ndarray:
        """Pixels (..., 2) -> base-frame points (..., 3) where their rays meet a laser sheet.

        Rays parallel to the sheet give NaN.
        """
        las = self.laser(laser) if isinstance(laser, str) else laser
        d = self.rays_base(pixels)
        o = self.T_base_cam.t
        denom = d @ las.normal
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (las.offset - o @ las.normal) / denom
        s = np.where(np.abs(denom) > 1e-9, s, np.nan)
        return o + s[..., None] * d

    def pixel_to_skin(self, pixels, z_mm: float = 0.0) -> np.ndarray:
        """Pixels (..., 2) -> base-frame points on the plane z = z_mm (the ambient view)."""
        d = self.rays_base(pixels)
        o = self.T_base_cam.t
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (z_mm - o[2]) / d[..., 2]
        return o + s[..., None] * d

    def stripe_on_plane(self, laser: LaserPlane | str, y_mm, z_mm=0.0) -> np.ndarray:
        """Base-frame points (..., 3) of a laser sheet on the surface z = z_mm at lateral y."""
        las = self.laser(laser) if isinstance(laser, str) else laser
        y = np.asarray(y_mm, dtype=float)
        z = np.broadcast_to(np.asarray(z_mm, dtype=float), y.shape)
        n = las.normal
        x = (las.offset - n[1] * y - n[2] * z) / n[0]
        return np.stack([x, y, z], axis=-1)

    def with_camera(self, **changes) -> SensorHead:
        return replace(self, camera=replace(self.camera, **changes))
