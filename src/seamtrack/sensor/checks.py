"""Whole-head checks: a sensor head the vision can measure with, as a whole.

Each field of a head file can be in range while the head as a whole is
absurd (a principal point 100 m off the image, a camera 1000 km up, a laser
out of view, two lasers on one line, a sheet that does not lean). These are
plain functions of a loaded :class:`SensorHead`, returning
:class:`~seamtrack.configfile.Problem` s that name the head file's field;
the loader calls them, and so can any schema or tool. The checks, and why:

1. **finite** — every number of the camera, the mount and the lasers.
2. **a field of view a pinhole can have** — the image's edges at most
   :data:`MAX_HALF_FOV_DEG` (80°) off the axis (``fx, fy >= half the image /
   tan 80°``): beyond it the pinhole model is no lens (a fisheye needs
   another model), and the numbers overflow.
3. **an invertible distortion** — over a grid of the image's pixels, the
   undistorted ray maps back to its pixel within :data:`MAX_ROUND_TRIP_PX`
   (0.01 px, a fifth of the stripe centres' own error), the distortion's
   Jacobian stays positive (monotonic: no two rays on one pixel), and no
   radius in the image is scaled by more than 1 + :data:`MAX_DISTORTION`
   (1.5) or less than its inverse (machine-vision lenses distort a few per
   cent; beyond this a lens is a fisheye, not this model).
4. **both stripes in view, over the height window** — at the nominal skin and
   at both ends of the window the vision searches (``z_min_mm``,
   ``z_max_mm``, default ±2.5 mm), each stripe is in front of the camera and
   in the image over at least :data:`MIN_STRIPE_IN_VIEW_MM` (20 mm) of its
   length around the centre line, :data:`EDGE_MARGIN_PX` (8 px: the bands'
   flank rows) inside the image's edges.
5. **stripes apart** — over the window no stripe's rows reach the middle
   between it and its neighbour's nominal rows (the vision cuts the bands
   there: no row is searched for two stripes), with 3 px for the stripe's
   own half width; two lasers on one line fail this.
6. **flush resolved** — a height change of ``flush_resolution_mm`` (default
   0.03 mm: a tenth of the default flush tolerance of 0.3 mm, the 10:1 rule
   of a gauge against its tolerance) moves each stripe in the image by at
   least :data:`MIN_SHIFT_PX` (0.05 px, the stripe centres' p95 error on a
   clean frame; a panel's fit averages tens of columns below it). A sheet
   that does not lean (tilt 0°) moves not at all; a camera far away, hardly.
"""

from __future__ import annotations

import itertools
import math
from functools import lru_cache

import numpy as np

from seamtrack.configfile import Problem
from seamtrack.sensor.model import SensorHead

__all__ = [
    "check_head",
    "window_problems",
    "MAX_HALF_FOV_DEG",
    "MAX_ROUND_TRIP_PX",
    "MIN_STRIPE_IN_VIEW_MM",
    "EDGE_MARGIN_PX",
    "MIN_SHIFT_PX",
    "MAX_DISTORTION",
]

MAX_HALF_FOV_DEG = 80.0
MAX_ROUND_TRIP_PX = 0.01
MIN_STRIPE_IN_VIEW_MM = 20.0
EDGE_MARGIN_PX = 8.0
MIN_SHIFT_PX = 0.05
MAX_DISTORTION = 0.5
_STRIPE_HALF_PX = 3.0


def _finite_problems(head: SensorHead) -> list[Problem]:
    cam = head.camera
    out = []
    for key in ("fx", "fy", "cx", "cy"):
        if not math.isfinite(getattr(cam, key)):
            out.append(Problem(f"camera.{key}", "must be a finite number"))
    if not all(math.isfinite(d) for d in cam.dist):
        out.append(Problem("camera.dist", "must be finite numbers"))
    if not (np.all(np.isfinite(head.T_base_cam.R)) and np.all(np.isfinite(head.T_base_cam.t))):
        out.append(Problem("mount", "must be finite numbers"))
    for i, las in enumerate(head.lasers):
        if not all(math.isfinite(v) for v in (las.x_mm, las.tilt, las.yaw, las.half_length_mm, las.thickness_mm)):
            out.append(Problem(f"laser[{i}]", "must be finite numbers"))
    return out


def _fov_problems(head: SensorHead) -> list[Problem]:
    cam = head.camera
    t = math.tan(math.radians(MAX_HALF_FOV_DEG))
    out = []
    for key, c_key, size, centre in (("fx", "cx", cam.width, cam.cx), ("fy", "cy", cam.height, cam.cy)):
        f = getattr(cam, key)
        reach = max(abs(0 - centre), abs(size - 1 - centre))
        if not f * t >= reach:
            out.append(
                Problem(
                    f"camera.{key}, camera.{c_key}",
                    f"the image's edge lies {reach:.4g} px from the "
                    f"principal point ({c_key} = {centre:g}), "
                    f"{reach / f:.3g} focal lengths ({key} = {f:g}): "
                    f"more than {MAX_HALF_FOV_DEG:g}° off the axis, no lens of this model",
                )
            )
    return out


def _distortion_problems(head: SensorHead) -> list[Problem]:
    cam = head.camera
    u, v = np.meshgrid(np.linspace(0, cam.width - 1, 33), np.linspace(0, cam.height - 1, 17))
    px = np.stack([u, v], axis=-1).reshape(-1, 2)
    with np.errstate(all="ignore"):
        xn = cam.undistort(px)
        back = np.stack([cam.fx * cam.distort(xn)[:, 0] + cam.cx, cam.fy * cam.distort(xn)[:, 1] + cam.cy], axis=-1)
        err = np.hypot(*(back - px).T)
        h = 1e-6
        dx = (cam.distort(xn + [h, 0.0]) - cam.distort(xn - [h, 0.0])) / (2 * h)
        dy = (cam.distort(xn + [0.0, h]) - cam.distort(xn - [0.0, h])) / (2 * h)
        det = dx[:, 0] * dy[:, 1] - dx[:, 1] * dy[:, 0]
        xd = np.stack([(px[:, 0] - cam.cx) / cam.fx, (px[:, 1] - cam.cy) / cam.fy], axis=-1)
        rn, rd = np.hypot(*xn.T), np.hypot(*xd.T)
        ratio = np.where(rn > 1e-9, rd / np.maximum(rn, 1e-300), 1.0)
    worst_ratio = float(np.max(np.abs(np.log(np.where(np.isfinite(ratio) & (ratio > 0), ratio, np.inf)))))
    if not worst_ratio <= math.log(1.0 + MAX_DISTORTION):
        return [
            Problem(
                "camera.dist",
                f"distorts the image by up to a factor {math.exp(worst_ratio):.3g} in radius "
                f"(at most {1 + MAX_DISTORTION:g}: beyond it is a fisheye, not the "
                "Brown-Conrady model)",
            )
        ]
    worst = float(np.max(np.where(np.isfinite(err), err, np.inf)))
    if not worst <= MAX_ROUND_TRIP_PX or not np.all(det > 0):
        return [
            Problem(
                "camera.dist",
                f"not invertible over the image (a pixel's ray maps back "
                f"{worst:.3g} px away; at most {MAX_ROUND_TRIP_PX:g} px, with a monotonic "
                "distortion)",
            )
        ]
    return []


@lru_cache(maxsize=32)
def window_problems(
    head: SensorHead, z_min_mm: float = -2.5, z_max_mm: float = 2.5, flush_resolution_mm: float | None = 0.03
) -> tuple[Problem, ...]:
    """Checks 4-6 of the module's docstring for a height window (cached per head and window);
    ``flush_resolution_mm=None`` leaves out check 6 (the flush resolution)."""
    cam = head.camera
    out: list[Problem] = []
    heights = (z_min_mm, 0.0, z_max_mm)
    rows = []  # (laser index, nominal row, lowest and highest row over the window) at the centre line
    for i, las in enumerate(head.lasers):
        field = f"laser[{i}]"
        y = np.linspace(-las.half_length_mm, las.half_length_mm, 281)
        seen = []
        with np.errstate(all="ignore"):
            for z in heights:
                p = head.stripe_on_plane(las, y, z)
                pc = head.T_cam_base.apply(p)
                uv = head.camera.project(pc)
                inside = (
                    (pc[:, 2] > 0)
                    & (uv[:, 0] >= EDGE_MARGIN_PX)
                    & (uv[:, 0] <= cam.width - 1 - EDGE_MARGIN_PX)
                    & (uv[:, 1] >= EDGE_MARGIN_PX)
                    & (uv[:, 1] <= cam.height - 1 - EDGE_MARGIN_PX)
                )
                near = np.abs(y) <= 0.5 * min(MIN_STRIPE_IN_VIEW_MM, 2 * las.half_length_mm)
                seen.append(bool(np.all(inside[near])))
                if not seen[-1]:
                    c = uv[len(y) // 2]
                    out.append(
                        Problem(
                            f"{field} (x_mm, tilt_deg)",
                            f"stripe {las.name!r} is out of the camera's "
                            f"view at z = {z:g} mm (its middle at pixel ({c[0]:.4g}, {c[1]:.4g}) of a "
                            f"{cam.width}x{cam.height} image, {EDGE_MARGIN_PX:g} px margin)",
                        )
                    )
                    break
        if not all(seen):
            continue
        with np.errstate(all="ignore"):
            centre = head.project_base(head.stripe_on_plane(las, np.zeros(3), np.array(heights)))
            dz = 0.5 * (flush_resolution_mm or 0.0)
            pair = head.project_base(head.stripe_on_plane(las, np.zeros(2), np.array([-dz, dz])))
        shift = float(np.hypot(*(pair[1] - pair[0])))
        if flush_resolution_mm is not None and not shift >= MIN_SHIFT_PX:
            out.append(
                Problem(
                    f"{field}.tilt_deg",
                    f"a {flush_resolution_mm:g} mm height step moves stripe "
                    f"{las.name!r} by {shift:.3g} px: at least {MIN_SHIFT_PX:g} px to resolve the flush "
                    "(lean the sheet more, or bring the camera closer)",
                )
            )
        rows.append((i, float(centre[1, 1]), float(centre[:, 1].min()), float(centre[:, 1].max())))
    rows.sort(key=lambda r: r[1])
    for (i, v0, lo0, hi0), (j, v1, lo1, hi1) in itertools.pairwise(rows):
        mid = 0.5 * (v0 + v1)
        if hi0 + _STRIPE_HALF_PX > mid or lo1 - _STRIPE_HALF_PX < mid:
            a, b = head.lasers[i].name, head.lasers[j].name
            out.append(
                Problem(
                    f"laser[{j}].x_mm",
                    f"stripes {a!r} and {b!r} are too close: over the height window "
                    f"(z {z_min_mm:g} to {z_max_mm:g} mm) they reach rows {lo0:.1f}-{hi0:.1f} and "
                    f"{lo1:.1f}-{hi1:.1f}, across the middle {mid:.1f} between them",
                )
            )
    return tuple(out)


def check_head(
    head: SensorHead, *, z_min_mm: float = -2.5, z_max_mm: float = 2.5, flush_resolution_mm: float = 0.03
) -> list[Problem]:
    """Everything wrong with a sensor head as a whole (empty: nothing). See the module docstring."""
    out = _finite_problems(head)
    if out:
        return out
    out = _fov_problems(head)
    if out:
        return out
    out = _distortion_problems(head)
    return out + list(window_problems(head, float(z_min_mm), float(z_max_mm), float(flush_resolution_mm)))
