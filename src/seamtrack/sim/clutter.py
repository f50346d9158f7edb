"""Clutter in the camera's view: what must never be taken for a seam.

Image-space marks laid over a rendered frame's irradiance, before the
sensor's noise, so that they suffer the same shot and read noise as the rest
of the frame. Simulation only (the benchmark ``bench_fuzz.py`` and the tests
draw them; the vision never sees this module).

What a real run meets, and how it is drawn here:

- **reflections**: hangar lights and shiny tooling mirrored in the gloss of
  the paint, or a laser's stray light off a nearby part: bright lines of any
  direction, a pixel to a few wide, as bright as a stripe or brighter. They
  add light (they are not the paint's).
- **scratches**: a scratch through the paint shows bare aluminium (brighter
  under both lights) or a scuffed, matt groove (darker): thin (0.05-0.3 mm),
  long, any direction. They scale the paint's return, laser and ambient alike.
- **ink lines**: an inspector's marker line, 0.5-2 mm wide. Ink takes part of
  the light: ``ink`` 20-50 % (coloured markers under a red laser), ``dark-ink``
  50-95 % (black marker). A line across the stripe that takes more than about
  65 % of both lights (the vision's ``DARK_FRACTION``, 0.35, with speckle's
  margin) is, in one frame, a gap with no flush — nothing in a single image
  tells it from one: the benchmark reports ``dark-ink`` apart, as the limit
  it is, not as clutter the vision can refuse.
- **rivets**: in the world (``plain``), drawn by the renderer.

Pure functions over arrays; :func:`clutter_frame` joins them to a renderer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

__all__ = [
    "Mark",
    "draw_marks",
    "random_marks",
    "clutter_frame",
    "stripe_targets",
    "fuzz_frame",
    "KINDS",
    "FUZZ_KINDS",
    "DARK_INK",
]

KINDS = ("reflection", "scratch", "ink", "dark-ink")
FUZZ_KINDS = ("reflection-no-laser",) + KINDS
# Ink that takes more of the light than this comes near what no single frame
# can tell from a gap (the vision's DARK_FRACTION is 0.35 of the panel's light;
# speckle of contrast 0.15-0.3 spreads a dimmed stripe's floor by as much).
DARK_INK = 0.5
_SUPER = 4  # supersampling of the drawn lines


@dataclass(frozen=True)
class Mark:
    """One line in the image: from ``p0`` to ``p1`` (pixels, u v), ``width_px`` wide.

    ``kind`` ``"reflection"`` adds ``strength`` (fraction of full scale) of light;
    ``"scratch"`` and ``"ink"`` multiply the paint's return by ``1 + strength``
    (negative: darker).
    """

    kind: str
    p0: tuple[float, float]
    p1: tuple[float, float]
    width_px: float
    strength: float

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"mark kind must be one of {KINDS}, got {self.kind!r}")
        if not self.width_px > 0:
            raise ValueError("mark width_px must be positive")


def _coverage(shape: tuple[int, int], mark: Mark) -> np.ndarray:
    """Fraction of each pixel the line covers (anti-aliased, supersampled), float32."""
    h, w = shape
    layer = np.zeros((h * _SUPER, w * _SUPER), np.uint8)
    p0 = tuple(int(round((c + 0.5) * _SUPER)) for c in mark.p0)
    p1 = tuple(int(round((c + 0.5) * _SUPER)) for c in mark.p1)
    cv2.line(layer, p0, p1, 255, max(1, int(round(mark.width_px * _SUPER))), cv2.LINE_AA)
    return cv2.resize(layer.astype(np.float32) / 255.0, (w, h), interpolation=cv2.INTER_AREA)


def draw_marks(irradiance: np.ndarray, marks, *, psf_px: float = 0.6) -> np.ndarray:
    """The irradiance (H, W, fraction of full scale) with the marks laid over it.

    Reflections add light; scratches and ink scale the paint's return (the
    irradiance itself: laser and ambient light alike). Each mark is blurred
    by the optics (``psf_px``, Gaussian sigma) like the rest of the frame.
    """
    out = np.array(irradiance, dtype=np.float32, copy=True)
    for mk in marks:
        cov = _coverage(out.shape, mk)
        if psf_px > 0:
            cov = cv2.GaussianBlur(cov, (0, 0), psf_px)
        if mk.kind == "reflection":
            out += np.float32(mk.strength) * cov
        else:
            out *= np.float32(1.0) + np.float32(mk.strength) * cov
    return np.maximum(out, 0.0)


def _line_through(rng: np.random.Generator, point, angle: float, length: float):
    d = np.array([math.cos(angle), math.sin(angle)])
    p0 = np.asarray(point, float) - d * length * rng.uniform(0.0, 1.0)
    p1 = p0 + d * length
    return (float(p0[0]), float(p0[1])), (float(p1[0]), float(p1[1]))


def random_marks(
    rng: np.random.Generator, kind: str, shape: tuple[int, int], targets, mm_per_px: float, n: int
) -> list[Mark]:
    """``n`` marks of one kind, each through a point drawn from ``targets`` ((K, 2) pixels:
    where the stripes can lie), of random direction (half of them within ~6° of the rows,
    along the stripes, where they are most like one), length and width."""
    h, w = shape
    targets = np.asarray(targets, float)
    out = []
    for _ in range(n):
        pt = targets[rng.integers(len(targets))]
        angle = rng.normal(0.0, 0.1) if rng.random() < 0.5 else rng.uniform(-math.pi / 2, math.pi / 2)
        length = rng.uniform(10.0, 1.2 * w)
        p0, p1 = _line_through(rng, pt, angle, length)
        if kind == "reflection":
            width, strength = rng.uniform(0.8, 4.0), rng.uniform(0.15, 1.6)
        elif kind == "scratch":
            width = rng.uniform(0.05, 0.3) / mm_per_px
            strength = rng.uniform(0.3, 1.5) if rng.random() < 0.5 else -rng.uniform(0.2, 0.5)
        elif kind == "ink":
            width, strength = rng.uniform(0.5, 2.0) / mm_per_px, -rng.uniform(0.2, DARK_INK)
        else:
            width, strength = rng.uniform(0.5, 2.0) / mm_per_px, -rng.uniform(DARK_INK, 0.95)
        out.append(Mark(kind, p0, p1, float(width), float(strength)))
    return out


def clutter_frame(renderer, pose, marks) -> np.ndarray:
    """A rendered frame (camera pixels) at ``pose`` with ``marks`` laid over its irradiance,
    then the renderer's own sensor noise."""
    irr = renderer.irradiance(pose)
    irr = draw_marks(irr, marks, psf_px=renderer.noise.psf_px)
    return renderer._sensor(irr)


def stripe_targets(head) -> np.ndarray:
    """Pixels (K, 2) along each laser's stripe on the nominal skin: where clutter is most
    like a stripe, and where it is drawn through."""
    pts = []
    for las in head.lasers:
        y = np.linspace(-las.half_length_mm, las.half_length_mm, 64)
        pts.append(head.project_base(head.stripe_on_plane(las, y, 0.0)))
    return np.vstack(pts)


def fuzz_renderer(kind: str, seed: int, world, head, *, noise="realistic"):
    """The renderer for fuzz frames of one kind: ``reflection-no-laser`` has its lasers off.
    One renderer serves many frames (its noise runs on; a true head per renderer)."""
    from dataclasses import replace

    from seamtrack.sim.noise import profile
    from seamtrack.sim.render import Renderer

    if kind not in FUZZ_KINDS:
        raise ValueError(f"fuzz frame kind must be one of {FUZZ_KINDS}, got {kind!r}")
    prof = profile(noise)
    if kind == "reflection-no-laser":
        prof = replace(prof, laser=0.0)
    return Renderer(world, head, prof, seed=seed)


def fuzz_frame(kind: str, seed: int, renderer, *, max_marks: int = 6) -> np.ndarray:
    """One seeded clutter frame of seamless skin (the renderer's world should have no seam:
    ``plain``), anywhere on it, any heading, with 1-``max_marks`` marks of one kind
    (:data:`FUZZ_KINDS`):

    - ``"reflection-no-laser"``: the lasers off (:func:`fuzz_renderer`), bright lines
      through the stripes' bands;
    - ``"reflection"``, ``"scratch"``, ``"ink"``, ``"dark-ink"``: the lasers on, marks
      across and along the stripes.
    """
    from seamtrack.geometry import Pose2

    rng = np.random.default_rng([seed, 0xF022])
    world, head = renderer.world, renderer.calibrated_head
    x0, y0, x1, y1 = world.skin.extent
    reach = 150.0  # keep the camera's patch on the skin
    pose = Pose2(
        rng.uniform(x0 + reach, x1 - reach), rng.uniform(y0 + reach, y1 - reach), rng.uniform(-math.pi, math.pi)
    )
    cam = head.camera
    mm_per_px = float(head.T_base_cam.t[2]) / cam.fx
    mark_kind = "reflection" if kind == "reflection-no-laser" else kind
    marks = random_marks(
        rng, mark_kind, (cam.height, cam.width), stripe_targets(head), mm_per_px, int(rng.integers(1, max_marks + 1))
    )
    return clutter_frame(renderer, pose, marks)
