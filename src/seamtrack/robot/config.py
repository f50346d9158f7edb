"""Loading the robot's description from its TOML file (defaults: ``seamtrack/data/robot.toml``).

The file's settings are declared once in :mod:`seamtrack.robot.robot_schema`;
:class:`RobotFile` is the whole file, and :attr:`RobotFile.config` the
:class:`RobotConfig` it makes. Every error is one line naming the file and
the field (``robot.toml: limits.max_wheel_speed_rpm: must not exceed
drive.free_speed_rpm (150)``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from pydantic import PrivateAttr, model_validator

from seamtrack.configfile import ConfigError, Settings, load_settings, problem, setting
from seamtrack.robot.mecanum import MecanumGeometry, MotionLimits
from seamtrack.robot.odometry import OdometryNoise
from seamtrack.robot.protocol import LinkSettings
from seamtrack.robot.robot_schema import (
    BatteryTable,
    DriveTable,
    GeometryTable,
    LimitsTable,
    LinkTable,
    OdometryTable,
    TractionTable,
)
from seamtrack.robot.traction import Traction, friction_share

__all__ = [
    "RobotFile",
    "RobotConfig",
    "DriveParams",
    "load_robot_config",
    "default_robot_text",
    "traction_problem",
    "ConfigError",
]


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
    traction: Traction | None = None  # the wheels' grip that bounds the accelerations (None: not checked)

    @property
    def mm_per_count(self) -> float:
        return 2.0 * math.pi * self.geometry.wheel_radius_mm / self.drive.encoder_counts_per_rev


def default_robot_text() -> str:
    return resources.files("seamtrack").joinpath("data/robot.toml").read_text(encoding="utf-8")


def _rpm(value: float) -> float:
    return value * 2.0 * math.pi / 60.0


class RobotFile(Settings):
    """A robot file: the Mecanum base. Lengths in mm, angles in degrees, times in ms, wheel speeds
    in rpm."""

    name: str = setting("robot", doc="the robot's name (kept with every run)")
    serial: str | None = setting(None, doc="the robot's serial number (traceability)")
    geometry: GeometryTable = setting(doc="the body and its wheels")
    drive: DriveTable = setting(doc="encoders and motors")
    limits: LimitsTable = setting(doc="the motion limits")
    traction: TractionTable = setting(TractionTable(), doc="the wheels' grip on the skin")
    odometry: OdometryTable = setting(OdometryTable(), doc="the odometry's error belief")
    link: LinkTable = setting(LinkTable(), doc="the serial link")
    battery: BatteryTable = setting(BatteryTable(), doc="the battery")

    _config: RobotConfig = PrivateAttr()

    @model_validator(mode="after")
    def _whole_robot(self) -> RobotFile:
        g, d, lim, o, k, b = self.geometry, self.drive, self.limits, self.odometry, self.link, self.battery
        if lim.max_wheel_speed_rpm > d.free_speed_rpm:
            raise problem(
                "limits.max_wheel_speed_rpm",
                f"must not exceed drive.free_speed_rpm ({d.free_speed_rpm:g}), got {lim.max_wheel_speed_rpm:g}",
            )
        traction = Traction.of_body(
            friction_coefficient=self.traction.friction_coefficient,
            safety_factor=self.traction.safety_factor,
            wheelbase_mm=g.wheelbase_mm,
            track_mm=g.track_mm,
            footprint_mm=(g.footprint_length_mm, g.footprint_width_mm),
        )
        limits = MotionLimits(
            max_speed_mm_s=lim.max_speed_mm_s,
            max_accel_mm_s2=lim.max_accel_mm_s2,
            max_yaw_rate=math.radians(lim.max_yaw_rate_deg_s),
            max_yaw_accel=math.radians(lim.max_yaw_accel_deg_s2),
            max_wheel_speed=_rpm(lim.max_wheel_speed_rpm),
        )
        if why := traction_problem(limits, traction):
            turn = limits.max_yaw_accel / traction.yaw_accel_ceiling
            raise problem(
                "limits.max_yaw_accel_deg_s2"
                if turn > limits.max_accel_mm_s2 / traction.accel_ceiling_mm_s2
                else "limits.max_accel_mm_s2",
                why,
            )
        self._config = RobotConfig(
            name=self.name,
            geometry=MecanumGeometry(g.wheel_radius_mm, g.wheelbase_mm / 2.0, g.track_mm / 2.0),
            limits=limits,
            drive=DriveParams(
                encoder_counts_per_rev=d.encoder_counts_per_rev,
                free_speed=_rpm(d.free_speed_rpm),
                motor_time_constant_s=d.motor_time_constant_ms / 1000.0,
            ),
            odometry=OdometryNoise(
                forward_frac=o.forward_frac,
                sideways_frac=o.sideways_frac,
                rotation_frac=o.rotation_frac,
                heading_per_mm=math.radians(o.heading_deg_per_m) / 1000.0,
                correlation_mm=o.correlation_mm,
                correlation_rad=math.radians(o.correlation_deg),
            ),
            link=LinkSettings(
                baudrate=k.baudrate,
                watchdog_s=k.watchdog_ms / 1000.0,
                heartbeat_s=k.heartbeat_ms / 1000.0,
                ack_timeout_s=k.ack_timeout_ms / 1000.0,
                retries=k.retries,
                reply_timeout_s=k.reply_timeout_ms / 1000.0,
            ),
            footprint_mm=(g.footprint_length_mm, g.footprint_width_mm),
            battery_full_v=b.full_v,
            battery_cutoff_v=b.cutoff_v,
            traction=traction,
        )
        return self

    @property
    def config(self) -> RobotConfig:
        """The runtime description the file makes."""
        return self._config


def traction_problem(limits: MotionLimits, traction: Traction) -> str:
    """Why these limits ask more of the wheels' grip than ``traction`` allows ("" when they do not):
    accelerating at ``max_accel_mm_s2`` while turning up at ``max_yaw_accel`` must use at most
    1 / safety_factor of the friction (robot.traction)."""
    share = friction_share(traction, limits.max_accel_mm_s2, limits.max_yaw_accel)
    allowed = 1.0 / traction.safety_factor
    if share <= allowed * (1.0 + 1e-9):
        return ""
    return (
        f"{limits.max_accel_mm_s2:g} mm/s² and {math.degrees(limits.max_yaw_accel):g} °/s² at once use "
        f"{share:.0%} of the wheels' friction "
        f"(μ = {traction.friction_coefficient:g}: sliding at "
        f"{traction.accel_ceiling_mm_s2:.0f} mm/s² or {math.degrees(traction.yaw_accel_ceiling):.0f} °/s²); "
        f"traction.safety_factor = {traction.safety_factor:g} allows {allowed:.0%}"
    )


def load_robot_config(path: str | Path | None = None) -> RobotConfig:
    """Read a robot from a TOML file; ``None`` gives the reference robot.

    Raises :class:`ConfigError` naming the file and the field on any bad value.
    """
    if path is None:
        return load_settings(RobotFile, "robot.toml", text=default_robot_text()).config
    return load_settings(RobotFile, path).config
