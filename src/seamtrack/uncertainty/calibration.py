"""The head's calibration uncertainty carried to gap and flush (Type B), by Jacobians.

A reading's gap and flush come from pixels through the calibrated head
(undistortion, the camera's pose on the base, the laser sheets). A calibration
error moves where a pixel lands, so a reading errs by

    d(gap)   = sum_p (dgap/dp) dp,     d(flush) = sum_p (dflush/dp) dp,

for the parameter errors dp whose covariance the head file's ``[uncertainty]``
table states (or, without its covariance, each parameter's own standard
deviation, independent). The derivatives depend on where the crossing lies
on the stripe and on the gap and flush themselves (a focal length error
scales a gap; a laser tilt error scales a flush): they are found once per head
by finite differences of the head's own model on a grid of positions along
each stripe, as ``a + b * value``, so that per reading the Type B part costs a
dot product (microseconds: the frame budget is a few ms).

Why Jacobians and not the ``uncertainties`` package: that package carries
derivatives through Python arithmetic on every operation, which would have to
run through the vision's fits on each frame (tens of microseconds per
operation, thousands per frame); the linearised model of the head gives the
same first-order result for a dot product.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, replace

import numpy as np

from seamtrack.sensor.head_file import mount_angles
from seamtrack.sensor.model import SensorHead, camera_looking_down

__all__ = ["CalibrationSensitivity", "calibration_sensitivity", "perturbed_head", "parameter_value"]

# Positions along the stripe (mm, base y) at which the derivatives are taken:
# they change slowly across the field (distortion grows towards its edges).
_Y_GRID = np.linspace(-70.0, 70.0, 15)
# The test crossings the derivatives are taken on: gaps and flushes a seam has
# (the derivatives are linear in them to first order).
_GAPS = (0.5, 1.5)
_FLUSHES = (0.0, 0.5)
# panel points either side of the gap for the flush: where the vision fits them
# (from 1 to 15 mm beyond each edge)
_PANEL_MM = (1.5, 5.0, 10.0, 15.0)


def parameter_value(head: SensorHead, name: str) -> float:
    """A head parameter by its head-file name (units of the file: mm, deg, px)."""
    cam = head.camera
    if name.startswith("camera."):
        key = name[len("camera.") :]
        if key.startswith("dist["):
            return float(cam.dist[int(key[5:-1])])
        return float(getattr(cam, key))
    if name.startswith("mount."):
        key = name[len("mount.") :]
        t = head.T_base_cam.t
        angles = dict(
            zip(("roll_deg", "pitch_deg", "yaw_deg"), (math.degrees(a) for a in mount_angles(head)), strict=True)
        )
        return float({"x_mm": t[0], "y_mm": t[1], "z_mm": t[2], **angles}[key])
    if name.startswith("laser."):
        _, laser, key = name.split(".", 2)
        las = head.laser(laser)
        return float({"x_mm": las.x_mm, "tilt_deg": math.degrees(las.tilt), "yaw_deg": math.degrees(las.yaw)}[key])
    raise KeyError(f"unknown head parameter {name!r}")


def perturbed_head(head: SensorHead, name: str, delta: float) -> SensorHead:
    """``head`` with the parameter ``name`` (head-file name and units) moved by ``delta``."""
    cam = head.camera
    if name.startswith("camera."):
        key = name[len("camera.") :]
        if key.startswith("dist["):
            i = int(key[5:-1])
            d = list(cam.dist)
            d[i] += delta
            return replace(head, camera=replace(cam, dist=(d[0], d[1], d[2], d[3], d[4])))
        return replace(head, camera=replace(cam, **{key: getattr(cam, key) + delta}))
    if name.startswith("mount."):
        key = name[len("mount.") :]
        t = head.T_base_cam.t
        v = {"x_mm": t[0], "y_mm": t[1], "z_mm": t[2]}
        v.update(zip(("roll_deg", "pitch_deg", "yaw_deg"), (math.degrees(a) for a in mount_angles(head)), strict=True))
        v[key] += delta
        T = camera_looking_down(
            v["x_mm"],
            v["y_mm"],
            v["z_mm"],
            math.radians(v["roll_deg"]),
            math.radians(v["pitch_deg"]),
            math.radians(v["yaw_deg"]),
        )
        return replace(head, T_base_cam=T)
    if name.startswith("laser."):
        _, laser, key = name.split(".", 2)
        las = head.laser(laser)
        if key == "x_mm":
            new = replace(las, x_mm=las.x_mm + delta)
        elif key == "tilt_deg":
            new = replace(las, tilt=las.tilt + math.radians(delta))
        elif key == "yaw_deg":
            new = replace(las, yaw=las.yaw + math.radians(delta))
        else:
            raise KeyError(f"unknown head parameter {name!r}")
        return replace(head, lasers=tuple(new if l.name == laser else l for l in head.lasers))
    raise KeyError(f"unknown head parameter {name!r}")


@dataclass(frozen=True)
class CalibrationSensitivity:
    """Per laser, the derivatives of gap and flush with respect to the head's uncertain
    parameters, on :data:`_Y_GRID`: ``gap[laser]`` and ``flush[laser]`` have shape
    (2, P, Y): row 0 the part independent of the value, row 1 the part proportional
    to it. ``cov`` (P, P) is the parameters' covariance (units of the head file)."""

    names: tuple[str, ...]
    cov: np.ndarray
    gap: dict[str, np.ndarray]
    flush: dict[str, np.ndarray]

    def u(self, laser: str, y_mm: float, gap_along_mm: float | None, flush_mm: float) -> tuple[float, float]:
        """Standard uncertainty (mm) of a gap along the stripe and of a flush, at y on ``laser``."""
        if not self.names:
            return 0.0, 0.0
        y = min(max(float(y_mm), _Y_GRID[0]), _Y_GRID[-1])
        i = min(int(np.searchsorted(_Y_GRID, y)) - 1, len(_Y_GRID) - 2)
        i = max(i, 0)
        w = (y - _Y_GRID[i]) / (_Y_GRID[i + 1] - _Y_GRID[i])
        G = self.gap[laser][:, :, i] * (1 - w) + self.gap[laser][:, :, i + 1] * w
        F = self.flush[laser][:, :, i] * (1 - w) + self.flush[laser][:, :, i + 1] * w
        jf = F[0] + F[1] * flush_mm
        uf = math.sqrt(max(float(jf @ self.cov @ jf), 0.0))
        if gap_along_mm is None:
            return math.nan, uf
        jg = G[0] + G[1] * gap_along_mm
        return math.sqrt(max(float(jg @ self.cov @ jg), 0.0)), uf


def _step(y: np.ndarray, z: np.ndarray, right: np.ndarray) -> np.ndarray:
    """The vision's panel model, z = c0 + c1 (y - yc) + s [right], solved for s per row."""
    out = np.empty(y.shape[0])
    for r in range(y.shape[0]):
        A = np.column_stack([np.ones(y.shape[1]), y[r], right.astype(float)])
        out[r] = np.linalg.lstsq(A, z[r], rcond=None)[0][2]
    return out


def _measure(head_meas: SensorHead, head_true: SensorHead, laser: str, gap: float, flush: float):
    """Gap along the stripe and flush at each grid position, as ``head_meas`` reads what
    ``head_true`` images: panel edges at y +- gap/2, the right panel ``flush`` higher."""
    las = head_true.laser(laser)
    yl, yr = _Y_GRID + gap / 2, _Y_GRID - gap / 2
    edges_l = head_true.stripe_on_plane(las, yl, 0.0)
    edges_r = head_true.stripe_on_plane(las, yr, flush)
    pl = np.stack([head_true.stripe_on_plane(las, yl + d, 0.0) for d in _PANEL_MM], axis=1)
    pr = np.stack([head_true.stripe_on_plane(las, yr - d, flush) for d in _PANEL_MM], axis=1)
    pix = head_true.project_base(np.concatenate([edges_l[:, None], edges_r[:, None], pl, pr], axis=1))
    back = head_meas.pixel_to_plane(pix, laser)
    g = back[:, 0, 1] - back[:, 1, 1]
    n = len(_PANEL_MM)
    y = back[:, 2:, 1]
    z = back[:, 2:, 2]
    right = np.concatenate([np.zeros(n, bool), np.ones(n, bool)])
    return g, _step(y, z, right)


_CACHE: dict[int, tuple[weakref.ref, CalibrationSensitivity]] = {}


def calibration_sensitivity(head: SensorHead) -> CalibrationSensitivity:
    """The head's :class:`CalibrationSensitivity` (computed once per head object)."""
    hit = _CACHE.get(id(head))
    if hit is not None and hit[0]() is head:
        return hit[1]
    unc = head.uncertainty
    if unc is None or not (unc.std or unc.names):
        sens = CalibrationSensitivity((), np.zeros((0, 0)), {}, {})
    else:
        if unc.names and unc.covariance:
            names = tuple(unc.names)
            cov = unc.matrix()
        else:
            names = tuple(n for n, _ in unc.std)
            cov = np.diag([s**2 for _, s in unc.std])
        keep = [i for i, n in enumerate(names) if _known(head, n)]
        names = tuple(names[i] for i in keep)
        cov = cov[np.ix_(keep, keep)]
        gap: dict[str, np.ndarray] = {}
        flush: dict[str, np.ndarray] = {}
        for las in head.laser_names:
            G = np.zeros((2, len(names), len(_Y_GRID)))
            F = np.zeros((2, len(names), len(_Y_GRID)))
            base = {(g, f): _measure(head, head, las, g, f) for g in _GAPS for f in _FLUSHES}
            for p, name in enumerate(names):
                h = max(math.sqrt(max(cov[p, p], 0.0)), 1e-9)
                hp = perturbed_head(head, name, h)
                d = {
                    (g, f): ((m := _measure(hp, head, las, g, f))[0] - base[g, f][0], m[1] - base[g, f][1])
                    for g in _GAPS
                    for f in _FLUSHES
                }
                # gap: value-independent and proportional parts from the two test gaps
                g0, g1 = _GAPS
                dg0, dg1 = d[g0, 0.0][0] / h, d[g1, 0.0][0] / h
                G[1, p] = (dg1 - dg0) / (g1 - g0)
                G[0, p] = dg0 - G[1, p] * g0
                f0, f1 = _FLUSHES
                df0, df1 = d[g0, f0][1] / h, d[g0, f1][1] / h
                F[1, p] = (df1 - df0) / (f1 - f0)
                F[0, p] = df0 - F[1, p] * f0
            gap[las], flush[las] = G, F
        sens = CalibrationSensitivity(names, cov, gap, flush)
    _CACHE[id(head)] = (weakref.ref(head), sens)
    return sens


def _known(head: SensorHead, name: str) -> bool:
    try:
        parameter_value(head, name)
    except (KeyError, ValueError, IndexError):
        return False
    return True
