"""Loading a sensor head from its TOML file (defaults: ``seamtrack/data/sensor.toml``)."""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

from seamtrack.configfile import ConfigError, load_toml, raise_problems
from seamtrack.sensor.checks import check_head
from seamtrack.sensor.model import LaserPlane, PinholeCamera, SensorHead, camera_looking_down
from seamtrack.sensor.uncertainty import HeadUncertainty

__all__ = ["load_sensor_config", "reference_head", "default_sensor_path", "default_sensor_text", "ConfigError"]


def default_sensor_text() -> str:
    return resources.files("seamtrack").joinpath("data/sensor.toml").read_text(encoding="utf-8")


def default_sensor_path() -> Path:
    return Path(str(resources.files("seamtrack").joinpath("data/sensor.toml")))


def _uncertainty(doc) -> HeadUncertainty | None:
    """The optional [uncertainty] table of a calibrated head (see sensor.head_file)."""
    if not doc.has("uncertainty"):
        return None
    sec = doc.table("uncertainty")
    std = []
    for key in sec.keys():
        if key == "covariance":
            continue
        std.append((key, sec.number(key, min=0.0)))
    names: tuple[str, ...] = ()
    matrix: tuple[tuple[float, ...], ...] = ()
    if sec.has("covariance"):
        cov = sec.table("covariance")
        names = tuple(cov.strings("names"))
        rows = cov.matrix("matrix")
        matrix = tuple(tuple(r) for r in rows)
        cov.finish()
    sec.finish()
    try:
        return HeadUncertainty(tuple(std), names, matrix)
    except ValueError as exc:
        raise doc.error("uncertainty", str(exc)) from None


def _traceability(doc) -> None:
    """``serial`` and the ``[calibration]`` table (date, valid_until, by): checked here, read by
    seamtrack.traceability into every record of a run (the head itself does not depend on them)."""
    from seamtrack.traceability import TraceError, calibration_dates

    doc.string("serial", "")
    if doc.has("calibration"):
        doc.table("calibration")  # marks it read; its keys are checked below
        try:
            calibration_dates(doc._data)
        except TraceError as exc:
            raise ConfigError(f"{doc._label}: {exc}") from None


def load_sensor_config(path: str | Path | None) -> SensorHead:
    """Read a sensor head from a TOML file; ``None`` gives the reference head.

    Raises :class:`ConfigError` naming the file and the field on any bad value.
    """
    if path is None:
        doc = load_toml("sensor.toml", text=default_sensor_text())
    else:
        doc = load_toml(path)
    name = doc.string("name", "sensor")
    _traceability(doc)
    cam = doc.table("camera", required=True)
    try:
        camera = PinholeCamera(
            width=cam.integer("width", min=8, max=8192),
            height=cam.integer("height", min=8, max=8192),
            fx=cam.number("fx", positive=True),
            fy=cam.number("fy", positive=True),
            cx=cam.number("cx"),
            cy=cam.number("cy"),
            dist=tuple(cam.numbers("dist", [0.0] * 5, length=5)),
            bit_depth=cam.integer("bit_depth", 10, min=8, max=16),
            exposure_s=cam.number("exposure_ms", 0.5, positive=True) / 1000.0,
            f_number=cam.number("f_number", 5.6, min=0.5, max=64),
            pixel_um=cam.number("pixel_um", 5.5, min=0.5, max=50),
        )
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"{doc.error('camera', str(exc))}") from None
    cam.finish()
    mount = doc.table("mount", required=True)
    T_base_cam = camera_looking_down(
        mount.number("x_mm"),
        mount.number("y_mm", 0.0),
        mount.number("z_mm", positive=True),
        roll=math.radians(mount.number("roll_deg", 0.0, min=-45, max=45)),
        pitch=math.radians(mount.number("pitch_deg", 0.0, min=-45, max=45)),
        yaw=math.radians(mount.number("yaw_deg", 0.0, min=-180, max=180)),
    )
    mount.finish()
    lasers = []
    sections = doc.tables("laser", required=True)
    if not sections:
        raise doc.error("laser", "at least one [[laser]] is needed")
    for sec in sections:
        try:
            lasers.append(LaserPlane(
                name=sec.string("name"),
                x_mm=sec.number("x_mm"),
                tilt=math.radians(sec.number("tilt_deg", 30.0, min=-69, max=69)),
                yaw=math.radians(sec.number("yaw_deg", 0.0, min=-45, max=45)),
                half_length_mm=sec.number("half_length_mm", 70.0, positive=True),
                thickness_mm=sec.number("thickness_mm", 0.3, positive=True),
                edge_falloff=sec.number("edge_falloff", 0.35, min=0.0, max=0.99),
                wavelength_nm=sec.number("wavelength_nm", 660.0, min=300, max=2000),
            ))
        except ConfigError:
            raise
        except ValueError as exc:
            raise ConfigError(f"{sec.error('name', str(exc))}") from None
        sec.finish()
    uncertainty = _uncertainty(doc)
    doc.finish()
    try:
        head = SensorHead(camera=camera, T_base_cam=T_base_cam, lasers=tuple(lasers), name=name,
                          uncertainty=uncertainty)
    except ValueError as exc:
        raise ConfigError(f"{doc.error('laser', str(exc))}") from None
    raise_problems(doc._label, check_head(head))  # the head as a whole (sensor/checks.py)
    return head


def reference_head() -> SensorHead:
    """The reference head of DESIGN.md section 2 (the defaults of the shipped sensor.toml)."""
    return load_sensor_config(None)
