"""Loading the robot's description from its TOML file (defaults: ``seamtrack/data/robot.toml``)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from seamtrack.configfile import ConfigError, load_toml
from seamtrack.robot.mecanum import MecanumGeometry, MotionLimits
from seamtrack.robot.odometry import OdometryNoise
from seamtrack.robot.protocol import LinkSettings

__all__ = ["RobotConfig", "DriveParams", "load_robot_config", "default_robot_text", "ConfigError"]


@dataclass(frozen=True)
class DriveParams:
    """Encoders and motors. ``free_speed`` (rad/s) is the wheel speed at full PWM;
    ``motor_time_constant_s`` the first-order lag of wheel speed behind PWM."""

    encoder_counts_per_rev: int
    free_speed: float
    motor_time_constant_s: float


@dataclass(frozen=True)
class RobotConfig:
    """Everything the robot-side code needs to know about the base."""

    name: str
    geometry: MecanumGeometry
    limits: MotionLimits
    drive: DriveParams
    odometry: OdometryNoise
    link: LinkSettings
    footprint_mm: tuple[float, float]
    battery_full_v: float
    battery_cutoff_v: float

    @property
    def mm_per_count(self) -> float:
        return 2.0 * math.pi * self.geometry.wheel_radius_mm / self.drive.encoder_counts_per_rev


def default_robot_text() -> str:
    return resources.files("seamtrack").joinpath("data/robot.toml").read_text(encoding="utf-8")


def _rpm(value: float) -> float:
    return value * 2.0 * math.pi / 60.0


def load_robot_config(path: str | Path | None = None) -> RobotConfig:
    """Read a robot from a TOML file; ``None`` gives the reference robot.

    Raises :class:`ConfigError` naming the file and the field on any bad value.
    """
    doc = load_toml("robot.toml", text=default_robot_text()) if path is None else load_toml(path)
    name = doc.string("name", "robot")
    doc.string("serial", "")  # traceability: read by seamtrack.traceability into every record of a run

    g = doc.table("geometry", required=True)
    length = g.number("footprint_length_mm", positive=True)
    width = g.number("footprint_width_mm", positive=True)
    wheel_radius = g.number("wheel_radius_mm", positive=True, max=500.0)
    wheelbase = g.number("wheelbase_mm", positive=True)
    track = g.number("track_mm", positive=True)
    if wheelbase > length:
        raise g.error("wheelbase_mm", f"{wheelbase:g} mm does not fit the {length:g} mm footprint")
    if track > width:
        raise g.error("track_mm", f"{track:g} mm does not fit the {width:g} mm footprint")
    g.finish()
    geometry = MecanumGeometry(wheel_radius, wheelbase / 2.0, track / 2.0)

    d = doc.table("drive", required=True)
    drive = DriveParams(
        encoder_counts_per_rev=d.integer("encoder_counts_per_rev", min=4, max=1_000_000),
        free_speed=_rpm(d.number("free_speed_rpm", positive=True)),
        motor_time_constant_s=d.number("motor_time_constant_ms", positive=True, max=2000.0) / 1000.0,
    )
    d.finish()

    lim = doc.table("limits", required=True)
    limits = MotionLimits(
        max_speed_mm_s=lim.number("max_speed_mm_s", positive=True),
        max_accel_mm_s2=lim.number("max_accel_mm_s2", positive=True),
        max_yaw_rate=math.radians(lim.number("max_yaw_rate_deg_s", positive=True)),
        max_yaw_accel=math.radians(lim.number("max_yaw_accel_deg_s2", positive=True)),
        max_wheel_speed=_rpm(lim.number("max_wheel_speed_rpm", positive=True)),
    )
    if limits.max_wheel_speed > drive.free_speed:
        raise lim.error("max_wheel_speed_rpm",
                        f"must not exceed drive.free_speed_rpm ({drive.free_speed * 60 / (2 * math.pi):g})")
    lim.finish()

    o = doc.table("odometry")
    odometry = OdometryNoise(
        forward_frac=o.number("forward_frac", 0.01, min=0.0, max=1.0),
        sideways_frac=o.number("sideways_frac", 0.04, min=0.0, max=1.0),
        rotation_frac=o.number("rotation_frac", 0.025, min=0.0, max=1.0),
        heading_per_mm=math.radians(o.number("heading_deg_per_m", 1.0, min=0.0)) / 1000.0,
        correlation_mm=o.number("correlation_mm", 500.0, positive=True),
        correlation_rad=math.radians(o.number("correlation_deg", 90.0, positive=True)),
    )
    o.finish()

    k = doc.table("link")
    try:
        link = LinkSettings(
            baudrate=k.integer("baudrate", 921600, min=1200, max=20_000_000),
            watchdog_s=k.number("watchdog_ms", 250.0, positive=True) / 1000.0,
            heartbeat_s=k.number("heartbeat_ms", 100.0, positive=True) / 1000.0,
            ack_timeout_s=k.number("ack_timeout_ms", 50.0, positive=True) / 1000.0,
            retries=k.integer("retries", 3, min=0, max=20),
            reply_timeout_s=k.number("reply_timeout_ms", 500.0, positive=True) / 1000.0,
        )
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise k.error("heartbeat_ms", str(exc)) from None
    k.finish()

    b = doc.table("battery")
    full_v = b.number("full_v", 12.6, positive=True)
    cutoff_v = b.number("cutoff_v", 10.5, positive=True)
    if cutoff_v >= full_v:
        raise b.error("cutoff_v", f"must be below full_v ({full_v:g})")
    b.finish()
    doc.finish()
    return RobotConfig(name=name, geometry=geometry, limits=limits, drive=drive, odometry=odometry,
                       link=link, footprint_mm=(length, width), battery_full_v=full_v,
                       battery_cutoff_v=cutoff_v)
