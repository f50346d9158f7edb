"""Calibration targets in the simulator: the ChArUco plate as the TRUE head's camera sees it.

The plate (:class:`seamtrack.calibration.board.Board`) is a flat, printed
target of finite thickness lying on the skin, on a jig (spacers, a wedge) or
below the wheels' plane (the robot stood on gauge blocks). Each frame is made
by ray casting at ``supersample`` x ``supersample`` sub-pixels through the
true camera (its true distortion, by iterative undistortion of each
sub-pixel), the printed pattern looked up where each ray meets the plate,
averaged over the pixel's area, then the project renderer's optics (its
vignetting and lens blur) and sensor (shot and read noise, quantisation):
what the calibration fits is a pinhole with distortion, what made the image
is an integral over pixels blurred by a lens, so the simulation does not
check itself. The laser light on the plate is the true sheets' Gaussian
profile with the renderer's speckle model (:func:`seamtrack.sim.scene.speckle_field`,
grain and contrast from the head's optics, :func:`seamtrack.sim.noise.head_speckle`):
a field of the plate's own surface coordinates, so it stays on the print while
nothing moves and renews as the plate travels under the sensor (the plate laid
again, the base moved), never redrawn per frame; like the renderer's, it
multiplies the stripe's image after the lens blur. The skin around the plate
is the renderer's own frame of a blank skin.

:func:`draw_true_head` draws the head a robot was really built as, off its
drawing by build tolerances (:class:`BuildTolerances`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import cv2
import numpy as np

from seamtrack.calibration.board import Board
from seamtrack.geometry import Pose2, Rigid3, rotation_xyz
from seamtrack.sensor.head_file import mount_angles
from seamtrack.sensor.model import Camera, SensorHead, camera_looking_down
from seamtrack.sim.noise import NoiseProfile, head_speckle, profile
from seamtrack.sim.render import Renderer
from seamtrack.sim.scene import speckle_field
from seamtrack.sim.world import Skin, World

__all__ = [
    "BuildTolerances",
    "draw_true_head",
    "Placement",
    "plate_pose",
    "TargetRenderer",
    "bench_world",
    "WHITE",
    "BLACK",
]

#: Diffuse albedo of the plate's white print and of its black squares (matte laser print on a plate).
WHITE = 0.80
BLACK = 0.04
# Texels per square of the printed pattern (0.05 mm texels for 5 mm squares: finer than a sub-pixel).
_PX_PER_SQUARE = 100
# Sub-surface halo of the stripe in the white print (as on the paint: render.py's figures)
_HALO = 0.05
_HALO_SIGMA_MM = 0.4


@dataclass(frozen=True)
class BuildTolerances:
    """How far a built head is from its drawing. Each parameter is drawn UNIFORMLY
    within +- its tolerance (a machined and assembled part is anywhere in its
    band, not clustered at nominal).

    focal_frac : the lens's focal length (fx and fy together: one lens, square pixels)
    principal_px : cx and cy, each (the sensor's placement behind the lens)
    k1, k2, tangential : distortion of one lens against the drawing's (k1, k2; p1, p2)
    mount_mm, mount_deg : the camera's position (x, y, z) and angles (roll, pitch, yaw) on the base
    laser_mm, laser_deg : each laser sheet's line on the skin (x_mm) and its tilt and yaw
    """

    focal_frac: float = 0.015
    principal_px: float = 30.0
    k1: float = 0.01
    k2: float = 0.005
    tangential: float = 0.0005
    mount_mm: float = 0.8
    mount_deg: float = 0.8
    laser_mm: float = 0.5
    laser_deg: float = 0.5


def draw_true_head(nominal: SensorHead, seed: int, tolerances: BuildTolerances = BuildTolerances()) -> SensorHead:
    """The head as built: ``nominal`` (the drawing) off by uniform draws within ``tolerances``."""
    rng = np.random.default_rng([seed, 0xB111D])
    tol = tolerances

    def u(half: float, n: int | None = None):
        return rng.uniform(-half, half, n)

    cam = nominal.camera
    f = 1.0 + u(tol.focal_frac)
    k1, k2, p1, p2, k3 = cam.dist
    camera = replace(
        cam,
        fx=cam.fx * f,
        fy=cam.fy * f,
        cx=cam.cx + u(tol.principal_px),
        cy=cam.cy + u(tol.principal_px),
        dist=(k1 + u(tol.k1), k2 + u(tol.k2), p1 + u(tol.tangential), p2 + u(tol.tangential), k3),
    )
    roll, pitch, yaw = mount_angles(nominal)
    t = nominal.T_base_cam.t + u(tol.mount_mm, 3)
    d = np.radians(u(tol.mount_deg, 3))
    T = camera_looking_down(t[0], t[1], t[2], roll + d[0], pitch + d[1], yaw + d[2])
    lasers = tuple(
        replace(
            l,
            x_mm=l.x_mm + u(tol.laser_mm),
            tilt=l.tilt + math.radians(u(tol.laser_deg)),
            yaw=l.yaw + math.radians(u(tol.laser_deg)),
        )
        for l in nominal.lasers
    )
    return replace(
        nominal,
        camera=camera,
        T_base_cam=T,
        lasers=lasers,
        name=f"{nominal.name} as built (seed {seed})",
        uncertainty=None,
    )


@dataclass(frozen=True)
class Placement:
    """Where the plate lies, in the base frame of the robot standing still.

    (``x_mm``, ``y_mm``, ``z_mm``): the base-frame position of the centre of the
    plate's blank band on its printed face; ``yaw_deg`` turns the plate about
    the vertical (0: its long side across the robot, the front field forward),
    ``roll_deg`` and ``pitch_deg`` tilt it about the base x and y axes (a wedge
    under it). ``support_mm`` is how high the robot stands on gauge blocks
    (the plate then lies that much lower in the base frame; included in
    ``z_mm``, recorded for the operator's instructions).
    """

    x_mm: float
    y_mm: float = 0.0
    z_mm: float = 0.0
    yaw_deg: float = 0.0
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    support_mm: float = 0.0


# A plate lying face up, its long side across the robot: plate x -> base -y,
# plate y -> base -x (front field forward), plate z -> base -z (into the skin).
_FACE_UP = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def plate_pose(board: Board, placement: Placement) -> Rigid3:
    """T_base_plate of a placement."""
    x0, y0, x1, y1 = board.band_rect_mm
    centre = np.array([0.5 * board.field_size_mm[0], 0.5 * (y0 + y1), 0.0])
    R = (
        rotation_xyz(
            math.radians(placement.roll_deg), math.radians(placement.pitch_deg), math.radians(placement.yaw_deg)
        )
        @ _FACE_UP
    )
    t = np.array([placement.x_mm, placement.y_mm, placement.z_mm]) - R @ centre
    return Rigid3(R, t)


def bench_world() -> World:
    """The skin the robot stands on while it is calibrated: plain, flat, no seams or rivets."""
    return World(
        "calibration bench",
        Skin(extent=(-2000.0, -2000.0, 2000.0, 2000.0)),
        description="a blank skin (or bench) under the calibration plate",
    )


@lru_cache(maxsize=4)
def _subpixel_rays(camera: Camera, s: int) -> np.ndarray:
    """Unit rays (camera frame) of every sub-pixel centre, float32 (H*s, W*s, 3)."""
    u = (np.arange(camera.width * s, dtype=float) + 0.5) / s - 0.5
    v = (np.arange(camera.height * s, dtype=float) + 0.5) / s - 0.5
    uu, vv = np.meshgrid(u, v)
    rays = camera.rays(np.stack([uu, vv], axis=-1)).astype(np.float32)
    rays.setflags(write=False)
    return rays


@lru_cache(maxsize=4)
def _albedo_texture(board: Board) -> tuple[np.ndarray, float, tuple[float, float]]:
    """The plate's albedo map (float32), its texel size (mm) and the plate-frame position of
    texel (0, 0)'s outer corner."""
    pat = board.pattern_image(_PX_PER_SQUARE)
    texel = board.square_mm / _PX_PER_SQUARE
    pad = int(math.ceil(board.border_mm / texel))
    pat = cv2.copyMakeBorder(pat, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)
    albedo = np.where(pat > 127, np.float32(WHITE), np.float32(BLACK)).astype(np.float32)
    return albedo, texel, (-pad * texel, -pad * texel)


class TargetRenderer:
    """Frames of the calibration plate through one TRUE head, on the bench world.

    Parameters
    ----------
    board : Board
    true_head : SensorHead
        The head that makes the images (the one calibration must find).
    noise : str or NoiseProfile
        The project's noise profile (ambient and laser light, speckle, optics, sensor).
    seed : int
    supersample : int
        Sub-pixels per pixel along each axis.
    """

    def __init__(
        self,
        board: Board,
        true_head: SensorHead,
        noise: str | NoiseProfile = "realistic",
        seed: int = 0,
        *,
        supersample: int = 3,
    ) -> None:
        if supersample < 1:
            raise ValueError("supersample must be at least 1")
        self.board = board
        self.true_head = true_head
        self.noise = profile(noise)
        self.supersample = supersample
        world = bench_world()
        # the same head as calibrated and true: the renderer draws no residuals of its own
        self._lit = Renderer(world, true_head, self.noise, seed, true_head=true_head)
        self._dark = Renderer(world, true_head, replace(self.noise, laser=0.0), seed + 1, true_head=true_head)
        # each sheet's speckle on the plate's print: its grain and contrast from the optics, a
        # pattern of its own (not the skin's: another surface)
        self._speckle = [
            (
                head_speckle(true_head, las, self.noise.stripe_width_mm),
                self.noise.speckle_contrast(true_head, las),
                int(seed) * 16 + 8 + k,
            )
            for k, las in enumerate(true_head.lasers)
        ]
        self.travel_mm = 0.0  # how far the plate has moved under the sensor (its speckle renews with it)
        self._last_seen: np.ndarray | None = None

    def _advance(self, T_cam_plate: Rigid3) -> None:
        """Add the plate's travel under the sensor since the last frame: the largest shift, in
        the plate's own frame, of the points the image's centre and ends see (a turn of the plate
        moves its far points most)."""
        cam = self.true_head.camera
        px = np.array([[cam.cx, cam.cy], [0.0, cam.cy], [cam.width - 1.0, cam.cy]])
        rays = cam.rays(px)
        n, t = T_cam_plate.R[:, 2], T_cam_plate.t
        with np.errstate(divide="ignore", invalid="ignore"):
            depth = (n @ t) / (rays @ n)
        seen = (rays * depth[:, None] - t) @ T_cam_plate.R
        if self._last_seen is not None and np.all(np.isfinite(seen)):
            self.travel_mm += float(np.max(np.linalg.norm(seen - self._last_seen, axis=1)))
        self._last_seen = seen

    def render(self, T_world_plate: Rigid3, pose: Pose2 = Pose2(), *, laser: bool, exposure: float = 1.0) -> np.ndarray:
        """The camera frame (uint8/uint16) with the plate at ``T_world_plate`` and the robot's
        TRUE pose ``pose``; ``laser`` switches the sheets on; ``exposure`` scales the
        exposure time (the stripes on the white print are brighter than on paint).

        Successive calls are successive frames: the plate's travel under the sensor between
        them renews its speckle (the same pose twice: the same pattern)."""
        self._advance(self._lit.camera_pose(pose).inverse() @ T_world_plate)
        irr = self.irradiance(T_world_plate, pose, laser=laser) * np.float32(exposure)
        return self._lit.expose(irr)

    def irradiance(self, T_world_plate: Rigid3, pose: Pose2 = Pose2(), *, laser: bool) -> np.ndarray:
        """Irradiance after the optics (fraction of full scale), float32 (H, W)."""
        head = self.true_head
        cam = head.camera
        H, W, s = cam.height, cam.width, self.supersample
        renderer = self._lit if laser else self._dark
        skin = renderer.irradiance(pose)
        T_cam_plate = renderer.camera_pose(pose).inverse() @ T_world_plate
        R = T_cam_plate.R.astype(np.float32)
        t = T_cam_plate.t.astype(np.float32)
        rays = _subpixel_rays(cam, s)
        n = R[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            depth = float(n @ t) / (rays @ n)
        hit = np.isfinite(depth) & (depth > 0)
        P = rays * np.where(hit, depth, 0.0)[..., None]
        Q = (P - t) @ R  # plate-frame coordinates of the hits
        qx, qy = Q[..., 0], Q[..., 1]
        x0, y0, x1, y1 = self.board.extent_mm
        inside = hit & (qx >= x0) & (qx <= x1) & (qy >= y0) & (qy <= y1)
        tex, texel, (ox, oy) = _albedo_texture(self.board)
        mapx = ((qx - ox) / texel - 0.5).astype(np.float32)
        mapy = ((qy - oy) / texel - 0.5).astype(np.float32)
        albedo = cv2.remap(tex, mapx, mapy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=WHITE)
        albedo = np.where(inside, albedo, np.float32(0.0))
        noise = self.noise
        lights: list[tuple[np.ndarray, int]] = []
        if laser and noise.laser > 0:
            Pb = head.T_base_cam.apply(P.reshape(-1, 3)).astype(np.float32).reshape(P.shape)
            for k, las in enumerate(head.lasers):
                dist = Pb @ las.normal.astype(np.float32) - np.float32(las.offset)
                near = inside & (np.abs(dist) < 4.0 * _HALO_SIGMA_MM + 6.0 * las.sigma_mm)
                idx = np.flatnonzero(near)
                if idx.size == 0:
                    continue
                d2 = dist.reshape(-1)[idx] ** 2
                prof = np.exp(-0.5 * d2 / las.sigma_mm**2) + _HALO * np.exp(-0.5 * d2 / _HALO_SIGMA_MM**2)
                y_along = Pb.reshape(-1, 3)[idx] @ las.along.astype(np.float32)
                lit = (noise.laser * math.cos(las.tilt)) * las.power(y_along) * prof * albedo.reshape(-1)[idx]
                light = np.zeros(albedo.size, np.float32)
                light[idx] = lit.astype(np.float32)
                lights.append((light.reshape(albedo.shape), k))

        def pixels(a: np.ndarray) -> np.ndarray:  # mean over each pixel's sub-pixels
            return a.reshape(H, s, W, s).mean(axis=(1, 3), dtype=np.float32)

        cover = pixels(inside.astype(np.float32))
        ambient = np.float32(noise.ambient) * pixels(albedo)
        plate = renderer.optics(ambient)
        if lights:
            # each pixel's point on the plate's face (the plane's, also where the print ends)
            qpx, qpy = pixels(np.where(hit, qx, 0.0)), pixels(np.where(hit, qy, 0.0))
            for light, k in lights:
                stripe = renderer.optics(pixels(light))
                opt, contrast, key = self._speckle[k]
                if contrast > 0:
                    stripe *= speckle_field(
                        qpx,
                        qpy,
                        grain_mm=opt.grain_mm,
                        contrast=contrast,
                        travel_mm=self.travel_mm,
                        decorrelation_mm=opt.decorrelation_mm,
                        key=key,
                    )
                plate += stripe
        seen = cv2.GaussianBlur(cover, (0, 0), noise.psf_px) if noise.psf_px > 0 else cover
        return plate + (1.0 - seen) * skin
