"""The simulated Mecanum base: true motion with wheel slip, encoders, and dead reckoning.

Three layers, so that the virtual MCU can reuse the lower two:

- :class:`SlipPlant` — the physics: wheel speeds in, the TRUE pose in the world
  out (with slip), and encoder counts (which see the wheels, not the slip).
- :class:`DriveTrain` — what the motor controller does each tick: the
  :class:`~seamtrack.robot.motion.MotionController`, PWM, first-order motors,
  encoder odometry to close moves.
- :class:`SlipBase` — the :class:`~seamtrack.robot.base.Base` a mission uses,
  in deterministic lockstep time (it never looks at the wall clock).

The slip model
--------------
Each control step the wheels turn by the encoder-measured angles; forward
kinematics gives the *nominal* body displacement ``(dx, dy, dyaw)``. The true
displacement is::

    dx'   = dx   * (1 + s_fwd)  + c_side * dy        + n_x
    dy'   = dy   * (1 + s_side) + c_fwd  * dx        + n_y
    dyaw' = dyaw * (1 + s_rot)  + h_fwd * dx + h_side * dy + n_yaw

``s_*`` (scale), ``c_*`` (cross-creep) and ``h_*`` (heading drift per mm) are
*systematic*: drawn once per simulated robot from the seed — ``bias + spread *
N(0, 1)`` — like the wheel wear and roller play of one real robot. ``n_*`` are
*random*: zero-mean normal with variance ``noise**2 * L * |d|`` per step, so a
move of length L = ``noise_length_mm`` (``noise_length_rad`` for rotations)
has one-sigma random error ``noise * L``, growing like sqrt(distance).

Profiles (one sigma unless a bias):

============  ===========================  =============================  ======================
profile       forward (scale)              sideways (scale)               rotation in place
============  ===========================  =============================  ======================
ideal         0                            0                              0
realistic     bias 0, spread 0.5 %,        bias -2 %, spread 1 %,         bias -1 %, spread 0.75 %,
              noise 0.5 %                  noise 1.5 %                    noise 0.75 %
harsh         bias -1 %, spread 1.5 %,     bias -6 %, spread 3 %,         bias -3 %, spread 2 %,
              noise 1.5 %                  noise 4 %                      noise 2 %
============  ===========================  =============================  ======================

plus heading drift of 0.5 °/m (forward) and 1.5 °/m (sideways) spread for
``realistic`` (1.5 and 5 °/m for ``harsh``), random heading noise 0.1 ° (0.3 °)
per 100 mm, and cross-creep spread 0.5 % / 1.5 % (1.5 % / 4 %).

Where the figures come from: they are *estimates*, not fits to a published
data set. What could be found: Mecanum robots under-travel sideways relative
to forward because the rollers scrub (FIRST/Chief Delphi practitioners' reports;
on carpet sideways travel can fall to ~50 % of forward, physicsforums thread
"Do mecanum wheels move forward and sideways at the same rate") — a smooth, hard
aircraft skin is far kinder than carpet, hence a few percent here; uncalibrated
wheeled odometry typically has systematic errors of the order of 1 % of
distance and ~1 °/m of heading (the UMBmark figures of Borenstein & Feng, 1996,
for differential-drive robots); rotation in place on Mecanum wheels scrubs
every roller and is worse than straight driving. The ``realistic`` profile
sits at those orders; ``harsh`` is about three times worse (a dusty or oily
skin, worn rollers). Replace them with measured figures once the robot exists.

What the profiles do to odometry (the reference robot, default step; |odometry
- truth| at the end, 5th–95th percentile over seeds 0–39, median in brackets;
``tests/sim/test_slip_base.py`` checks fresh seeds against these ranges):

=========  ===============================  ==================  ===============
profile    path                             position drift      heading drift
=========  ===============================  ==================  ===============
ideal      any                              < 1 mm (encoder     < 0.5 °
                                            quantisation)
realistic  500 mm square, 4 forward moves   6–54 mm (27)        1.0–8.4 ° (3.9)
           and 4 x 90 ° CCW turns in place
realistic  500 mm square of translations    3–19 mm (9)         0.07–0.9 ° (0.35)
           (forward, left, back, right)
harsh      square with turns                22–157 mm (79)      2.2–24 ° (12)
harsh      square of translations           9–56 mm (28)        0.2–2.8 ° (1.0)
=========  ===============================  ==================  ===============
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from seamtrack.geometry import Pose2
from seamtrack.robot.base import Base, BaseState, BaseStatus, Halted, MotionFault, Odometry, check_duration
from seamtrack.robot.config import RobotConfig
from seamtrack.robot.mecanum import Twist, integrate_twist, limit_twist
from seamtrack.robot.motion import MotionController
from seamtrack.robot.odometry import DeadReckoner, counts_to_angles

__all__ = [
    "SlipAxis",
    "SlipProfile",
    "PROFILES",
    "get_profile",
    "SlipPlant",
    "Motors",
    "DriveTrain",
    "SlipBase",
    "Guard",
]

#: A world hook: given the TRUE pose after a step, return "" if all is well, or
#: a reason (e.g. "left the skin at x=...") to fault the base and stop it.
Guard = Callable[[Pose2], str]


@dataclass(frozen=True)
class SlipAxis:
    """Scale error of one kind of motion, as a fraction (true / encoder - 1)."""

    bias: float = 0.0  #: systematic mean, the same for every simulated robot
    spread: float = 0.0  #: one sigma of the per-robot systematic part
    noise: float = 0.0  #: one sigma of the random part over one noise length


@dataclass(frozen=True)
class SlipProfile:
    """Wheel-slip parameters; see the module docstring for the model and the figures."""

    name: str
    forward: SlipAxis = SlipAxis()
    sideways: SlipAxis = SlipAxis()
    rotation: SlipAxis = SlipAxis()
    heading_fwd_per_mm: float = 0.0  #: spread of systematic yaw drift, rad per mm forward
    heading_side_per_mm: float = 0.0  #: spread of systematic yaw drift, rad per mm sideways
    heading_noise: float = 0.0  #: one sigma random yaw (rad) per noise length of translation
    creep_fwd: float = 0.0  #: spread of sideways creep per mm forward (fraction)
    creep_side: float = 0.0  #: spread of forward creep per mm sideways (fraction)
    noise_length_mm: float = 100.0
    noise_length_rad: float = math.pi / 2


_DEG_PER_M = math.radians(1.0) / 1000.0

PROFILES: dict[str, SlipProfile] = {
    "ideal": SlipProfile("ideal"),
    "realistic": SlipProfile(
        "realistic",
        forward=SlipAxis(0.0, 0.005, 0.005),
        sideways=SlipAxis(-0.02, 0.01, 0.015),
        rotation=SlipAxis(-0.01, 0.0075, 0.0075),
        heading_fwd_per_mm=0.5 * _DEG_PER_M,
        heading_side_per_mm=1.5 * _DEG_PER_M,
        heading_noise=math.radians(0.1),
        creep_fwd=0.005,
        creep_side=0.015,
    ),
    "harsh": SlipProfile(
        "harsh",
        forward=SlipAxis(-0.01, 0.015, 0.015),
        sideways=SlipAxis(-0.06, 0.03, 0.04),
        rotation=SlipAxis(-0.03, 0.02, 0.02),
        heading_fwd_per_mm=1.5 * _DEG_PER_M,
        heading_side_per_mm=5.0 * _DEG_PER_M,
        heading_noise=math.radians(0.3),
        creep_fwd=0.015,
        creep_side=0.04,
    ),
}


def get_profile(profile: str | SlipProfile) -> SlipProfile:
    if isinstance(profile, SlipProfile):
        return profile
    try:
        return PROFILES[profile]
    except KeyError:
        raise ValueError(f"unknown slip profile {profile!r}; choose one of {', '.join(PROFILES)}") from None


class SlipPlant:
    """The physical robot on the skin: wheel speeds in, true pose and encoder counts out.

    Parameters
    ----------
    config : the robot.
    profile : slip profile name or object.
    seed : seeds both the per-robot systematic slip and the random slip.
    start_pose : TRUE pose in the world at t = 0 (``T_world_base``).
    guard : optional world hook, see :data:`Guard`.
    """

    def __init__(
        self,
        config: RobotConfig,
        *,
        profile: str | SlipProfile = "realistic",
        seed: int = 0,
        start_pose: Pose2 = Pose2(),
        guard: Guard | None = None,
    ) -> None:
        self.config = config
        self.profile = get_profile(profile)
        self.rng = np.random.default_rng(seed)
        p = self.profile
        z = self.rng.standard_normal(7)
        #: the systematic slip of this simulated robot (drawn once from the seed)
        self.systematic = {
            "s_fwd": p.forward.bias + p.forward.spread * z[0],
            "s_side": p.sideways.bias + p.sideways.spread * z[1],
            "s_rot": p.rotation.bias + p.rotation.spread * z[2],
            "h_fwd": p.heading_fwd_per_mm * z[3],
            "h_side": p.heading_side_per_mm * z[4],
            "c_fwd": p.creep_fwd * z[5],
            "c_side": p.creep_side * z[6],
        }
        self.start_pose = start_pose
        self.true_pose = start_pose
        self.wheel_angles = np.zeros(4)
        self.wheel_speeds = np.zeros(4)
        self.t_s = 0.0
        self.guard = guard
        self.fault = ""
        self._noisy = any((p.forward.noise, p.sideways.noise, p.rotation.noise, p.heading_noise))

    @property
    def drive_direction(self) -> float:
        """The direction (rad, from the body's x axis, CCW) this robot really drives in when told
        to go straight: its rollers' systematic sideways creep, ``atan2(c_fwd, 1 + s_fwd)``
        (the random slip scatters about it; the heading drift turns the body, not this angle)."""
        s = self.systematic
        return math.atan2(s["c_fwd"], 1.0 + s["s_fwd"])

    def encoder_counts(self) -> np.ndarray:
        """Cumulative encoder counts, shape (4,), int64 (quadrature edges seen so far)."""
        cpr = self.config.drive.encoder_counts_per_rev
        return np.floor(self.wheel_angles * (cpr / (2.0 * math.pi))).astype(np.int64)

    def battery_v(self) -> float:
        """A slowly draining pack: full at t = 0, 0.5 V per hour of simulated time."""
        return max(self.config.battery_cutoff_v, self.config.battery_full_v - 0.5 * self.t_s / 3600.0)

    def true_displacement(self, d: Twist) -> Twist:
        """The true body displacement for a nominal (encoder) displacement ``d``."""
        s, p = self.systematic, self.profile
        dx = d.vx * (1 + s["s_fwd"]) + s["c_side"] * d.vy
        dy = d.vy * (1 + s["s_side"]) + s["c_fwd"] * d.vx
        dth = d.omega * (1 + s["s_rot"]) + s["h_fwd"] * d.vx + s["h_side"] * d.vy
        if self._noisy:
            ax, ay, at = abs(d.vx), abs(d.vy), abs(d.omega)
            if ax + ay + at > 0:
                L, Lr = p.noise_length_mm, p.noise_length_rad
                n = self.rng.standard_normal(3)
                dx += n[0] * p.forward.noise * math.sqrt(L * ax)
                dy += n[1] * p.sideways.noise * math.sqrt(L * ay)
                dth += n[2] * math.sqrt(p.rotation.noise**2 * Lr * at + p.heading_noise**2 * (ax + ay) / L)
        return Twist(dx, dy, dth)

    def step(self, wheel_speeds, dt_s: float) -> None:
        """Turn the wheels at ``wheel_speeds`` (rad/s, wheel order) for ``dt_s``."""
        w = np.asarray(wheel_speeds, dtype=float)
        self.t_s += dt_s
        self.wheel_speeds = w.copy()
        if self.fault or not np.any(w):
            return
        dphi = w * dt_s
        self.wheel_angles = self.wheel_angles + dphi
        d = self.true_displacement(self.config.geometry.forward(dphi))
        self.true_pose = self.true_pose @ Pose2(*integrate_twist(d))
        if self.guard is not None:
            reason = self.guard(self.true_pose)
            if reason:
                self.fault = reason


class Motors:
    """Four DC motors behind H-bridges: PWM duty in [-1, 1] -> wheel speed, first order.

    ``speed`` follows ``duty * free_speed`` with time constant ``tau`` (exact
    discretisation, so any step size is stable).
    """

    def __init__(self, free_speed: float, tau_s: float) -> None:
        self.free_speed = free_speed
        self.tau_s = tau_s
        self.speed = np.zeros(4)

    def step(self, duty, dt_s: float) -> np.ndarray:
        target = np.clip(np.asarray(duty, dtype=float), -1.0, 1.0) * self.free_speed
        self.speed = target + (self.speed - target) * math.exp(-dt_s / self.tau_s)
        return self.speed

    def brake(self) -> None:
        """Short the windings: modelled as an instant stop (the rotor inertia is small)."""
        self.speed = np.zeros(4)


class DriveTrain:
    """The motor controller's control loop: command -> twist -> wheel targets -> PWM -> motors -> plant.

    PWM is feed-forward (``duty = target / free_speed``); moves close on the
    encoder odometry that this loop integrates from the plant's counts.
    """

    def __init__(self, plant: SlipPlant) -> None:
        cfg = plant.config
        self.plant = plant
        self.controller = MotionController(cfg.geometry, cfg.limits)
        self.motors = Motors(cfg.drive.free_speed, cfg.drive.motor_time_constant_s)
        self.reckoner = DeadReckoner(cfg.geometry)
        self.reckoner.update(self._angles())
        self.duty = np.zeros(4)

    def _angles(self) -> np.ndarray:
        return counts_to_angles(self.plant.encoder_counts(), self.plant.config.drive.encoder_counts_per_rev)

    @property
    def encoder_pose(self) -> Pose2:
        return self.reckoner.pose

    def move(self, forward_mm: float, left_mm: float, yaw: float) -> None:
        self.controller.start_move(forward_mm, left_mm, yaw, self.reckoner.pose)

    def step(self, dt_s: float) -> None:
        twist = self.controller.step(dt_s, self.reckoner.pose)
        targets = self.plant.config.geometry.inverse(twist)
        self.duty = np.clip(targets / self.motors.free_speed, -1.0, 1.0)
        speeds = self.motors.step(self.duty, dt_s)
        self.plant.step(speeds, dt_s)
        if self.plant.fault:
            self.halt()
        self.reckoner.update(self._angles())

    def halt(self) -> None:
        self.controller.halt()
        self.duty = np.zeros(4)
        self.motors.brake()

    @property
    def busy(self) -> bool:
        return self.controller.busy or bool(np.any(np.abs(self.motors.speed) > 1e-3))


class SlipBase(Base):
    """A simulated :class:`~seamtrack.robot.base.Base` in deterministic lockstep time.

    ``true_pose`` (simulation only: for the renderer and evaluation; the
    controllers never see it) is the robot's pose in the world. Odometry is dead
    reckoning from the simulated encoders in the odom frame (the base frame at
    t = 0: ``T_world_odom = start_pose``), with the covariance of
    ``config.odometry``. Time advances only in :meth:`wait` /
    :meth:`wait_until_idle`, by whole steps of ``step_s``.
    """

    def __init__(
        self,
        config: RobotConfig,
        *,
        profile: str | SlipProfile = "realistic",
        seed: int = 0,
        start_pose: Pose2 = Pose2(),
        step_s: float = 0.005,
        guard: Guard | None = None,
    ) -> None:
        if not (0.0005 <= step_s <= 0.01):
            raise ValueError(f"step_s must be in [0.5 ms, 10 ms], got {step_s!r}")
        self.config = config
        self.limits = config.limits
        self.step_s = step_s
        self.plant = SlipPlant(config, profile=profile, seed=seed, start_pose=start_pose, guard=guard)
        self.drivetrain = DriveTrain(self.plant)
        self._odom = DeadReckoner(config.geometry, config.odometry)
        self._odom.update(self.drivetrain._angles())
        self._ticks = 0
        # Odometry is integrated at the MCU's encoder-report rate (100 Hz), as
        # the serial base does, so both bases' odometry behave alike.
        self._odom_every = max(1, round(0.01 / step_s))
        self._closed = False
        self._halted = False  # set by emergency_stop (any thread); acted on at the next tick
        self._halt_applied = False

    # --- simulation only ---
    @property
    def true_pose(self) -> Pose2:
        """TRUE pose in the world (simulation only)."""
        return self.plant.true_pose

    @property
    def T_world_odom(self) -> Pose2:
        """Where the odom frame lies in the world (simulation only)."""
        return self.plant.start_pose

    # --- Base ---
    def _check(self) -> None:
        if self._closed:
            raise MotionFault("the simulated base is closed")
        if self.plant.fault:
            raise MotionFault(f"simulated base stopped: {self.plant.fault}")

    def _check_halt(self) -> None:
        if self._halted:
            raise Halted("the simulated base was stopped on request: motion refused")

    def move(self, forward_mm: float, left_mm: float, yaw: float) -> None:
        self._check()
        self._check_halt()
        target = Twist(forward_mm, left_mm, yaw)  # validates finiteness
        self.drivetrain.move(target.vx, target.vy, target.omega)

    def drive(self, vx: float, vy: float, omega: float) -> None:
        self._check()
        self._check_halt()
        self.drivetrain.controller.set_velocity(limit_twist(Twist(vx, vy, omega), self.limits, self.config.geometry))

    def stop(self) -> None:
        self.drivetrain.controller.stop()

    def emergency_stop(self) -> None:
        """Simulated time passes only on the mission's thread: the stop takes effect before
        the next tick, so no simulated time passes between the request and the ramp."""
        self._halted = True

    def _tick(self) -> None:
        if self._halted and not self._halt_applied:
            self.drivetrain.controller.stop()
            self._halt_applied = True
        self.drivetrain.step(self.step_s)
        self._ticks += 1
        if self._ticks % self._odom_every == 0 or self.plant.fault:
            self._odom.update(self.drivetrain._angles())

    def wait(self, dt_s: float) -> None:
        dt = check_duration("dt_s", dt_s)
        self._check()
        end = self._ticks + round(dt / self.step_s)
        while self._ticks < end:
            self._tick()
            if self.plant.fault:
                self._check()

    def wait_until_idle(self, timeout_s: float) -> bool:
        timeout = check_duration("timeout_s", timeout_s)
        self._check()
        end = self._ticks + round(timeout / self.step_s)
        while self.drivetrain.busy:
            if self._ticks >= end:
                return False
            self._tick()
            self._check()
        return True

    def odometry(self) -> Odometry:
        self._odom.update(self.drivetrain._angles())
        return Odometry(self.now_s(), self._odom.pose, self._odom.cov.copy())

    def status(self) -> BaseStatus:
        if self.plant.fault:
            state = BaseState.FAULT
        elif self.drivetrain.busy:
            state = BaseState.MOVING
        else:
            state = BaseState.IDLE
        return BaseStatus(state, self.plant.fault, self.plant.battery_v())

    def now_s(self) -> float:
        return self._ticks * self.step_s

    def clear_fault(self) -> None:
        if self.plant.fault and self.plant.guard is not None and self.plant.guard(self.plant.true_pose):
            raise MotionFault(f"fault persists: {self.plant.fault}")
        self.plant.fault = ""

    def close(self) -> None:
        self._closed = True
