"""The robot file's settings, each declared once: type, default, bounds, unit, description.

The robot file (``--robot``, shipped as ``seamtrack/data/robot.toml``) describes
the Mecanum base: its geometry, drive, motion limits, odometry belief, serial
link and battery. The loader (:mod:`seamtrack.robot.config`), the defaults of
:class:`~seamtrack.robot.mecanum.MotionLimits`,
:class:`~seamtrack.robot.odometry.OdometryNoise` and
:class:`~seamtrack.robot.protocol.LinkSettings`, the reference page
(docs/settings.md) and the error messages come from the models here. The file
speaks rpm, degrees and milliseconds; the runtime types rad/s, radians and
seconds.
"""

from __future__ import annotations

from pydantic import model_validator

from seamtrack.configfile import Settings, problem, setting

__all__ = [
    "GeometryTable",
    "DriveTable",
    "LimitsTable",
    "TractionTable",
    "OdometryTable",
    "LinkTable",
    "BatteryTable",
]


class GeometryTable(Settings):
    """`[geometry]`: the body and the wheel layout."""

    footprint_length_mm: float = setting(doc="body length", unit="mm", gt=0)
    footprint_width_mm: float = setting(doc="body width", unit="mm", gt=0)
    wheel_radius_mm: float = setting(doc="effective rolling radius of a wheel", unit="mm", gt=0, le=500)
    wheelbase_mm: float = setting(doc="front axle to rear axle (within the body's length)", unit="mm", gt=0)
    track_mm: float = setting(
        doc="left wheel's contact centre to the right one's (within the body's width)", unit="mm", gt=0
    )

    @model_validator(mode="after")
    def _fits(self) -> GeometryTable:
        if self.wheelbase_mm > self.footprint_length_mm:
            raise problem(
                "wheelbase_mm", f"{self.wheelbase_mm:g} mm does not fit the {self.footprint_length_mm:g} mm footprint"
            )
        if self.track_mm > self.footprint_width_mm:
            raise problem("track_mm", f"{self.track_mm:g} mm does not fit the {self.footprint_width_mm:g} mm footprint")
        return self


class DriveTable(Settings):
    """`[drive]`: encoders and motors."""

    encoder_counts_per_rev: int = setting(
        doc="encoder counts per wheel turn (after quadrature and gearbox)", ge=4, le=1_000_000
    )
    free_speed_rpm: float = setting(doc="wheel speed at full PWM", unit="rpm", gt=0)
    motor_time_constant_ms: float = setting(doc="first-order lag of wheel speed behind PWM", unit="ms", gt=0, le=2000)


class LimitsTable(Settings):
    """`[limits]`: what every base (simulated or serial) honours."""

    max_speed_mm_s: float = setting(150.0, doc="|(vx, vy)|", unit="mm/s", gt=0)
    max_accel_mm_s2: float = setting(300.0, doc="|d(vx, vy)/dt|", unit="mm/s²", gt=0)
    max_yaw_rate_deg_s: float = setting(60.0, doc="|ω|", unit="°/s", gt=0)
    max_yaw_accel_deg_s2: float = setting(180.0, doc="|dω/dt|", unit="°/s²", gt=0)
    max_wheel_speed_rpm: float = setting(
        120.0, doc="each wheel's |speed| (at most drive.free_speed_rpm)", unit="rpm", gt=0
    )


class TractionTable(Settings):
    """`[traction]`: the wheels' grip on the skin, which bounds `[limits]`' accelerations
    (robot/traction.py: with 45° rollers the worst wheel slides at a = μ g / 2, and a turn's
    angular acceleration shares the same friction; the limits may use 1 / safety_factor of it)."""

    friction_coefficient: float = setting(
        0.5,
        doc="μ of the rollers on the skin (polyurethane on clean paint 0.6–0.9; 0.5 for dust and sealant smears)",
        gt=0,
        le=2,
    )
    safety_factor: float = setting(
        2.0,
        doc="the limits' accelerations may use 1 / this of the friction (uneven wheel loads on a curved "
        "skin, the roller-to-roller force ripple, micro-slip before sliding)",
        ge=1,
        le=10,
    )


class OdometryTable(Settings):
    """`[odometry]`: what the robot believes about its dead reckoning (one sigma), for the odometry
    covariance: an error as a fraction of the move at `correlation_mm` (translations) or
    `correlation_deg` (rotations), growing like the square root of the distance. The continuous
    tracker holds a picture of a corner's next leg to `rotation_frac` and `correlation_deg` too: one
    further than 4 sigma of a turn's drift from where odometry puts the leg is a misread."""

    forward_frac: float = setting(0.01, doc="error of a forward move, as a fraction of it", ge=0, le=1)
    sideways_frac: float = setting(0.04, doc="error of a sideways move, as a fraction of it", ge=0, le=1)
    rotation_frac: float = setting(0.025, doc="error of a rotation, as a fraction of it", ge=0, le=1)
    heading_deg_per_m: float = setting(1.0, doc="heading error per metre of translation", unit="°/m", ge=0)
    correlation_mm: float = setting(500.0, doc="travel over which the fractions hold", unit="mm", gt=0)
    correlation_deg: float = setting(90.0, doc="rotation over which rotation_frac holds", unit="°", gt=0)


class LinkTable(Settings):
    """`[link]`: the serial link to the motor controller (docs/protocol.md); the heartbeat must be
    under half the watchdog time, so that one lost heartbeat is survived."""

    baudrate: int = setting(921600, doc="serial speed", unit="Bd", ge=1200, le=20_000_000)
    watchdog_ms: float = setting(
        250.0, doc="the MCU stops the wheels after this long without a valid command", unit="ms", gt=0
    )
    heartbeat_ms: float = setting(
        100.0, doc="the host sends a heartbeat after this long without another command", unit="ms", gt=0
    )
    ack_timeout_ms: float = setting(50.0, doc="a command unanswered this long is sent again", unit="ms", gt=0)
    retries: int = setting(3, doc="how many times a command is sent again", ge=0, le=20)
    reply_timeout_ms: float = setting(
        500.0, doc="the link is dead after this long without a valid frame", unit="ms", gt=0
    )

    @model_validator(mode="after")
    def _heartbeat(self) -> LinkTable:
        if not self.heartbeat_ms < self.watchdog_ms / 2:
            raise problem(
                "heartbeat_ms",
                f"must be under half the watchdog time (watchdog_ms = "
                f"{self.watchdog_ms:g}), so that one lost heartbeat is survived; "
                f"got {self.heartbeat_ms:g}",
            )
        return self


class BatteryTable(Settings):
    """`[battery]`: the pack's voltages."""

    full_v: float = setting(12.6, doc="voltage of a full pack", unit="V", gt=0)
    cutoff_v: float = setting(10.5, doc="voltage at which the run stops (below full_v)", unit="V", gt=0)

    @model_validator(mode="after")
    def _order(self) -> BatteryTable:
        if not self.cutoff_v < self.full_v:
            raise problem("cutoff_v", f"must be below full_v ({self.full_v:g}), got {self.cutoff_v:g}")
        return self
