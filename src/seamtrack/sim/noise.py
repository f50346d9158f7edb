"""Noise profiles of the simulated camera and sensor head (DESIGN.md section 6).

Every figure here is a property of the simulated *world and hardware*, not a
knob to make a method look good. Where a figure comes from, it says so.

- ``ideal``: no noise, no calibration error, no speckle, no motion blur.
- ``realistic``: what a careful build of the reference head on painted
  aluminium under hangar lighting gives.
- ``harsh``: a worse day: stronger ambient light, more speckle, a laser that
  saturates, more sensor noise, a longer exposure and a looser calibration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from seamtrack.geometry import Rigid3, rotation_xyz
from seamtrack.sensor.model import SensorHead

__all__ = ["NoiseProfile", "PROFILES", "profile", "perturb_head"]


@dataclass(frozen=True)
class NoiseProfile:
    """What a rendered frame suffers from.

    Light levels are fractions of the camera's full scale on a surface of
    albedo 1: ``ambient`` for the diffuse hangar light, ``laser`` for the
    peak of a stripe.
    """

    name: str
    ambient: float = 0.45
    laser: float = 1.5
    # Multiplicative speckle of the laser light (contrast: std / mean). For a
    # laser line on painted metal imaged at f/8 the subjective speckle grain
    # is about 1.2 * lambda * N ~ 6 um, far below a 5.5 um pixel's integration
    # over the footprint, so what remains after integration is of the order
    # of 0.1-0.3 (measured speckle contrast of triangulation sensors, e.g.
    # Dorsch, Häusler & Herrmann, Appl. Opt. 33 (1994)).
    speckle: float = 0.15
    # Slow unevenness of laser power along the stripe (std of a smooth field).
    power_ripple: float = 0.06
    # Camera: full-well capacity (electrons) and read noise (electrons), of a
    # typical global-shutter CMOS industrial camera (e.g. Sony IMX-class,
    # ~10 ke- full well, 2-5 e- read noise).
    full_well_e: float = 10000.0
    read_noise_e: float = 4.0
    # Relative illumination at the image corner (cos^4 law and lens vignetting).
    vignetting: float = 0.25
    # Optics blur (Gaussian sigma, pixels).
    psf_px: float = 0.6
    motion_blur: bool = True
    # Calibration residuals (1 sigma), DESIGN.md section 6: "of the order of
    # 0.1 mm and 0.05 deg" after a careful calibration (see perturb_head).
    calib_mm: float = 0.05
    calib_deg: float = 0.03
    calib_focal_frac: float = 0.0003
    calib_dist: float = 0.0005
    # Effective bits: the camera's bit depth unless lower (harsh: noisy ADC).
    effective_bits: int | None = None

    def __post_init__(self) -> None:
        for name in ("ambient", "laser", "speckle", "power_ripple", "read_noise_e", "vignetting",
                     "psf_px", "calib_mm", "calib_deg"):
            if getattr(self, name) < 0:
                raise ValueError(f"noise {name} must not be negative")

    @property
    def noiseless(self) -> bool:
        return self.name == "ideal"


PROFILES: dict[str, NoiseProfile] = {
    "ideal": NoiseProfile(
        "ideal", speckle=0.0, power_ripple=0.0, read_noise_e=0.0, vignetting=0.0, motion_blur=False,
        calib_mm=0.0, calib_deg=0.0, calib_focal_frac=0.0, calib_dist=0.0, full_well_e=math.inf,
    ),
    "realistic": NoiseProfile("realistic"),
    "harsh": NoiseProfile(
        "harsh", ambient=0.8, laser=2.6, speckle=0.3, power_ripple=0.15, read_noise_e=12.0,
        vignetting=0.4, psf_px=0.9, calib_mm=0.1, calib_deg=0.06, calib_focal_frac=0.0008,
        calib_dist=0.002, effective_bits=8,
    ),
}


def profile(name: str | NoiseProfile) -> NoiseProfile:
    """Look up a noise profile by name."""
    if isinstance(name, NoiseProfile):
        return name
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(f"unknown noise profile {name!r} (choose from {', '.join(PROFILES)})") from None


def perturb_head(head: SensorHead, noise: NoiseProfile, seed: int | None) -> SensorHead:
    """The TRUE head behind a calibrated one: the calibration's residual errors,
    drawn once per seed (the vision keeps using ``head`` itself).

    A calibration pins down where the camera maps the skin, not each
    parameter on its own (a shift of the principal point and a tilt of the
    camera look alike), so the residuals are drawn as what they do there:
    ``calib_mm`` of shift of the mapped skin along each axis from the
    camera's position and, as much again, from its tilt (``calib_mm`` over
    its height); ``calib_deg`` of rotation about the vertical; the lasers'
    sheets off by ``calib_mm / 2`` and ``calib_deg``; the focal length and
    distortion by what a target-based intrinsic calibration leaves.
    """
    if noise.calib_mm == 0 and noise.calib_deg == 0 and noise.calib_focal_frac == 0 and noise.calib_dist == 0:
        return head
    rng = np.random.default_rng(None if seed is None else [seed, 0xCA1B])
    mm, rad = noise.calib_mm, math.radians(noise.calib_deg)
    cam = head.camera
    height = max(float(head.T_base_cam.t[2]), 1.0)
    f = 1.0 + noise.calib_focal_frac * rng.standard_normal()
    dist = tuple(d + noise.calib_dist * rng.standard_normal() * (1.0 if i < 2 else 0.1)
                 for i, d in enumerate(cam.dist))
    camera = replace(cam, fx=cam.fx * f, fy=cam.fy * f, dist=dist)
    tilt = mm / height
    dR = rotation_xyz(tilt * rng.standard_normal(), tilt * rng.standard_normal(), rad * rng.standard_normal())
    T = Rigid3(dR @ head.T_base_cam.R, head.T_base_cam.t + mm * rng.standard_normal(3))
    lasers = tuple(
        replace(l, x_mm=l.x_mm + 0.5 * mm * rng.standard_normal(), tilt=l.tilt + rad * rng.standard_normal(),
                yaw=l.yaw + rad * rng.standard_normal())
        for l in head.lasers
    )
    return replace(head, camera=camera, T_base_cam=T, lasers=lasers)
