"""The camera image a real robot would see: ray casting, laser light, noise.

For each pixel the ray of the TRUE camera is cast against the skin (flat or
cylindrical), then against the panels' height field (flush steps, rounded or
chamfered edges, the gap as a dark groove, countersunk rivet heads) near the
laser sheets, where a height change moves the stripe (triangulation). The
radiance is diffuse ambient light on the textured paint plus the laser
sheets' Gaussian light with speckle and uneven power; then optics blur,
motion blur, vignetting, shot and read noise, quantisation and saturation.

The renderer sees the world and the true head; what it returns is pixels
only. Reproducible: a :class:`Renderer` made with a seed gives the same
frames for the same calls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np
from scipy import ndimage

from seamtrack.geometry import Pose2, Rigid3
from seamtrack.messages.commands import Twist
from seamtrack.sensor.model import Camera, SensorHead
from seamtrack.sim.noise import NoiseProfile, perturb_head, profile
from seamtrack.sim.world import World

__all__ = ["Motion", "Renderer", "render"]

_GAP_ALBEDO = 0.025  # the gap: a deep, shadowed groove (often sealant-dark)
_FLOOR = 0.01  # beyond the skin's edge: the hangar floor far below
_TEXEL_MM = 0.25
# Sub-surface scattering in the paint puts a faint, wide halo round the
# stripe (a few per cent of the peak, sigma of a few tenths of a mm).
_HALO = 0.05
_HALO_SIGMA_MM = 0.4
_TILE = 2048


#: The body-frame velocity during the exposure (mm/s, mm/s, rad/s): the project's one body-velocity type.
Motion = Twist


@lru_cache(maxsize=8)
def _camera_rays(camera: Camera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit rays of every pixel centre in the camera frame, as three (H*W,) float32 arrays."""
    rays = camera.rays(camera.pixel_grid()).reshape(-1, 3)
    return tuple(np.ascontiguousarray(rays[:, i], dtype=np.float32) for i in range(3))


@lru_cache(maxsize=8)
def _vignetting(camera: Camera, strength: float) -> np.ndarray:
    u, v = np.meshgrid(np.arange(camera.width) - camera.cx, np.arange(camera.height) - camera.cy)
    r2 = (u / camera.fx) ** 2 + (v / camera.fy) ** 2
    cos4 = 1.0 / (1.0 + r2) ** 2
    corner = cos4.min()
    # scale the cos^4 falloff so that the darkest corner loses `strength`
    return (1.0 - strength * (1.0 - cos4) / max(1.0 - corner, 1e-9)).astype(np.float32)


@lru_cache(maxsize=8)
def _texture(seed: int, contrast: float) -> np.ndarray:
    """A tileable paint texture (mean 1): orange peel and fine grain, 0.25 mm per texel."""
    rng = np.random.default_rng([seed, 0x7E47])
    tex = np.zeros((_TILE, _TILE), np.float32)
    for sigma_mm, weight in ((0.5, 0.5), (2.0, 0.35), (8.0, 0.15)):
        noise = rng.standard_normal((_TILE, _TILE)).astype(np.float32)
        s = sigma_mm / _TEXEL_MM
        blurred = ndimage.gaussian_filter(noise, s, mode="wrap") if s > 0.3 else noise
        blurred /= blurred.std() + 1e-9
        tex += weight * blurred
    tex /= tex.std() + 1e-9
    return (1.0 + contrast * tex).astype(np.float32)


def _ripple(rng: np.random.Generator, amplitude: float, n_terms: int = 4):
    """A smooth random function of y (mm) with std about ``amplitude``."""
    if amplitude <= 0:
        return lambda y: 1.0
    lam = rng.uniform(15.0, 80.0, n_terms)
    ph = rng.uniform(0, 2 * math.pi, n_terms)
    a = amplitude * math.sqrt(2.0 / n_terms)

    def f(y):
        out = np.ones_like(y)
        for l, p in zip(lam, ph):
            out = out + np.float32(a) * np.sin(np.float32(2 * math.pi / l) * y + np.float32(p))
        return np.maximum(out, 0.05)

    return f


class Renderer:
    """Renders frames of one world through one TRUE sensor head.

    Parameters
    ----------
    world : World
    head : SensorHead
        The calibrated head (what the vision will use); the true head is this
        one with the noise profile's calibration residuals, drawn once from
        ``seed`` (see :attr:`true_head`).
    noise : str or NoiseProfile
    seed : int or None
    """

    def __init__(self, world: World, head: SensorHead, noise: str | NoiseProfile = "realistic",
                 seed: int | None = 0, *, true_head: SensorHead | None = None) -> None:
        self.world = world
        self.noise = profile(noise)
        self.calibrated_head = head
        self.true_head = true_head if true_head is not None else perturb_head(head, self.noise, seed)
        self.rng = np.random.default_rng(None if seed is None else [seed, 0x4E0D])
        cam = self.true_head.camera
        self._rays = _camera_rays(cam)
        self._vignette = _vignetting(cam, self.noise.vignetting) if self.noise.vignetting > 0 else None
        self._texture = _texture(world.skin.texture_seed, world.skin.texture)
        self._ripples = {l.name: _ripple(self.rng, self.noise.power_ripple) for l in self.true_head.lasers}

    @staticmethod
    def _along(var, s: np.ndarray) -> np.ndarray:
        """A seam's gap or flush at arc lengths ``s`` (float32): sampled every millimetre over
        the stretch in view only and interpolated, so the cost follows the view, not the seam."""
        if s.size == 0:
            return np.zeros(0, np.float32)
        grid = np.arange(math.floor(float(s.min())), math.floor(float(s.max())) + 2.0, 1.0, dtype=np.float32)
        return np.interp(s, grid, var(grid).astype(np.float32)).astype(np.float32)

    # ------------------------------------------------------------------
    def camera_pose(self, pose: Pose2) -> Rigid3:
        """T_world_cam of the true head for a robot pose."""
        return self.world.skin.base_frame(pose) @ self.true_head.T_base_cam

    def _intersect(self, ox, oy, oz, dx, dy, dz, h):
        """Ray parameter where rays meet the skin raised by h along its normal."""
        skin = self.world.skin
        if skin.kind == "flat":
            return (h - oz) / dz
        ax = skin.axis.astype(np.float32)
        px0, py0 = skin.axis_point
        R = np.float32(skin.radius_mm)
        # lateral coordinate w and height z relative to the cylinder's axis (at z = -R)
        ow = (oy - np.float32(py0)) * ax[0] - (ox - np.float32(px0)) * ax[1]
        dw = dy * ax[0] - dx * ax[1]
        oz2 = oz + R
        Rh = R + h
        A = dw * dw + dz * dz
        B = 2.0 * (ow * dw + oz2 * dz)
        C = ow * ow + oz2 * oz2 - Rh * Rh
        disc = np.maximum(B * B - 4 * A * C, 0.0)
        return (-B - np.sqrt(disc)) / (2 * A)

    def _heights(self, px, py, near, fp, *, edges_only: bool = False):
        """Panel surface height, and the pixel's edge shading and gap fraction
        (integrated over its footprint ``fp`` across the edge) at points (px, py).

        With ``edges_only`` the work is limited to points near a seam (far
        from one the height is left at 0: only the edges' shading and the
        gap are wanted then).
        """
        world = self.world
        fld = world.seam_field(px, py, near=near)
        h = np.zeros(px.shape, np.float32)
        shade = np.ones(px.shape, np.float32)
        gap = np.zeros(px.shape, np.float32)
        for k, seam in enumerate(world.seams):
            reach = 0.5 * seam.gap.max + seam.edge.width + 1.0
            mask = (fld.seam == k) & (np.abs(fld.distance) < reach) if edges_only else fld.seam == k
            idx = np.flatnonzero(mask)
            if idx.size == 0:
                continue
            d = fld.distance[idx]
            sk = fld.s[idx]
            g = self._along(seam.gap, sk)
            ek = np.abs(d) - 0.5 * g
            drop, _ = seam.edge.drop(np.maximum(ek, 0.0))
            if edges_only:
                h[idx] = -drop
            else:
                f = self._along(seam.flush, sk)
                h[idx] = np.where(d < 0, 0.5 * f, -0.5 * f) - drop
            shade[idx], gap[idx] = seam.edge.pixel_shade(ek, float(fp))
        return h, shade, gap

    def render(self, pose: Pose2, *, motion: Motion | None = None) -> np.ndarray:
        """The camera frame at a robot pose (world frame), as uint8/uint16 pixels."""
        img = self.irradiance(pose, motion=motion)
        return self._sensor(img)

    def _band_margin(self) -> float:
        """How far (mm) from a sheet's nominal trace its light can land: the
        largest height offset on the skin, through the sheet's lean."""
        hmax = max((0.5 * max(abs(s.flush.min), abs(s.flush.max)) + s.edge.width for s in self.world.seams),
                   default=0.0) + 0.05
        tilt = max(abs(l.tilt) for l in self.true_head.lasers)
        return hmax * (1.0 + math.tan(tilt)) + 0.2

    def irradiance(self, pose: Pose2, *, motion: Motion | None = None) -> np.ndarray:
        """Noise-free image irradiance (fraction of full scale), float32 (H, W), after optics."""
        head = self.true_head
        cam = head.camera
        noise = self.noise
        world = self.world
        skin = world.skin
        H, W = cam.height, cam.width
        T_wb = skin.base_frame(pose)
        T_wc = T_wb @ head.T_base_cam
        R = T_wc.R.astype(np.float32)
        rx, ry, rz = self._rays
        dx = R[0, 0] * rx + R[0, 1] * ry + R[0, 2] * rz
        dy = R[1, 0] * rx + R[1, 1] * ry + R[1, 2] * rz
        dz = R[2, 0] * rx + R[2, 1] * ry + R[2, 2] * rz
        ox, oy, oz = (np.float32(v) for v in T_wc.t)
        s0 = self._intersect(ox, oy, oz, dx, dy, dz, np.float32(0.0))
        px = ox + s0 * dx
        py = oy + s0 * dy
        pz = oz + s0 * dz
        near = (float(px.min()), float(py.min()), float(px.max()), float(py.max()))
        fp = np.float32(float(s0[(H // 2) * W + W // 2]) / cam.fx)  # pixel footprint on the skin, mm

        # ambient view: paint texture, panel edges' shading, the gap dark
        _, shade, gap_frac = self._heights(px, py, near, fp, edges_only=True)
        tu = (px / np.float32(_TEXEL_MM)).reshape(H, W) % np.float32(_TILE)
        tv = (py / np.float32(_TEXEL_MM)).reshape(H, W) % np.float32(_TILE)
        albedo = cv2.remap(self._texture, tu, tv, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP).reshape(-1)
        albedo *= np.float32(skin.albedo)
        x0, y0, x1, y1 = skin.extent
        if not (near[0] >= x0 and near[1] >= y0 and near[2] <= x1 and near[3] <= y1):
            albedo = np.where(skin.inside(px, py), albedo, np.float32(_FLOOR))
        rivets = self._rivets_in_view(T_wc, near, fp)
        for rv in rivets:
            rv.shade(px.reshape(H, W), py.reshape(H, W), albedo.reshape(H, W))
        img = np.float32(noise.ambient) * (albedo * shade + np.float32(_GAP_ALBEDO) * gap_frac)

        # laser sheets, on the height field near each sheet
        margin = np.float32(self._band_margin())
        for las in head.lasers:
            n_w = T_wb.rotate(las.normal).astype(np.float32)
            off_w = np.float32(las.offset + float(n_w @ T_wb.t))
            sig = np.float32(las.sigma_mm)
            dist0 = px * n_w[0] + py * n_w[1] + pz * n_w[2] - off_w
            idx = np.flatnonzero(np.abs(dist0) < np.float32(4 * _HALO_SIGMA_MM) + margin)
            if idx.size == 0:
                continue
            bdx, bdy, bdz = dx[idx], dy[idx], dz[idx]
            bx, by = px[idx], py[idx]
            for _ in range(2):
                hh, sb_shade, _ = self._heights(bx, by, near, fp)
                for rv in rivets:
                    hh += rv.height(bx, by)
                sb = self._intersect(ox, oy, oz, bdx, bdy, bdz, hh)
                bx, by = ox + sb * bdx, oy + sb * bdy
            bz = oz + sb * bdz
            dist = bx * n_w[0] + by * n_w[1] + bz * n_w[2] - off_w
            y_w = T_wb.rotate(las.along).astype(np.float32)
            t = T_wb.t.astype(np.float32)
            yb = (bx - t[0]) * y_w[0] + (by - t[1]) * y_w[1] + (bz - t[2]) * y_w[2]
            d2 = dist * dist
            prof = np.exp(np.float32(-0.5) / (sig * sig) * d2) + np.float32(_HALO) * np.exp(
                np.float32(-0.5 / _HALO_SIGMA_MM**2) * d2)
            power = las.power(yb).astype(np.float32) * self._ripples[las.name](yb)
            # the gap takes the laser light (the paint's albedo, not the ambient-darkened image)
            light = np.float32(noise.laser * math.cos(las.tilt)) * power * prof * sb_shade * albedo[idx]
            if noise.speckle > 0:
                sp = 1.0 + np.float32(noise.speckle) * self.rng.standard_normal(idx.size, dtype=np.float32)
                light *= np.maximum(sp, 0.0)
            img[idx] += light

        img = img.reshape(H, W)
        if self._vignette is not None:
            img *= self._vignette
        if noise.psf_px > 0:
            img = cv2.GaussianBlur(img, (0, 0), noise.psf_px)
        if motion is not None and noise.motion_blur:
            img = self._motion_blur(img, pose, motion)
        return img

    def _rivets_in_view(self, T_wc: Rigid3, near, fp) -> list["_Rivet"]:
        centres = self.world.rivet_centres
        if len(centres) == 0:
            return []
        radius = self.world.rivet_radius
        sel = ((centres[:, 0] > near[0] - radius - 1) & (centres[:, 0] < near[2] + radius + 1)
               & (centres[:, 1] > near[1] - radius - 1) & (centres[:, 1] < near[3] + radius + 1))
        if not sel.any():
            return []
        cam = self.true_head.camera
        c3 = np.column_stack([centres[sel], self.world.skin.height(centres[sel, 0], centres[sel, 1])])
        uv = cam.project(T_wc.inverse().apply(c3))
        out = []
        for (u, v), (cx, cy), r in zip(uv, centres[sel], radius[sel]):
            half = int(math.ceil((r + 1.0) / float(fp) * 1.1)) + 2
            u0, u1 = max(int(u) - half, 0), min(int(u) + half + 1, cam.width)
            v0, v1 = max(int(v) - half, 0), min(int(v) + half + 1, cam.height)
            if u0 < u1 and v0 < v1:
                out.append(_Rivet(float(cx), float(cy), float(r), (slice(v0, v1), slice(u0, u1)), float(fp)))
        return out

    def _motion_blur(self, img, pose: Pose2, motion: Motion):
        """Blur along the image motion of the patch centre during the exposure."""
        head = self.true_head
        t = head.camera.exposure_s
        centre = np.array([head.image_centre_x_mm, 0.0, 0.0])
        # the skin moves opposite to the robot, seen from the base frame
        v = np.array([-motion.vx + motion.omega * centre[1], -motion.vy - motion.omega * centre[0], 0.0])
        p0 = head.project_base(centre)
        p1 = head.project_base(centre + v * t)
        du, dv = p1 - p0
        length = math.hypot(du, dv)
        if length < 0.3:
            return img
        n = int(math.ceil(length)) * 2 + 1
        k = np.zeros((n, n), np.float32)
        c = n // 2
        steps = max(int(math.ceil(length * 4)), 2)
        for f in np.linspace(-0.5, 0.5, steps):
            k[int(round(c + f * dv)), int(round(c + f * du))] += 1.0
        k /= k.sum()
        return cv2.filter2D(img, -1, k, borderType=cv2.BORDER_REPLICATE)

    def _sensor(self, img: np.ndarray) -> np.ndarray:
        """Irradiance -> pixel values: shot and read noise, quantisation, saturation."""
        cam = self.true_head.camera
        noise = self.noise
        maxv = cam.max_value
        if math.isfinite(noise.full_well_e):
            electrons = np.maximum(img, 0.0) * np.float32(noise.full_well_e)
            sigma = np.sqrt(electrons + np.float32(noise.read_noise_e**2))
            electrons = electrons + sigma * self.rng.standard_normal(img.shape, dtype=np.float32)
            dn = electrons * np.float32(maxv / noise.full_well_e)
        else:
            dn = img * np.float32(maxv)
        if noise.effective_bits is not None and noise.effective_bits < cam.bit_depth:
            step = np.float32(1 << (cam.bit_depth - noise.effective_bits))
            dn = np.floor(dn / step) * step
        out = np.clip(np.rint(dn), 0, maxv)
        return out.astype(cam.dtype)


@dataclass(frozen=True)
class _Rivet:
    """A flush countersunk rivet head in view: a disc a few hundredths of a mm
    proud (shaved), of slightly darker paint, with a dark ring at its rim."""

    cx: float
    cy: float
    r: float
    window: tuple[slice, slice]
    fp: float
    proud_mm: float = 0.03

    def shade(self, px2, py2, albedo2) -> None:
        win = self.window
        rho = np.hypot(px2[win] - np.float32(self.cx), py2[win] - np.float32(self.cy))
        width = np.float32(max(0.08, 0.5 * self.fp))
        ring = np.exp(np.float32(-0.5) * ((rho - np.float32(self.r)) / width) ** 2)
        disc = np.where(rho < np.float32(self.r), np.float32(0.92), np.float32(1.0))
        albedo2[win] *= (np.float32(1.0) - np.float32(0.55) * ring) * disc

    def height(self, px, py) -> np.ndarray:
        rho2 = (px - np.float32(self.cx)) ** 2 + (py - np.float32(self.cy)) ** 2
        r2 = np.float32(self.r * self.r)
        return np.where(rho2 < r2, np.float32(self.proud_mm) * (np.float32(1.0) - rho2 / r2), np.float32(0.0))


def render(world: World, head: SensorHead, pose: Pose2, *, noise: str = "realistic", seed: int | None = 0,
           motion: Motion | None = None) -> np.ndarray:
    """One frame (a convenience over :class:`Renderer`)."""
    return Renderer(world, head, noise, seed).render(pose, motion=motion)
