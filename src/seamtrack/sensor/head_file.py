"""Writing a sensor head as the TOML file ``--sensor`` reads (the inverse of :mod:`.config`).

Every setting the file declares (:mod:`.head_schema`) is written, so that a
head written and read back is the same head (a test holds this against the
declaration).

A calibrated head carries its parameters' uncertainties in an optional
``[uncertainty]`` table (one standard deviation of each parameter, the same
units as the field it names, and optionally their covariance); a file without
it is read as before.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from seamtrack.sensor.model import LaserPlane, SensorHead

__all__ = ["head_toml", "mount_angles", "laser_from_plane"]

_R_DOWN = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def mount_angles(head_or_R: SensorHead | np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in radians such that ``T_base_cam.R = rotation_xyz(roll, pitch, yaw) @ R_down``
    (the mount's angles as :func:`~seamtrack.sensor.model.camera_looking_down` takes them), of a
    head or of a rotation ``R_base_cam``."""
    R = head_or_R.T_base_cam.R if isinstance(head_or_R, SensorHead) else np.asarray(head_or_R, dtype=float)
    M = R @ _R_DOWN.T
    pitch = -math.asin(max(-1.0, min(1.0, float(M[2, 0]))))
    roll = math.atan2(float(M[2, 1]), float(M[2, 2]))
    yaw = math.atan2(float(M[1, 0]), float(M[0, 0]))
    return roll, pitch, yaw


def laser_from_plane(like: LaserPlane, normal_base, offset: float) -> LaserPlane:
    """The :class:`LaserPlane` ``{p : normal . p = offset}`` (base frame), keeping ``like``'s
    name, reach, thickness, falloff and wavelength. The normal is turned to point along +x."""
    n = np.asarray(normal_base, dtype=float)
    norm = float(np.linalg.norm(n))
    n, d = n / norm, offset / norm
    if n[0] < 0:
        n, d = -n, -d
    tilt = math.asin(max(-1.0, min(1.0, float(n[2]))))
    yaw = math.atan2(float(n[1]), float(n[0]))
    return LaserPlane(
        name=like.name,
        x_mm=d / math.cos(tilt),
        tilt=tilt,
        yaw=yaw,
        half_length_mm=like.half_length_mm,
        thickness_mm=like.thickness_mm,
        edge_falloff=like.edge_falloff,
        wavelength_nm=like.wavelength_nm,
    )


def _num(v: float) -> str:
    return repr(float(v))


def head_toml(
    head: SensorHead,
    *,
    comment: str = "",
    uncertainty: Mapping[str, float] | None = None,
    covariance: tuple[Sequence[str], np.ndarray] | None = None,
) -> str:
    """The head file's text.

    Parameters
    ----------
    head : SensorHead
    comment : str
        Lines put at the top as ``#`` comments.
    uncertainty : mapping, optional
        One standard deviation per parameter, keyed as ``camera.fx``,
        ``camera.dist[0]``, ``mount.yaw_deg``, ``laser.a.tilt_deg`` (units of the field).
    covariance : (names, matrix), optional
        The parameters' covariance in the same units, written as
        ``[uncertainty.covariance]`` with ``names`` and ``matrix`` rows.
    """
    cam = head.camera
    roll, pitch, yaw = mount_angles(head)
    t = head.T_base_cam.t
    out = [f"# {line}" if line else "#" for line in comment.splitlines()]
    out += [
        f'name = "{head.name}"',
        "",
        "[camera]",
        f"width = {cam.width}",
        f"height = {cam.height}",
        f"fx = {_num(cam.fx)}",
        f"fy = {_num(cam.fy)}",
        f"cx = {_num(cam.cx)}",
        f"cy = {_num(cam.cy)}",
        "dist = [" + ", ".join(_num(d) for d in cam.dist) + "]   # Brown–Conrady k1, k2, p1, p2, k3",
        f"bit_depth = {cam.bit_depth}",
        f"exposure_ms = {_num(cam.exposure_s * 1000.0)}",
        f"f_number = {_num(cam.f_number)}",
        f"pixel_um = {_num(cam.pixel_um)}",
        "",
        "[mount]",
        f"x_mm = {_num(t[0])}",
        f"y_mm = {_num(t[1])}",
        f"z_mm = {_num(t[2])}",
        f"roll_deg = {_num(math.degrees(roll))}",
        f"pitch_deg = {_num(math.degrees(pitch))}",
        f"yaw_deg = {_num(math.degrees(yaw))}",
    ]
    out += [f'frame = "{head.base_frame}"   # base x: "body" (the centre line) or "driving" (as it drives, measured)']
    for las in head.lasers:
        out += [
            "",
            "[[laser]]",
            f'name = "{las.name}"',
            f"x_mm = {_num(las.x_mm)}",
            f"tilt_deg = {_num(math.degrees(las.tilt))}",
            f"yaw_deg = {_num(math.degrees(las.yaw))}",
            f"half_length_mm = {_num(las.half_length_mm)}",
            f"thickness_mm = {_num(las.thickness_mm)}",
            f"edge_falloff = {_num(las.edge_falloff)}",
            f"wavelength_nm = {_num(las.wavelength_nm)}",
        ]
    if uncertainty:
        out += ["", *uncertainty_lines(uncertainty, covariance)]
    return "\n".join(out) + "\n"


def uncertainty_lines(
    uncertainty: Mapping[str, float], covariance: tuple[Sequence[str], np.ndarray] | None = None
) -> list[str]:
    """The head file's ``[uncertainty]`` table (and its covariance), as lines of TOML."""
    out = ["# One standard deviation of each calibrated parameter (units of the field it names).", "[uncertainty]"]
    out += [f'"{k}" = {_num(v)}' for k, v in uncertainty.items()]
    if covariance is not None:
        names, matrix = covariance
        m = np.asarray(matrix, dtype=float)
        out += (
            ["", "[uncertainty.covariance]", "names = [" + ", ".join(f'"{n}"' for n in names) + "]", "matrix = ["]
            + ["  [" + ", ".join(_num(v) for v in row) + "]," for row in m]
            + ["]"]
        )
    return out
