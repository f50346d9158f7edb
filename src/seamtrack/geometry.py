"""Planar poses, lines and fits: the pure geometric layer (no project imports).

Units are millimetres and radians throughout. A pose ``T_a_b`` maps points
given in frame ``b`` into frame ``a`` (``p_a = T_a_b @ p_b``), as in DESIGN.md
section 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "Pose2",
    "wrap_angle",
    "fit_line",
    "LineFit",
    "point_segment_distance",
    "Rigid3",
    "rotation_xyz",
]


def wrap_angle(angle: float | np.ndarray) -> np.ndarray:
    """Wrap an angle (scalar or array, radians) to the interval [-pi, pi) (a 0-d array for a scalar)."""
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class Pose2:
    """A rigid motion in the plane: translation (x, y) in mm, rotation yaw in rad.

    ``Pose2`` composes with ``@``: ``T_w_b @ T_b_c`` is ``T_w_c``; applied to
    points with :meth:`apply`.
    """

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x", "y", "yaw"):
            value = float(getattr(self, name))
            if not math.isfinite(value):
                raise ValueError(f"Pose2.{name} must be finite, got {value!r}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "yaw", float(wrap_angle(self.yaw)))

    @property
    def xy(self) -> np.ndarray:
        return np.array([self.x, self.y])

    @property
    def heading(self) -> np.ndarray:
        """Unit vector of the frame's +x axis, in the parent frame."""
        return np.array([math.cos(self.yaw), math.sin(self.yaw)])

    def matrix(self) -> np.ndarray:
        """Homogeneous 3x3 matrix."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s, self.x], [s, c, self.y], [0.0, 0.0, 1.0]])

    @classmethod
    def from_matrix(cls, m: np.ndarray) -> Pose2:
        return cls(float(m[0, 2]), float(m[1, 2]), math.atan2(m[1, 0], m[0, 0]))

    def __matmul__(self, other: Pose2) -> Pose2:
        if not isinstance(other, Pose2):
            return NotImplemented
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose2(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            self.yaw + other.yaw,
        )

    def inverse(self) -> Pose2:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose2(-(c * self.x + s * self.y), s * self.x - c * self.y, -self.yaw)

    def apply(self, points) -> np.ndarray:
        """Map points, shape (..., 2), from the child frame into the parent frame."""
        p = np.asarray(points, dtype=float)
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        out = np.empty_like(p)
        out[..., 0] = self.x + c * p[..., 0] - s * p[..., 1]
        out[..., 1] = self.y + s * p[..., 0] + c * p[..., 1]
        return out

    def rotate(self, vectors) -> np.ndarray:
        """Rotate direction vectors, shape (..., 2), into the parent frame."""
        v = np.asarray(vectors, dtype=float)
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        out = np.empty_like(v)
        out[..., 0] = c * v[..., 0] - s * v[..., 1]
        out[..., 1] = s * v[..., 0] + c * v[..., 1]
        return out

    def __iter__(self):
        return iter((self.x, self.y, self.yaw))


@dataclass(frozen=True)
class LineFit:
    """A fitted 2-D line: a point on it, its unit direction, and the fit's quality.

    ``rms`` is the RMS perpendicular residual of the points used; ``n`` their
    count. A failed fit is falsy and says why.
    """

    point: np.ndarray
    direction: np.ndarray
    rms: float
    n: int
    reason: str = ""

    def __bool__(self) -> bool:
        return self.n >= 2 and not self.reason

    def distance(self, points) -> np.ndarray:
        """Signed perpendicular distance of points (..., 2), positive to the left."""
        d = np.asarray(points, dtype=float) - self.point
        return self.direction[0] * d[..., 1] - self.direction[1] * d[..., 0]


def fit_line(points, weights=None) -> LineFit:
    """Total-least-squares line through points, shape (N, 2), optionally weighted.

    The direction is the principal axis of the points' 2 x 2 covariance, in
    closed form (the angle ``0.5 atan2(2 s_xy, s_xx - s_yy)``: exact, and
    cheap enough for the vision's many small fits); ``rms`` is the square
    root of the smaller eigenvalue (the RMS perpendicular residual). The
    direction is oriented so that the first to last point runs along it
    (points ordered along the line give a direction from first to last).
    A failed fit (fewer than two points, no weight, all points at one place)
    is falsy and says why.
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"points must have shape (N, 2), got {p.shape}")
    n = len(p)
    if n < 2:
        return LineFit(np.zeros(2), np.array([1.0, 0.0]), math.inf, n, "fewer than two points")
    if weights is None:
        centre = p.mean(axis=0)
        q = p - centre
        sxx = float(q[:, 0] @ q[:, 0]) / n
        syy = float(q[:, 1] @ q[:, 1]) / n
        sxy = float(q[:, 0] @ q[:, 1]) / n
    else:
        w = np.asarray(weights, dtype=float)
        wsum = float(w.sum())
        if not wsum > 0:
            return LineFit(np.zeros(2), np.array([1.0, 0.0]), math.inf, n, "no weight")
        centre = (w[:, None] * p).sum(axis=0) / wsum
        q = p - centre
        wq0 = w * q[:, 0]
        sxx = float(wq0 @ q[:, 0]) / wsum
        syy = float((w * q[:, 1]) @ q[:, 1]) / wsum
        sxy = float(wq0 @ q[:, 1]) / wsum
    half_tr = 0.5 * (sxx + syy)
    disc = math.sqrt(max(0.25 * (sxx - syy) ** 2 + sxy * sxy, 0.0))
    lam1, lam2 = half_tr + disc, half_tr - disc
    angle = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
    direction = np.array([math.cos(angle), math.sin(angle)])
    if float((p[-1] - p[0]) @ direction) < 0:
        direction = -direction
    rms = math.sqrt(max(lam2, 0.0))
    if lam1 <= 1e-18:
        return LineFit(centre, direction, rms, n, "points coincide")
    return LineFit(centre, direction, rms, n)


def point_segment_distance(points: ArrayLike, a: ArrayLike, b: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Distance of points (..., 2) to the segment a-b, and the parameter t in [0, 1]
    of the nearest point along it."""
    p = np.asarray(points, dtype=float)
    a = np.asarray(a, dtype=float)
    ab = np.asarray(b, dtype=float) - a
    length2 = float(ab @ ab)
    if length2 == 0.0:
        return np.linalg.norm(p - a, axis=-1), np.zeros(p.shape[:-1])
    t = np.clip(((p - a) @ ab) / length2, 0.0, 1.0)
    nearest = a + t[..., None] * ab
    return np.linalg.norm(p - nearest, axis=-1), t


@dataclass(frozen=True)
class Rigid3:
    """A rigid motion in space: ``p_parent = R @ p_child + t`` (mm).

    ``R`` is a 3x3 rotation matrix and ``t`` a translation, both stored as
    read-only arrays. Composes with ``@`` like :class:`Pose2`.
    """

    R: np.ndarray
    t: np.ndarray

    def __post_init__(self) -> None:
        R = np.array(self.R, dtype=float).reshape(3, 3)
        t = np.array(self.t, dtype=float).reshape(3)
        if not (np.all(np.isfinite(R)) and np.all(np.isfinite(t))):
            raise ValueError("Rigid3 needs finite R and t")
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise ValueError("Rigid3.R must be a rotation matrix")
        R.setflags(write=False)
        t.setflags(write=False)
        object.__setattr__(self, "R", R)
        object.__setattr__(self, "t", t)

    @classmethod
    def identity(cls) -> Rigid3:
        return cls(np.eye(3), np.zeros(3))

    def __matmul__(self, other: Rigid3) -> Rigid3:
        if not isinstance(other, Rigid3):
            return NotImplemented
        return Rigid3(self.R @ other.R, self.R @ other.t + self.t)

    def inverse(self) -> Rigid3:
        return Rigid3(self.R.T, -self.R.T @ self.t)

    def apply(self, points) -> np.ndarray:
        """Map points, shape (..., 3), from the child frame into the parent frame."""
        p = np.asarray(points, dtype=float)
        return p @ self.R.T + self.t

    def rotate(self, vectors) -> np.ndarray:
        return np.asarray(vectors, dtype=float) @ self.R.T

    def __eq__(self, other) -> bool:
        return isinstance(other, Rigid3) and np.array_equal(self.R, other.R) and np.array_equal(self.t, other.t)

    def __hash__(self) -> int:
        return hash((self.R.tobytes(), self.t.tobytes()))


def rotation_xyz(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation matrix R = Rz(yaw) @ Ry(pitch) @ Rx(roll) (radians)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx
