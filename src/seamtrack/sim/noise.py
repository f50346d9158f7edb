"""Noise profiles of the simulated camera and sensor head (DESIGN.md section 6).

Every figure here is a property of the simulated *world and hardware*, not a
knob to make a method look good. Where a figure comes from, it says so.

- ``ideal``: no noise, no calibration error, no speckle, no motion blur.
- ``realistic``: what a careful build of the reference head on painted
  aluminium under hangar lighting gives.
- ``harsh``: a worse day: stronger ambient light, more speckle, a laser that
  saturates, more sensor noise, a longer exposure and a looser calibration.
- ``randomized``: a family: each run (seed) draws its scene and head
  (:class:`RandomizedProfile`), per frame only the per-frame noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from seamtrack.geometry import Rigid3, rotation_xyz
from seamtrack.sensor.model import LaserPlane, SensorHead
from seamtrack.sensor.uncertainty import HeadUncertainty

__all__ = [
    "NoiseProfile",
    "RandomizedProfile",
    "PROFILES",
    "profile",
    "realize",
    "perturb_head",
    "SpeckleOptics",
    "speckle_optics",
    "head_speckle",
    "STRIPE_SHAPES",
]


# --- speckle from the optics ---------------------------------------------------
#
# A laser line on painted metal is seen through the camera's lens as
# *subjective* (image-plane) speckle: every resolution cell of the lens on the
# skin holds many scatterers (pigment, the paint's rough surface), whose
# coherent fields add with random phases. On the sensor the speckle grain's
# diameter is set by the lens's effective f-number (Goodman, "Speckle
# Phenomena in Optics", 2007, ch. 5; Dorsch, Häusler & Herrmann, Appl. Opt. 33,
# 1994, for triangulation sensors):
#
#     d_s = 1.22 * lambda * (1 + M) * N          (on the sensor)
#
# with M the magnification (pixel pitch / pixel footprint on the skin) and N
# the f-number; on the skin it is d_s / M. Fully developed speckle has
# contrast 1 (intensity exponentially distributed); a pixel of side L
# integrates M_1 = [ (1/x) erf(sqrt(pi) x) - (1 - exp(-pi x^2)) / (pi x^2) ]^-1
# independent cells along each axis (x = L / d_s; Goodman eq. 4.130 for a
# Gaussian-shaped correlation area), M_1^2 in all, and matt paint, a volume
# scatterer, depolarises the light, which adds two independent patterns: the
# contrast is 1 / sqrt(2 M_1^2). The aperture's averaging is in d_s itself
# (a smaller f-number, a finer grain, more grains per pixel). The lens's blur
# must not be applied to it again: in the renderer the speckle multiplies the
# laser's image after the optics' blur.
#
# The pattern belongs to the lit skin and the optics: it is a function of the
# skin coordinates (it moves with the skin in the image) and decorrelates as the
# skin moves under the sensor, because the laser's illumination (fixed to the
# head) then lights other scatterers of each resolution cell; a new pattern
# about every sheet-width of travel (the lit strip's width, or the
# resolution cell, whichever is larger). It is frozen while the robot stands
# still: it is never redrawn per frame.


@dataclass(frozen=True)
class SpeckleOptics:
    """Speckle of a laser line imaged by a lens onto a pixelated sensor.

    Attributes
    ----------
    grain_um : float
        Speckle diameter on the sensor, 1.22 lambda (1 + M) N (um).
    grain_mm : float
        The same on the skin (mm).
    cells_per_pixel : float
        Independent speckle cells a pixel integrates (both polarisations).
    contrast : float
        std / mean of a pixel's laser intensity after pixel and aperture averaging.
    decorrelation_mm : float
        Travel of the skin under the sensor over which the pattern renews (mm).
    """

    grain_um: float
    grain_mm: float
    cells_per_pixel: float
    contrast: float
    decorrelation_mm: float


def _cells_1d(x: float) -> float:
    """Independent speckle cells along one axis of a pixel x grain diameters wide (>= 1)."""
    if x <= 1e-6:
        return 1.0
    inv = math.erf(math.sqrt(math.pi) * x) / x - (1.0 - math.exp(-math.pi * x * x)) / (math.pi * x * x)
    return max(1.0 / inv, 1.0)


def speckle_optics(
    wavelength_nm: float,
    f_number: float,
    magnification: float,
    pixel_um: float,
    *,
    sheet_width_mm: float = 0.5,
    depolarised: bool = True,
) -> SpeckleOptics:
    """Speckle grain and contrast from the optics (see the derivation above).

    Parameters
    ----------
    wavelength_nm : float
        The laser's wavelength.
    f_number : float
        The lens's working f-number.
    magnification : float
        Image / object size (pixel pitch over the pixel's footprint on the skin).
    pixel_um : float
        Pixel pitch.
    sheet_width_mm : float
        The lit strip's width on the skin (1/e^2), for the decorrelation length.
    depolarised : bool
        The surface depolarises (matt paint: yes), adding two independent patterns.
    """
    if not (wavelength_nm > 0 and f_number > 0 and magnification > 0 and pixel_um > 0):
        raise ValueError("speckle optics need a positive wavelength, f-number, magnification and pixel size")
    grain_um = 1.22 * wavelength_nm * 1e-3 * (1.0 + magnification) * f_number
    cells = _cells_1d(pixel_um / grain_um) ** 2 * (2.0 if depolarised else 1.0)
    grain_mm = grain_um / magnification * 1e-3
    return SpeckleOptics(
        grain_um,
        grain_mm,
        cells,
        1.0 / math.sqrt(cells),
        max(sheet_width_mm, grain_mm, pixel_um / magnification * 1e-3),
    )


def head_speckle(head: SensorHead, laser: LaserPlane, width_mm: float | None = None) -> SpeckleOptics:
    """The speckle of one laser of a head, from its wavelength and the camera's lens."""
    cam = head.camera
    mm_per_px = float(head.T_base_cam.t[2]) / cam.fx
    m = cam.pixel_um * 1e-3 / mm_per_px
    return speckle_optics(
        laser.wavelength_nm,
        cam.f_number,
        m,
        cam.pixel_um,
        sheet_width_mm=width_mm if width_mm is not None else 4.0 * laser.sigma_mm,
    )


STRIPE_SHAPES = ("gaussian", "tophat", "skewed")


@dataclass(frozen=True)
class NoiseProfile:
    """What a rendered frame suffers from: the scene's and the hardware's properties.

    Light levels are fractions of the camera's full scale on a surface of
    albedo 1: ``ambient`` for the diffuse hangar light, ``laser`` for the
    peak of a stripe.
    """

    name: str
    ambient: float = 0.45
    laser: float = 1.5
    # Speckle contrast after the pixel's and the aperture's averaging; None: from
    # the head's optics (wavelength, f-number, magnification, pixel pitch; see
    # speckle_optics), which is what a real head has.
    speckle: float | None = None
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
    # The hangar light's gradient over the image: the relative change from the
    # image centre to its corner (0.35: +-35 %), in a direction drawn per run.
    ambient_gradient: float = 0.1
    # The groove: its floor's reflectance as a fraction of the paint's (dark
    # primer, sealant: 5-30 %) and its depth below the panels (mm). The floor
    # and walls take laser and ambient light where the edges let it in.
    floor_reflectance: float = 0.1
    groove_depth_mm: float = 2.0
    # The laser line across itself: shape, 1/e^2 full width on the skin (None:
    # the head's thickness_mm taken as FWHM of a Gaussian), skew of the skewed
    # shape (the two halves' widths (1 -+ skew) times the mean), power roll-off
    # towards the line's ends (None: the head's edge_falloff).
    stripe_shape: str = "gaussian"
    stripe_width_mm: float | None = None
    stripe_skew: float = 0.0
    rolloff: float | None = None
    # Gloss: a specular lobe (cos^n of the angle between the mirror direction
    # and the view) whose peak is ``gloss`` times the diffuse part.
    gloss: float = 0.0
    gloss_exponent: float = 30.0
    # Clutter on the skin, per 100 x 100 mm: marker-ink lines and scratches.
    ink_lines: float = 0.0
    scratches: float = 0.0
    # The paint's albedo as a factor on the world's (dark primer ... gloss white).
    paint: float = 1.0

    def __post_init__(self) -> None:
        for name in (
            "ambient",
            "laser",
            "power_ripple",
            "read_noise_e",
            "vignetting",
            "psf_px",
            "calib_mm",
            "calib_deg",
            "ambient_gradient",
            "floor_reflectance",
            "groove_depth_mm",
            "gloss",
            "ink_lines",
            "scratches",
            "stripe_skew",
        ):
            if getattr(self, name) < 0:
                raise ValueError(f"noise {name} must not be negative")
        if self.speckle is not None and not 0.0 <= self.speckle <= 1.5:
            raise ValueError("noise speckle (contrast) must be between 0 and 1.5")
        if self.stripe_shape not in STRIPE_SHAPES:
            raise ValueError(f"noise stripe_shape must be one of {', '.join(STRIPE_SHAPES)}")
        if self.stripe_width_mm is not None and not self.stripe_width_mm > 0:
            raise ValueError("noise stripe_width_mm must be positive")
        if not self.stripe_skew < 0.9:
            raise ValueError("noise stripe_skew must be below 0.9")
        if not self.paint > 0:
            raise ValueError("noise paint must be positive")

    @property
    def noiseless(self) -> bool:
        return self.name == "ideal"

    def speckle_contrast(self, head: SensorHead, laser: LaserPlane) -> float:
        """The speckle contrast this profile renders for one laser of a head."""
        if self.speckle is not None:
            return float(self.speckle)
        return head_speckle(head, laser, self.stripe_width_mm).contrast


@dataclass(frozen=True)
class RandomizedProfile:
    """A family of scenes and heads: each run (seed) draws one :class:`NoiseProfile`.

    What is drawn per run is what a run keeps (the paint, the light, the
    groove, the laser line, the clutter); per frame there is only the noise
    that is per frame (shot and read noise; speckle renews as the skin moves).
    Every range is at least as wide as issue 13 asks for.
    """

    name: str = "randomized"
    speckle: tuple[float, float] = (0.2, 1.0)
    ambient_dn: tuple[float, float] = (0.0, 300.0)  # on the paint, in 10-bit DN
    p_no_ambient: float = 0.2  # shrouded heads / band-pass filters: ambient <= 5 DN
    ambient_gradient: tuple[float, float] = (0.0, 0.35)
    floor_reflectance: tuple[float, float] = (0.0, 0.3)
    groove_depth_mm: tuple[float, float] = (1.0, 3.0)
    p_sealant: float = 0.25  # sealant fills the groove: shallow (0.2-0.8 mm) floor
    stripe_width_mm: tuple[float, float] = (0.2, 0.7)  # 1/e^2 full width
    laser_peak_dn: tuple[float, float] = (300.0, 1000.0)  # on the paint, 10-bit DN
    gloss: tuple[float, float] = (0.0, 1.0)
    rolloff: tuple[float, float] = (0.1, 0.6)
    power_ripple: tuple[float, float] = (0.02, 0.12)
    ink_lines: tuple[float, float] = (0.0, 3.0)
    scratches: tuple[float, float] = (0.0, 6.0)
    read_noise_e: tuple[float, float] = (2.0, 8.0)
    psf_px: tuple[float, float] = (0.4, 0.9)

    def draw(self, seed: int | None) -> NoiseProfile:
        """The run's scene and head properties, drawn from ``seed``."""
        rng = np.random.default_rng(None if seed is None else [seed, 0x5A4D])
        u = lambda r: float(rng.uniform(*r))  # noqa: E731
        albedo = 0.55  # the worlds' nominal paint: light levels are set on it
        full = 1023.0
        amb = 0.0 if rng.random() < self.p_no_ambient else u(self.ambient_dn)
        if amb <= 5.0:
            amb = u((0.0, 5.0))
        sealed = rng.random() < self.p_sealant
        width = u(self.stripe_width_mm)
        shape = str(rng.choice(STRIPE_SHAPES))
        # the stripe's peak after the optics' blur: a Gaussian of 1/e^2 width w
        # (sigma w / 4) blurred by the psf keeps sigma / sqrt(sigma^2 + psf^2)
        psf = u(self.psf_px)
        mm_per_px = 0.147
        sig_px = width / 4.0 / mm_per_px
        keep = sig_px / math.sqrt(sig_px * sig_px + psf * psf)
        laser = u(self.laser_peak_dn) / (full * albedo * math.cos(math.radians(30.0)) * keep)
        return NoiseProfile(
            name=self.name,
            ambient=amb / (full * albedo),
            laser=laser,
            speckle=u(self.speckle),
            power_ripple=u(self.power_ripple),
            read_noise_e=u(self.read_noise_e),
            psf_px=psf,
            ambient_gradient=u(self.ambient_gradient),
            floor_reflectance=u((0.1, 0.3)) if sealed else u(self.floor_reflectance),
            groove_depth_mm=u((0.2, 0.8)) if sealed else u(self.groove_depth_mm),
            stripe_shape=shape,
            stripe_width_mm=width,
            stripe_skew=u((0.15, 0.5)) if shape == "skewed" else 0.0,
            rolloff=u(self.rolloff),
            gloss=u(self.gloss),
            ink_lines=u(self.ink_lines),
            scratches=u(self.scratches),
        )


PROFILES: dict[str, NoiseProfile | RandomizedProfile] = {
    "ideal": NoiseProfile(
        "ideal",
        speckle=0.0,
        power_ripple=0.0,
        read_noise_e=0.0,
        vignetting=0.0,
        motion_blur=False,
        calib_mm=0.0,
        calib_deg=0.0,
        calib_focal_frac=0.0,
        calib_dist=0.0,
        full_well_e=math.inf,
        ambient_gradient=0.0,
        floor_reflectance=0.0,
    ),
    # speckle from the optics of the head (reference head: 660 nm, f/5.6, 5.5 um
    # pixels at 0.147 mm on the skin: grain 4.7 um, contrast ~0.44); a groove
    # floor of dark primer 2 mm down; a little gloss. No marker ink or scratches:
    # the vision does not yet hold against them (issue 13; randomized and harsh have them).
    "realistic": NoiseProfile("realistic", gloss=0.2),
    "harsh": NoiseProfile(
        "harsh",
        ambient=0.8,
        laser=2.6,
        speckle=0.7,
        power_ripple=0.15,
        read_noise_e=12.0,
        vignetting=0.4,
        psf_px=0.9,
        calib_mm=0.1,
        calib_deg=0.06,
        calib_focal_frac=0.0008,
        calib_dist=0.002,
        effective_bits=8,
        ambient_gradient=0.3,
        floor_reflectance=0.2,
        gloss=0.6,
        ink_lines=2.0,
        scratches=4.0,
    ),
    "randomized": RandomizedProfile(),
}


def profile(name: str | NoiseProfile | RandomizedProfile) -> NoiseProfile | RandomizedProfile:
    """Look up a noise profile by name."""
    if isinstance(name, (NoiseProfile, RandomizedProfile)):
        return name
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(f"unknown noise profile {name!r} (choose from {', '.join(PROFILES)})") from None


def realize(name: str | NoiseProfile | RandomizedProfile, seed: int | None) -> NoiseProfile:
    """The concrete profile of one run: a family's draw for ``seed``, else the profile itself."""
    p = profile(name)
    return p.draw(seed) if isinstance(p, RandomizedProfile) else p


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
    dist = tuple(d + noise.calib_dist * rng.standard_normal() * (1.0 if i < 2 else 0.1) for i, d in enumerate(cam.dist))
    camera = replace(cam, fx=cam.fx * f, fy=cam.fy * f, dist=dist)
    tilt = mm / height
    dR = rotation_xyz(tilt * rng.standard_normal(), tilt * rng.standard_normal(), rad * rng.standard_normal())
    T = Rigid3(dR @ head.T_base_cam.R, head.T_base_cam.t + mm * rng.standard_normal(3))
    lasers = tuple(
        replace(
            l,
            x_mm=l.x_mm + 0.5 * mm * rng.standard_normal(),
            tilt=l.tilt + rad * rng.standard_normal(),
            yaw=l.yaw + rad * rng.standard_normal(),
        )
        for l in head.lasers
    )
    return replace(head, camera=camera, T_base_cam=T, lasers=lasers)


def calibration_uncertainty(head: SensorHead, noise: NoiseProfile) -> HeadUncertainty:
    """What :func:`perturb_head` draws, stated as a calibrated head file's ``[uncertainty]``
    table (head-file names and units, with the covariance: the focal lengths move
    together): the uncertainty a calibration that leaves these residuals would state."""
    mm, deg = noise.calib_mm, noise.calib_deg
    height = max(float(head.T_base_cam.t[2]), 1.0)
    tilt_deg = math.degrees(mm / height)
    cam = head.camera
    std: dict[str, float] = {"camera.fx": cam.fx * noise.calib_focal_frac, "camera.fy": cam.fy * noise.calib_focal_frac}
    std.update({f"camera.dist[{i}]": noise.calib_dist * (1.0 if i < 2 else 0.1) for i in range(len(cam.dist))})
    std.update(
        {
            "mount.x_mm": mm,
            "mount.y_mm": mm,
            "mount.z_mm": mm,
            "mount.roll_deg": tilt_deg,
            "mount.pitch_deg": tilt_deg,
            "mount.yaw_deg": deg,
        }
    )
    for las in head.lasers:
        std.update(
            {f"laser.{las.name}.x_mm": 0.5 * mm, f"laser.{las.name}.tilt_deg": deg, f"laser.{las.name}.yaw_deg": deg}
        )
    names = tuple(std)
    sd = np.array([std[n] for n in names])
    cov = np.diag(sd**2)
    i, j = names.index("camera.fx"), names.index("camera.fy")
    cov[i, j] = cov[j, i] = sd[i] * sd[j]
    return HeadUncertainty(tuple(std.items()), names, tuple(tuple(float(v) for v in row) for row in cov))
