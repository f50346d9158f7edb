"""The sensor head file's settings, each declared once: type, default, bounds, unit, description.

The head file (``--sensor``, shipped as ``seamtrack/data/sensor.toml``) has a
``[camera]``, a ``[mount]``, one ``[[laser]]`` per sheet and, in a calibrated
head, an ``[uncertainty]`` table. The loader (:mod:`seamtrack.sensor.config`),
the defaults of :class:`~seamtrack.sensor.model.PinholeCamera` and
:class:`~seamtrack.sensor.model.LaserPlane`, the reference page
(docs/settings.md) and the error messages all come from the models here. The
file speaks the units of its keys (degrees, milliseconds, micrometres); the
runtime types speak radians and seconds.

Values that follow from the head — the baseline b (the front stripe's x), the
stripe positions, millimetres per pixel — are not settings: they are computed
from the loaded head (:class:`~seamtrack.sensor.model.SensorHead`).
"""

from __future__ import annotations

import datetime as _dt
import math
from typing import Any, Literal

from pydantic import field_validator, model_validator

from seamtrack.configfile import Settings, problem, setting

__all__ = ["CameraTable", "MountTable", "LaserTable", "CovarianceTable", "UncertaintyTable", "MAX_TILT_DEG"]

#: The sheet's lean is at most this either way: beyond it the sheet grazes the skin (a height
#: change of the 2.5 mm search window would move the stripe by more than 6.9 mm, off the bands the
#: vision searches) and its footprint spreads over many pixels.
MAX_TILT_DEG = 70.0


class CameraTable(Settings):
    """`[camera]`: the camera's lens model (pinhole with Brown–Conrady distortion, OpenCV's) and sensor."""

    width: int = setting(doc="image width", unit="px", ge=8, le=8192)
    height: int = setting(doc="image height", unit="px", ge=8, le=8192)
    fx: float = setting(doc="focal length along u", unit="px", gt=0)
    fy: float = setting(doc="focal length along v", unit="px", gt=0)
    cx: float = setting(doc="principal point u (the top-left pixel's centre is 0)", unit="px")
    cy: float = setting(doc="principal point v", unit="px")
    dist: list[float] = setting(
        [0.0, 0.0, 0.0, 0.0, 0.0], doc="Brown–Conrady k1, k2, p1, p2, k3", min_length=5, max_length=5
    )
    bit_depth: int = setting(10, doc="bits per pixel (8: one byte; up to 16)", unit="bit", ge=8, le=16)
    exposure_ms: float = setting(0.5, doc="exposure time", unit="ms", gt=0)
    f_number: float = setting(
        5.6,
        doc="the lens's working f-number: with the pixel pitch and the laser's "
        "wavelength it sets the speckle grain (1.22 λ (1 + M) N)",
        ge=0.5,
        le=64,
    )
    pixel_um: float = setting(5.5, doc="pixel pitch of the sensor", unit="µm", ge=0.5, le=50)


class MountTable(Settings):
    """`[mount]`: the camera's place on the base frame, looking straight down with image up =
    forward; roll, pitch and yaw tilt it further about the base axes."""

    x_mm: float = setting(doc="camera x on the base (ahead of the rotation centre O)", unit="mm")
    y_mm: float = setting(0.0, doc="camera y on the base (to the left)", unit="mm")
    z_mm: float = setting(doc="camera height above the skin", unit="mm", gt=0)
    roll_deg: float = setting(0.0, doc="tilt about the base x axis", unit="°", ge=-45, le=45)
    pitch_deg: float = setting(0.0, doc="tilt about the base y axis", unit="°", ge=-45, le=45)
    yaw_deg: float = setting(0.0, doc="turn about the base z axis", unit="°", ge=-180, le=180)
    frame: Literal["body", "driving"] = setting(
        "body",
        doc="what the base x axis is: the body's centre line, or the direction the base really drives when "
        "told to go straight (a head calibrated on the robot, which measured it)",
    )


class LaserTable(Settings):
    """`[[laser]]`: one laser sheet (at least one; names unique). It meets the nominal skin along
    x = `x_mm` and leans back by `tilt_deg`, so a height change dz moves its stripe by dz tan(tilt)."""

    name: str = setting(doc="the sheet's name (the vision's stripes are named after it)", min_length=1)
    x_mm: float = setting(doc="where the sheet meets the nominal skin, on the centre line", unit="mm")
    tilt_deg: float = setting(
        30.0,
        doc="lean of the sheet about the base y axis (the triangulation angle)",
        unit="°",
        gt=-MAX_TILT_DEG,
        lt=MAX_TILT_DEG,
    )
    yaw_deg: float = setting(0.0, doc="turn of the stripe about the base z axis", unit="°", ge=-45, le=45)
    half_length_mm: float = setting(70.0, doc="reach of the sheet to each side of the centre line", unit="mm", gt=0)
    thickness_mm: float = setting(0.3, doc="full width at half maximum of the sheet", unit="mm", gt=0)
    edge_falloff: float = setting(0.35, doc="power lost at the stripe's ends (1 - power there)", ge=0, lt=1)
    wavelength_nm: float = setting(
        660.0, doc="the laser's wavelength (660: a red line laser)", unit="nm", ge=300, le=2000
    )


class CovarianceTable(Settings):
    """`[uncertainty.covariance]`: the calibrated parameters' covariance, in their fields' units."""

    names: list[str] = setting(doc="the parameters, in the matrix's order (keys as in `[uncertainty]`)")
    matrix: list[list[float]] = setting(doc="the covariance, one row per name")

    @model_validator(mode="after")
    def _square(self) -> CovarianceTable:
        n = len(self.names)
        if len(self.matrix) != n or any(len(r) != n for r in self.matrix):
            raise problem("matrix", f"must be {n} x {n} (one row and column per name)")
        return self


class UncertaintyTable(Settings, extra="allow"):
    """`[uncertainty]` (a calibrated head's, optional): one standard deviation per calibrated
    parameter, keyed by its field (`"camera.fx"`, `"camera.dist[0]"`, `"mount.yaw_deg"`,
    `"laser.a.tilt_deg"`), in that field's unit; each at least 0."""

    covariance: CovarianceTable | None = setting(None, doc="the parameters' covariance (optional)")

    @model_validator(mode="after")
    def _standard_deviations(self) -> UncertaintyTable:
        for key, value in (self.model_extra or {}).items():
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            if not ok or value < 0:
                raise problem(key, f"must be a non-negative number, got {value!r}")
        return self

    def std(self) -> tuple[tuple[str, float], ...]:
        return tuple((k, float(v)) for k, v in (self.model_extra or {}).items())


class CalibrationTable(Settings):
    """When the head was calibrated and until when the calibration holds (the records'
    traceability; a run after ``valid_until`` warns and is flagged). TOML dates, or ISO
    strings."""

    date: _dt.date | None = setting(None, doc="the calibration's date (2026-12-01)")
    valid_until: _dt.date | None = setting(None, doc="the last day the calibration holds")
    by: str | None = setting(None, doc="who (or what procedure) calibrated it")

    @field_validator("date", "valid_until", mode="before")
    @classmethod
    def _iso_date(cls, v: Any) -> Any:
        if isinstance(v, _dt.datetime):
            return v.date()
        if isinstance(v, str):
            try:
                return _dt.date.fromisoformat(v)
            except ValueError:
                raise ValueError(f"expected a date (2026-12-01), got {v!r}") from None
        return v

    @model_validator(mode="after")
    def _in_order(self) -> CalibrationTable:
        if self.date is not None and self.valid_until is not None and self.valid_until < self.date:
            raise ValueError(f"valid_until {self.valid_until} is before the calibration's date {self.date}")
        return self
