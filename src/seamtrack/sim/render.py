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
from dataclasses import dataclass, replace
from functools import lru_cache

import cv2
import numpy as np
from scipy import ndimage

from seamtrack.geometry import Pose2, Rigid3
from seamtrack.messages.commands import Twist
from seamtrack.sensor.model import PinholeCamera, SensorHead
from seamtrack.sim.noise import NoiseProfile, RandomizedProfile, head_speckle, perturb_head, realize
from seamtrack.sim.scene import clutter_albedo, speckle_field
from seamtrack.sim.world import World

__all__ = ["Motion", "Renderer", "render"]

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
def _camera_rays(camera: PinholeCamera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit rays of every pixel centre in the camera frame, as three (H*W,) float32 arrays."""
    rays = camera.rays(camera.pixel_grid()).reshape(-1, 3)
    return tuple(np.ascontiguousarray(rays[:, i], dtype=np.float32) for i in range(3))


@lru_cache(maxsize=8)
def _vignetting(camera: PinholeCamera, strength: float) -> np.ndarray:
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
        for l, p in zip(lam, ph, strict=True):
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

    def __init__(
        self,
        world: World,
        head: SensorHead,
        noise: str | NoiseProfile | RandomizedProfile = "realistic",
        seed: int | None = 0,
        *,
        true_head: SensorHead | None = None,
    ) -> None:
        self.world = world
        self.noise = realize(noise, seed)
        self.calibrated_head = head
        self.true_head = true_head if true_head is not None else perturb_head(head, self.noise, seed)
        self.rng = np.random.default_rng(None if seed is None else [seed, 0x4E0D])
        cam = self.true_head.camera
        self._rays = _camera_rays(cam)
        self._vignette = _vignetting(cam, self.noise.vignetting) if self.noise.vignetting > 0 else None
        self._texture = _texture(world.skin.texture_seed, world.skin.texture)
        self._ripples = {l.name: _ripple(self.rng, self.noise.power_ripple) for l in self.true_head.lasers}
        self._seed = 0 if seed is None else int(seed)
        ang = self.rng.uniform(0.0, 2.0 * math.pi)
        self._gradient = (math.cos(ang), math.sin(ang))
        self._speckle = {}
        for k, l in enumerate(self.true_head.lasers):
            opt = head_speckle(self.true_head, l, self.noise.stripe_width_mm)
            self._speckle[l.name] = (opt, self.noise.speckle_contrast(self.true_head, l), k)
        self.travel_mm = 0.0  # how far the skin has moved under the sensor (speckle renews with it)
        # exposure control (camera.set_exposure): the exposure relative to the
        # head's exposure_s, and the laser's relative power (full power: 1)
        self.exposure_gain = 1.0
        self.laser_gain = 1.0
        self._last_centre: np.ndarray | None = None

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
        (integrated over its footprint ``fp`` across the edge) at points (px, py),
        and the signed distance to the seam and the gap's width there (inf and
        0 away from a seam).

        With ``edges_only`` the work is limited to points near a seam (far
        from one the height is left at 0: only the edges' shading and the
        gap are wanted then).
        """
        world = self.world
        fld = world.seam_field(px, py, near=near)
        h = np.zeros(px.shape, np.float32)
        shade = np.ones(px.shape, np.float32)
        gap = np.zeros(px.shape, np.float32)
        dist = np.full(px.shape, np.inf, np.float32)
        width = np.zeros(px.shape, np.float32)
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
            dist[idx], width[idx] = d, g
        return h, shade, gap, dist, width

    def render(self, pose: Pose2, *, motion: Motion | None = None) -> np.ndarray:
        """The camera frame at a robot pose (world frame), as uint8/uint16 pixels.

        Successive calls are successive frames: the skin's travel under the
        sensor between them renews the speckle (the same pose twice: the same
        pattern)."""
        self._advance(pose)
        img = self.irradiance(pose, motion=motion)
        return self._sensor(img)

    def _advance(self, pose: Pose2) -> None:
        """Add the travel of the skin under the image centre since the last frame."""
        c = self.world.skin.base_frame(pose).apply(np.array([self.true_head.image_centre_x_mm, 0.0, 0.0]))
        if self._last_centre is not None:
            self.travel_mm += float(np.linalg.norm(c - self._last_centre))
        self._last_centre = c

    def _band_margin(self) -> float:
        """How far (mm) from a sheet's nominal trace its light can land: the
        largest height offset on the skin, through the sheet's lean."""
        hmax = (
            max((0.5 * max(abs(s.flush.min), abs(s.flush.max)) + s.edge.width for s in self.world.seams), default=0.0)
            + 0.05
        )
        tilt = max(abs(l.tilt) for l in self.true_head.lasers)
        if self.noise.floor_reflectance > 0 and self.world.seams:  # the floor's stripe, D tan(tilt) along
            hmax = max(hmax, self.noise.groove_depth_mm)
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

        # ambient view: paint texture and clutter, panel edges' shading, the groove
        _, shade, gap_frac, _, gap_w = self._heights(px, py, near, fp, edges_only=True)
        tu = (px / np.float32(_TEXEL_MM)).reshape(H, W) % np.float32(_TILE)
        tv = (py / np.float32(_TEXEL_MM)).reshape(H, W) % np.float32(_TILE)
        albedo = cv2.remap(self._texture, tu, tv, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP).reshape(-1)
        albedo *= np.float32(skin.albedo * noise.paint)
        clutter = clutter_albedo(
            px, py, near, seed=self._seed, ink=noise.ink_lines, scratches=noise.scratches, footprint_mm=float(fp)
        )
        if clutter is not None:
            albedo *= clutter
        x0, y0, x1, y1 = skin.extent
        if not (near[0] >= x0 and near[1] >= y0 and near[2] <= x1 and near[3] <= y1):
            albedo = np.where(skin.inside(px, py), albedo, np.float32(_FLOOR))
        rivets = self._rivets_in_view(T_wc, near, fp)
        for rv in rivets:
            rv.shade(px.reshape(H, W), py.reshape(H, W), albedo.reshape(H, W))
        # the groove's floor, D down, sees the hangar's light through the opening:
        # the view factor of a slot of width g from its floor, sin(atan(g / 2D))
        half_g = np.float32(0.5) * gap_w
        D = np.float32(max(noise.groove_depth_mm, 1e-3))
        floor_amb = np.float32(noise.floor_reflectance) * half_g / np.sqrt(half_g * half_g + D * D)
        img = np.float32(noise.ambient) * self._ambient_field() * albedo * (shade + floor_amb * gap_frac)

        # laser sheets, on the height field near each sheet
        margin = np.float32(self._band_margin())
        laser_img = np.zeros(H * W, np.float32)
        speckle = np.ones(H * W, np.float32)
        for las in head.lasers:
            las_p = replace(las, edge_falloff=noise.rolloff) if noise.rolloff is not None else las
            n_w = T_wb.rotate(las.normal).astype(np.float32)
            prop_w = T_wb.rotate(np.cross(las.along, las.normal)).astype(np.float32)  # the light's travel
            off_w = np.float32(las.offset + float(n_w @ T_wb.t))
            half_w = 0.5 * noise.stripe_width_mm if noise.stripe_width_mm is not None else 2.0 * las.sigma_mm
            dist0 = px * n_w[0] + py * n_w[1] + pz * n_w[2] - off_w
            idx = np.flatnonzero(np.abs(dist0) < np.float32(4 * _HALO_SIGMA_MM + 2 * half_w) + margin)
            if idx.size == 0:
                continue
            bdx, bdy, bdz = dx[idx], dy[idx], dz[idx]
            bx, by = px[idx], py[idx]
            for _ in range(2):
                hh, sb_shade, sb_gap, sb_d, sb_g = self._heights(bx, by, near, fp)
                for rv in rivets:
                    hh += rv.height(bx, by)
                sb = self._intersect(ox, oy, oz, bdx, bdy, bdz, hh)
                bx, by = ox + sb * bdx, oy + sb * bdy
            bz = oz + sb * bdz
            dist = bx * n_w[0] + by * n_w[1] + bz * n_w[2] - off_w
            y_w = T_wb.rotate(las.along).astype(np.float32)
            t = T_wb.t.astype(np.float32)
            yb = (bx - t[0]) * y_w[0] + (by - t[1]) * y_w[1] + (bz - t[2]) * y_w[2]
            power = las_p.power(yb).astype(np.float32) * self._ripples[las.name](yb)
            # the gap takes the laser light (the paint's albedo, not the ambient-darkened image)
            lit = np.float32(noise.laser * math.cos(las.tilt)) * power * albedo[idx]
            light = lit * self._line_profile(dist, half_w) * sb_shade
            near_seam = np.flatnonzero(np.isfinite(sb_d) & ((sb_shade < 0.999) | (sb_gap > 0)))
            if near_seam.size:
                n_s = self._seam_normals(bx[near_seam], by[near_seam], near)
                if noise.gloss > 0:
                    e = near_seam[sb_gap[near_seam] < 1.0]
                    ne = n_s[:, sb_gap[near_seam] < 1.0]
                    light[e] += (
                        lit[e]
                        * self._line_profile(dist[e], half_w)
                        * self._glint(sb_shade[e], sb_d[e], ne, prop_w, ox - bx[e], oy - by[e], oz - bz[e])
                    )
                if noise.floor_reflectance > 0:
                    g = near_seam[sb_gap[near_seam] > 0]
                    ng = n_s[:, sb_gap[near_seam] > 0]
                    light[g] += (
                        lit[g]
                        * sb_gap[g]
                        * np.float32(noise.floor_reflectance)
                        * self._floor_light(
                            bx[g],
                            by[g],
                            bz[g],
                            bdx[g],
                            bdy[g],
                            bdz[g],
                            sb_d[g],
                            sb_g[g],
                            ng,
                            n_w,
                            off_w,
                            prop_w,
                            half_w,
                        )
                    )
            laser_img[idx] += light
            opt, contrast, k = self._speckle[las.name]
            if contrast > 0:
                speckle[idx] = speckle_field(
                    px[idx],
                    py[idx],
                    grain_mm=opt.grain_mm,
                    contrast=contrast,
                    travel_mm=self.travel_mm,
                    decorrelation_mm=opt.decorrelation_mm,
                    key=self._seed * 16 + k,
                )

        img = img.reshape(H, W)
        laser_img = laser_img.reshape(H, W)
        if self._vignette is not None:
            img *= self._vignette
            laser_img *= self._vignette
        if noise.psf_px > 0:
            img = cv2.GaussianBlur(img, (0, 0), noise.psf_px)
            laser_img = cv2.GaussianBlur(laser_img, (0, 0), noise.psf_px)
        # the speckle is the coherent image's own structure, the aperture's
        # averaging already in its grain: it multiplies the laser's image after the blur
        img += laser_img * speckle.reshape(H, W) * np.float32(self.laser_gain)
        if self.exposure_gain != 1.0:
            img *= np.float32(self.exposure_gain)
        if motion is not None and noise.motion_blur:
            img = self._motion_blur(img, pose, motion)
        return img

    def _ambient_field(self) -> np.ndarray:
        """The hangar light's relative level over the image (H*W,): a linear
        gradient reaching +-``ambient_gradient`` at the image's corners."""
        g = self.noise.ambient_gradient
        cam = self.true_head.camera
        if g <= 0:
            return np.float32(1.0)
        key = (g, self._gradient)
        if getattr(self, "_amb_key", None) != key:
            c, s_ = self._gradient
            u, v = np.meshgrid(
                (np.arange(cam.width) - cam.cx) / (0.5 * cam.width),
                (np.arange(cam.height) - cam.cy) / (0.5 * cam.height),
            )
            f = 1.0 + g * (c * u + s_ * v) / (abs(c) + abs(s_))
            self._amb = np.maximum(f, 0.0).astype(np.float32).reshape(-1)
            self._amb_key = key
        return self._amb

    def _line_profile(self, dist: np.ndarray, half_w: float) -> np.ndarray:
        """The laser line across itself at signed distance ``dist`` (mm) from the
        sheet's centre: its shape with 1/e^2 half width ``half_w``, plus the
        paint's sub-surface halo."""
        noise = self.noise
        w = np.float32(half_w)
        if noise.stripe_shape == "skewed":
            w = np.where(dist < 0, w * np.float32(1.0 - noise.stripe_skew), w * np.float32(1.0 + noise.stripe_skew))
        r2 = (dist / w) ** 2
        core = np.exp(np.float32(-2.0) * (r2 * r2 if noise.stripe_shape == "tophat" else r2))
        return core + np.float32(_HALO) * np.exp(np.float32(-0.5 / _HALO_SIGMA_MM**2) * dist * dist)

    def _seam_normals(self, x: np.ndarray, y: np.ndarray, near) -> np.ndarray:
        """Unit in-plane normals (2, N) of the nearest seam at points (towards
        growing signed distance), from the distance field's gradient."""
        eps = np.float32(0.01)
        f = self.world.seam_field
        d0 = f(x, y, near=near).distance
        gx = f(x + eps, y, near=near).distance - d0
        gy = f(x, y + eps, near=near).distance - d0
        n = np.hypot(gx, gy)
        n = np.where(n > 0, n, 1.0)
        return np.stack([gx / n, gy / n]).astype(np.float32)

    def _glint(self, shade, d, n_s, prop, vx, vy, vz) -> np.ndarray:
        """Specular lobe of a glossy edge (times the diffuse light): the surface
        leans into the gap by arccos(shade); the light's mirror direction against
        the view to the camera (vx, vy, vz), cos^n, ``gloss`` at its peak."""
        noise = self.noise
        sin_a = np.sqrt(np.maximum(1.0 - np.minimum(shade, 1.0) ** 2, 0.0))
        lean = -np.sign(d)  # the edge falls away towards the gap's centre
        nx, ny, nz = sin_a * lean * n_s[0], sin_a * lean * n_s[1], np.minimum(shade, 1.0)
        pdn = prop[0] * nx + prop[1] * ny + prop[2] * nz
        rx, ry, rz = prop[0] - 2 * pdn * nx, prop[1] - 2 * pdn * ny, prop[2] - 2 * pdn * nz
        vn = np.sqrt(vx * vx + vy * vy + vz * vz)
        c = np.maximum((rx * vx + ry * vy + rz * vz) / vn, 0.0)
        return np.float32(noise.gloss) * c ** np.float32(noise.gloss_exponent)

    def _floor_light(self, x, y, z, rdx, rdy, rdz, d, g, n_s, n_w, off_w, prop, half_w) -> np.ndarray:
        """Laser light on the groove's floor, D below the skin, seen through the
        opening (relative to the paint's, before the floor's reflectance): the
        camera's ray goes on down to the floor; the point is seen if it lies
        within the gap's walls, lit if the sheet's light reaches it past the
        edge (traced back up to the skin along the light's travel), with the
        sheet's profile at the floor point."""
        D = np.float32(self.noise.groove_depth_mm)
        lam = D / np.maximum(np.abs(rdz), 1e-3)
        qx, qy, qz = x + lam * rdx, y + lam * rdy, z - D
        d_q = d + lam * (rdx * n_s[0] + rdy * n_s[1])
        back = D / max(abs(float(prop[2])), 1e-3)
        d_top = d_q - back * (prop[0] * n_s[0] + prop[1] * n_s[1])
        half = np.float32(0.5) * g
        ok = (np.abs(d_q) < half) & (np.abs(d_top) < half)
        dist_q = qx * n_w[0] + qy * n_w[1] + qz * n_w[2] - off_w
        return np.where(ok, self._line_profile(dist_q, half_w), np.float32(0.0))

    def _rivets_in_view(self, T_wc: Rigid3, near, fp) -> list[_Rivet]:
        centres = self.world.rivet_centres
        if len(centres) == 0:
            return []
        radius = self.world.rivet_radius
        sel = (
            (centres[:, 0] > near[0] - radius - 1)
            & (centres[:, 0] < near[2] + radius + 1)
            & (centres[:, 1] > near[1] - radius - 1)
            & (centres[:, 1] < near[3] + radius + 1)
        )
        if not sel.any():
            return []
        cam = self.true_head.camera
        c3 = np.column_stack([centres[sel], self.world.skin.height(centres[sel, 0], centres[sel, 1])])
        uv = cam.project(T_wc.inverse().apply(c3))
        out = []
        for (u, v), (cx, cy), r in zip(uv, centres[sel], radius[sel], strict=True):
            half = int(math.ceil((r + 1.0) / float(fp) * 1.1)) + 2
            u0, u1 = max(int(u) - half, 0), min(int(u) + half + 1, cam.width)
            v0, v1 = max(int(v) - half, 0), min(int(v) + half + 1, cam.height)
            if u0 < u1 and v0 < v1:
                out.append(_Rivet(float(cx), float(cy), float(r), (slice(v0, v1), slice(u0, u1)), float(fp)))
        return out

    def _motion_blur(self, img, pose: Pose2, motion: Motion):
        """Blur along the image motion of the patch centre during the exposure."""
        head = self.true_head
        t = head.camera.exposure_s * self.exposure_gain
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

    def optics(self, img: np.ndarray) -> np.ndarray:
        """What the lens does to a sharp irradiance image (H, W): vignetting, then its blur
        (for scenes drawn outside :meth:`irradiance`, e.g. calibration targets)."""
        img = np.asarray(img, np.float32)
        if self._vignette is not None:
            img = img * self._vignette
        if self.noise.psf_px > 0:
            img = cv2.GaussianBlur(img, (0, 0), self.noise.psf_px)
        return img

    def expose(self, img: np.ndarray) -> np.ndarray:
        """Irradiance after the optics (H, W) -> the camera's pixels, with this profile's sensor noise."""
        return self._sensor(np.asarray(img, np.float32))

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


def render(
    world: World,
    head: SensorHead,
    pose: Pose2,
    *,
    noise: str = "realistic",
    seed: int | None = 0,
    motion: Motion | None = None,
) -> np.ndarray:
    """One frame (a convenience over :class:`Renderer`)."""
    return Renderer(world, head, noise, seed).render(pose, motion=motion)
