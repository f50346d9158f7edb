"""Loading a sensor head from its TOML file (defaults: ``seamtrack/data/sensor.toml``).

The file's settings are declared once in :mod:`seamtrack.sensor.head_schema`;
:class:`HeadFile` is the whole file: its tables, then the head they make
checked as a whole (:func:`seamtrack.sensor.checks.check_head`, called
unchanged from the model's validator). Every error is one line naming the
file and the field (``sensor.toml: laser[1].tilt_deg: must be below 70, got
75.0``).
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

from pydantic import PrivateAttr, field_validator, model_validator

from seamtrack.configfile import (
    ConfigError,
    Settings,
    load_settings,
    one_or_many,
    problem,
    schema_problems,
    setting,
)
from seamtrack.sensor.checks import check_head
from seamtrack.sensor.head_schema import CalibrationTable, CameraTable, LaserTable, MountTable, UncertaintyTable
from seamtrack.sensor.model import LaserPlane, PinholeCamera, SensorHead, camera_looking_down
from seamtrack.sensor.uncertainty import HeadUncertainty

__all__ = [
    "HeadFile",
    "load_sensor_config",
    "reference_head",
    "default_sensor_path",
    "default_sensor_text",
    "ConfigError",
]


def default_sensor_text() -> str:
    return resources.files("seamtrack").joinpath("data/sensor.toml").read_text(encoding="utf-8")


def default_sensor_path() -> Path:
    return Path(str(resources.files("seamtrack").joinpath("data/sensor.toml")))


def camera_of(t: CameraTable) -> PinholeCamera:
    d = t.dist
    return PinholeCamera(
        width=t.width,
        height=t.height,
        fx=t.fx,
        fy=t.fy,
        cx=t.cx,
        cy=t.cy,
        dist=(d[0], d[1], d[2], d[3], d[4]),
        bit_depth=t.bit_depth,
        exposure_s=t.exposure_ms / 1000.0,
        f_number=t.f_number,
        pixel_um=t.pixel_um,
    )


def laser_of(t: LaserTable) -> LaserPlane:
    return LaserPlane(
        name=t.name,
        x_mm=t.x_mm,
        tilt=math.radians(t.tilt_deg),
        yaw=math.radians(t.yaw_deg),
        half_length_mm=t.half_length_mm,
        thickness_mm=t.thickness_mm,
        edge_falloff=t.edge_falloff,
        wavelength_nm=t.wavelength_nm,
    )


class HeadFile(Settings):
    """A sensor head file: the camera, its mount on the base and the laser sheets. Lengths in mm,
    angles in degrees; the head as a whole must be one the vision can measure with (both stripes
    in view over the height window, apart, resolving the flush: `seamtrack.sensor.checks`)."""

    name: str = setting("sensor", doc="the head's name (kept with every run)")
    camera: CameraTable = setting(doc="the camera")
    mount: MountTable = setting(doc="the camera's mount")
    laser: list[LaserTable] = setting(doc="the laser sheets", min_length=1)
    uncertainty: UncertaintyTable | None = setting(None, doc="a calibrated head's parameter uncertainties")
    # traceability (seamtrack.traceability reads them from the file's text into every record of a run)
    serial: str | None = setting(None, doc="the head's serial number")
    calibration: CalibrationTable | None = setting(None, doc="the calibration's date and expiry")

    _head: SensorHead = PrivateAttr()

    _one_or_many = field_validator("laser", mode="before")(lambda cls, v: one_or_many(v))

    @model_validator(mode="after")
    def _whole_head(self) -> HeadFile:
        names = [las.name for las in self.laser]
        for i, name in enumerate(names):
            if names.index(name) != i:
                raise problem(f"laser[{i}].name", f"laser names must be unique: {name!r} is given twice")
        u = self.uncertainty
        try:
            uncertainty = (
                None
                if u is None
                else HeadUncertainty(
                    u.std(),
                    tuple(u.covariance.names) if u.covariance else (),
                    tuple(tuple(r) for r in u.covariance.matrix) if u.covariance else (),
                )
            )
        except ValueError as exc:
            raise problem("uncertainty", str(exc)) from None
        m = self.mount
        head = SensorHead(
            camera=camera_of(self.camera),
            T_base_cam=camera_looking_down(
                m.x_mm,
                m.y_mm,
                m.z_mm,
                roll=math.radians(m.roll_deg),
                pitch=math.radians(m.pitch_deg),
                yaw=math.radians(m.yaw_deg),
            ),
            lasers=tuple(laser_of(las) for las in self.laser),
            name=self.name,
            base_frame=m.frame,
            uncertainty=uncertainty,
        )
        schema_problems(check_head(head))  # the head as a whole (sensor/checks.py)
        self._head = head
        return self

    @property
    def head(self) -> SensorHead:
        """The runtime head the file describes."""
        return self._head


def load_sensor_config(path: str | Path | None) -> SensorHead:
    """Read a sensor head from a TOML file; ``None`` gives the reference head.

    Raises :class:`ConfigError` naming the file and the field on any bad value.
    """
    if path is None:
        return load_settings(HeadFile, "sensor.toml", text=default_sensor_text()).head
    return load_settings(HeadFile, path).head


def reference_head() -> SensorHead:
    """The reference head of DESIGN.md section 2 (the defaults of the shipped sensor.toml)."""
    return load_sensor_config(None)
