"""Conformance checkers for the three things a new backend brings: a base, a camera, a controller.

As Gymnasium's ``check_env``: run a new implementation through them before
trusting it in a mission. Each raises :class:`ConformanceError` (an
``AssertionError``) naming the check that failed and what was seen; each
returns the names of the checks it ran.

- :func:`check_base` — a :class:`~seamtrack.robot.base.Base`. It MOVES the
  robot: up to ``2 x max_speed x 1 s`` forward (300 mm on the reference
  robot), 100 mm forward and 50 mm left with a quarter turn, a few seconds
  of driving at full speed. On hardware: a clear floor, or the wheels off the
  ground (the odometry is what is checked).
- :func:`check_camera` — a :class:`~seamtrack.camera.Camera`: frames of one
  camera's pixels, time stamps that advance, an end or an error that says why.
- :func:`check_controller` — a :class:`~seamtrack.control.controller.Controller`,
  on measurements made by hand (:mod:`seamtrack.messages.examples`): the
  types it answers with, that it follows a seam straight ahead, corrects
  towards one off to the side, searches or stops when it sees none, and
  answers the same pictures the same way.

The conformance suite (``tests/robot/test_base_conformance.py``,
``tests/test_checks.py``) runs the simulated, serial, folder and OpenCV
backends and both controllers through them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from seamtrack.camera import Camera, Frame
from seamtrack.control.controller import Controller
from seamtrack.geometry import Pose2
from seamtrack.messages import Decision, Measurement, Move, Twist
from seamtrack.messages.examples import measurement, straight_line
from seamtrack.robot.base import Base, BaseState, Odometry

__all__ = ["ConformanceError", "BaseTolerances", "BASE_CHECKS", "CONTROLLER_CHECKS", "check_base",
           "check_camera", "check_controller"]


class ConformanceError(AssertionError):
    """An implementation does not do what its interface promises; the message says which check and what was seen."""


def _require(ok: bool, check: str, what: str) -> None:
    if not ok:
        raise ConformanceError(f"{check}: {what}")


# --- bases -----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class BaseTolerances:
    """How closely a base must do what it is told.

    ``pos_mm`` and ``yaw`` (rad): where a relative move ends by the base's own
    odometry, against where it was sent — its motion controller's closing
    tolerance plus one encoder count. ``clock_s``: how closely ``wait(dt)``
    advances ``now_s()``. ``speed_rel``: the cruise speed against the limit
    under a velocity command. ``battery_v``: the (low, high) range a battery
    report must lie in, or None for a base that reports none.
    """

    pos_mm: float
    yaw: float
    clock_s: float = 0.005
    speed_rel: float = 0.01
    battery_v: tuple[float, float] | None = None


def _starts_idle_at_the_odom_origin(base: Base, tol: BaseTolerances) -> None:
    odo = base.odometry()
    _require(isinstance(odo, Odometry), "starts_idle", f"odometry() gave {type(odo).__name__}, not Odometry")
    _require((odo.pose.x, odo.pose.y, odo.pose.yaw) == (0.0, 0.0, 0.0), "starts_idle",
             f"odometry starts at {odo.pose}, not the odom origin")
    _require(base.status().state is BaseState.IDLE, "starts_idle", f"a new base is {base.status().state}, not IDLE")


def _forward_move_ends_where_commanded(base: Base, tol: BaseTolerances) -> None:
    base.move(150.0, 0.0, 0.0)
    _require(base.status().state is BaseState.MOVING, "forward_move", "a move started, but the base is not MOVING")
    _require(base.wait_until_idle(10.0), "forward_move", "a 150 mm move did not finish within 10 s")
    p = base.odometry().pose
    _require(math.hypot(p.x - 150.0, p.y) <= tol.pos_mm, "forward_move",
             f"a 150 mm move ended at ({p.x:.3f}, {p.y:.3f}) mm, not within {tol.pos_mm} mm of (150, 0)")


def _combined_move_translates_then_turns(base: Base, tol: BaseTolerances) -> None:
    base.move(100.0, 50.0, math.pi / 2)
    _require(base.wait_until_idle(15.0), "combined_move", "a move of (100, 50) mm and 90° did not finish within 15 s")
    p = base.odometry().pose
    _require(max(abs(p.x - 100.0), abs(p.y - 50.0)) <= tol.pos_mm, "combined_move",
             f"translation first: ended at ({p.x:.3f}, {p.y:.3f}) mm, not within {tol.pos_mm} mm of (100, 50)")
    _require(abs(math.remainder(p.yaw - math.pi / 2, 2 * math.pi)) <= tol.yaw, "combined_move",
             f"then the turn: heading {math.degrees(p.yaw):.3f}°, not 90° within {math.degrees(tol.yaw):.3f}°")


def _move_without_time_does_not_finish(base: Base, tol: BaseTolerances) -> None:
    d = 2.0 * base.limits.max_speed_mm_s * 1.0  # twice what the speed limit allows in the 1 s waited
    base.move(d, 0.0, 0.0)
    _require(not base.wait_until_idle(1.0), "move_needs_time",
             f"a {d:.0f} mm move finished within 1 s at a {base.limits.max_speed_mm_s:g} mm/s limit")
    _require(base.status().state is BaseState.MOVING, "move_needs_time", "a move under way is not MOVING")


def _drive_holds_a_velocity_within_the_limits(base: Base, tol: BaseTolerances) -> None:
    lim = base.limits
    base.drive(10.0 * lim.max_speed_mm_s, 0.0, 0.0)  # far over the limit: scaled down to it
    base.wait(lim.max_speed_mm_s / lim.max_accel_mm_s2 + 0.5)  # the ramp up, then cruise
    a = base.odometry()
    base.wait(1.0)
    b = base.odometry()
    v = (b.pose.x - a.pose.x) / (b.t_s - a.t_s)
    _require(abs(v - lim.max_speed_mm_s) <= tol.speed_rel * lim.max_speed_mm_s, "drive_within_limits",
             f"commanded 10x the speed limit, cruised at {v:.2f} mm/s, not the limit {lim.max_speed_mm_s:g} mm/s")


def _stop_ramps_to_rest(base: Base, tol: BaseTolerances) -> None:
    base.drive(0.0, 100.0, 0.0)
    base.wait(0.5)
    base.stop()
    _require(base.wait_until_idle(2.0), "stop", "after stop() the base was not idle within 2 s")
    y = base.odometry().pose.y
    base.wait(0.5)
    y2 = base.odometry().pose.y
    _require(abs(y2 - y) <= 1e-9, "stop", f"at rest after stop(), yet it moved {y2 - y:.3g} mm in 0.5 s")


def _time_passes_only_as_waited(base: Base, tol: BaseTolerances) -> None:
    t0 = base.now_s()
    base.wait(0.25)
    dt = base.now_s() - t0
    _require(abs(dt - 0.25) <= tol.clock_s, "clock", f"wait(0.25) advanced now_s() by {dt:.4f} s")


def _odometry_covariance_is_symmetric_and_grows(base: Base, tol: BaseTolerances) -> None:
    base.move(200.0, 0.0, 0.0)
    base.wait_until_idle(10.0)
    c1 = base.odometry().cov
    base.move(0.0, 0.0, math.pi / 2)
    base.wait_until_idle(10.0)
    c2 = base.odometry().cov
    _require(c2.shape == (3, 3) and np.allclose(c2, c2.T, atol=1e-9), "covariance", "the covariance is not symmetric 3x3")
    _require(bool(np.all(np.linalg.eigvalsh(c2) >= -1e-9)), "covariance", "the covariance is not positive semidefinite")
    _require(c2[2, 2] > c1[2, 2] > 0, "covariance",
             f"the heading variance did not grow with a move and a turn ({c1[2, 2]:.3g} then {c2[2, 2]:.3g} rad²)")


def _status_reports_the_battery(base: Base, tol: BaseTolerances) -> None:
    if tol.battery_v is None:
        return
    base.wait(1.1)  # the MCU reports the battery every second
    v = base.status().battery_v
    lo, hi = tol.battery_v
    _require(v is not None and lo <= v <= hi, "battery", f"battery {v!r} V, not within {lo}-{hi} V")


def _bad_durations_are_refused(base: Base, tol: BaseTolerances) -> None:
    for call, what in ((lambda: base.wait(-1.0), "wait(-1)"), (lambda: base.move(math.nan, 0.0, 0.0), "move(nan)")):
        try:
            call()
        except ValueError:
            continue
        raise ConformanceError(f"bad_input: {what} was accepted, not refused with a ValueError")


def _stop_and_close_are_safe_to_repeat(base: Base, tol: BaseTolerances) -> None:
    base.stop()
    base.stop()
    base.close()
    base.close()


#: The checks :func:`check_base` runs, by name, each on a fresh base.
BASE_CHECKS: dict[str, Callable[[Base, BaseTolerances], None]] = {
    "starts_idle_at_the_odom_origin": _starts_idle_at_the_odom_origin,
    "forward_move_ends_where_commanded": _forward_move_ends_where_commanded,
    "combined_move_translates_then_turns": _combined_move_translates_then_turns,
    "move_without_time_does_not_finish": _move_without_time_does_not_finish,
    "drive_holds_a_velocity_within_the_limits": _drive_holds_a_velocity_within_the_limits,
    "stop_ramps_to_rest": _stop_ramps_to_rest,
    "time_passes_only_as_waited": _time_passes_only_as_waited,
    "odometry_covariance_is_symmetric_and_grows": _odometry_covariance_is_symmetric_and_grows,
    "status_reports_the_battery": _status_reports_the_battery,
    "bad_durations_are_refused": _bad_durations_are_refused,
    "stop_and_close_are_safe_to_repeat": _stop_and_close_are_safe_to_repeat,
}


def check_base(make_base: Callable[[], Base], tol: BaseTolerances, *,
               only: Sequence[str] | None = None) -> list[str]:
    """Run a Base implementation through :data:`BASE_CHECKS` (or the ``only`` ones),
    each on a fresh base from ``make_base()``, closed afterwards."""
    names = list(BASE_CHECKS) if only is None else list(only)
    for name in names:
        check = BASE_CHECKS[name]
        base = make_base()
        _require(isinstance(base, Base), name, f"make_base() gave {type(base).__name__}, not a Base")
        try:
            check(base, tol)
        finally:
            base.close()
    return names


# --- cameras ---------------------------------------------------------------------------------------

def check_camera(camera: Camera, *, frames: int = 3, ends: bool = False,
                 size: tuple[int, int] | None = None) -> list[str]:
    """Run a Camera through its interface: ``frames`` captures, then (``ends``) the end.

    Every capture must be a :class:`Frame` of one channel, shape (H, W), uint8
    or uint16 (camera pixels: what the vision takes), the same size each time
    (``size`` = (width, height) when given: the head's calibrated camera);
    time stamps finite and strictly increasing; ``source`` a string.
    ``ends``: the camera is a finite source (a folder), and once it has no
    more frames ``capture()`` returns None, and goes on doing so. The camera
    is closed at the end (twice: closing must be safe to repeat).
    """
    ran = ["frames", "time_stamps"]
    shape = None
    last_t = -math.inf
    try:
        for i in range(frames):
            f = camera.capture()
            _require(isinstance(f, Frame), "frames", f"capture #{i} gave {type(f).__name__}, not a Frame")
            assert f is not None
            img = f.image
            _require(isinstance(img, np.ndarray) and img.ndim == 2, "frames",
                     f"frame #{i}: pixels must be a single-channel (H, W) array, got "
                     f"{getattr(img, 'shape', type(img).__name__)}")
            _require(img.dtype in (np.uint8, np.uint16), "frames", f"frame #{i}: dtype {img.dtype}, not uint8/uint16")
            if size is not None:
                _require((img.shape[1], img.shape[0]) == tuple(size), "frames",
                         f"frame #{i} is {img.shape[1]} x {img.shape[0]} px, the head's camera {size[0]} x {size[1]}")
            _require(shape is None or img.shape == shape, "frames", f"frame #{i} changed size: {img.shape} after {shape}")
            shape = img.shape
            _require(isinstance(f.t_s, float) and math.isfinite(f.t_s), "time_stamps",
                     f"frame #{i}: time stamp {f.t_s!r} is not a finite float")
            _require(f.t_s > last_t, "time_stamps", f"frame #{i}: time stamp {f.t_s} after {last_t}: not increasing")
            last_t = f.t_s
            _require(isinstance(f.source, str), "frames", f"frame #{i}: source {f.source!r} is not a string")
        if ends:
            ran.append("end")
            for _ in range(2):
                rest = camera.capture()
                _require(rest is None, "end", f"a finite camera past its last frame gave {type(rest).__name__}, not None")
    finally:
        camera.close()
        camera.close()
    ran.append("close")
    return ran


# --- controllers -----------------------------------------------------------------------------------

def _actions_ok(d: object, check: str, continuous: bool) -> Decision:
    _require(isinstance(d, Decision), check, f"decide() gave {type(d).__name__}, not a Decision")
    assert isinstance(d, Decision)
    for a in d.actions:
        _require(isinstance(a, (Move, Twist)), check, f"an action {a!r} is neither a Move nor a Twist")
        if continuous:
            _require(isinstance(a, Twist), check, f"a continuous controller answered with a Move ({a!r}): the "
                                                  "mission holds velocities for one frame, it does not wait for moves")
    return d


def _forward_of(d: Decision) -> float:
    return sum(a.forward_mm if isinstance(a, Move) else a.vx for a in d.actions)


def _left_of(d: Decision) -> float:
    return sum(a.left_mm if isinstance(a, Move) else a.vy for a in d.actions)


def _attributes(make: Callable[[], Controller]) -> None:
    c = make()
    _require(isinstance(getattr(c, "name", None), str) and bool(c.name), "attributes", "name must be a non-empty str")
    _require(isinstance(getattr(c, "continuous", None), bool), "attributes", "continuous must be a bool")
    _require(callable(getattr(c, "decide", None)), "attributes", "decide(m, pose) is missing")


def _pictures(c: Controller, ms: Sequence[Measurement], check: str) -> list[Decision]:
    out = []
    for m in ms:
        d = _actions_ok(c.decide(m, Pose2()), check, c.continuous)
        out.append(d)
        if d.finished or d.lost:
            break
    return out


def _follows_a_seam_straight_ahead(make: Callable[[], Controller]) -> None:
    c = make()
    ds = _pictures(c, [measurement(straight_line(math.pi / 2, 0.0))] * 5, "follows_straight_ahead")
    _require(not any(d.finished or d.lost for d in ds), "follows_straight_ahead",
             "on a seam straight ahead it ended the run")
    _require(not any(d.search for d in ds), "follows_straight_ahead", "on a seam straight ahead it searched")
    _require(_forward_of(ds[-1]) > 0, "follows_straight_ahead", "on a seam straight ahead it did not go forward")


def _corrects_towards_a_seam_to_the_side(make: Callable[[], Controller]) -> None:
    for side in (1.0, -1.0):
        c = make()
        ds = _pictures(c, [measurement(straight_line(math.pi / 2, 5.0 * side))] * 3, "corrects_towards_the_seam")
        _require(not any(d.finished or d.lost or d.search for d in ds), "corrects_towards_the_seam",
                 "with a seam 5 mm to the side it searched or ended the run")
        _require(_left_of(ds[0]) * side > 0, "corrects_towards_the_seam",
                 f"with the seam 5 mm to the {'left' if side > 0 else 'right'} its first answer does not move O "
                 "towards it")


def _searches_or_stops_when_no_seam_is_seen(make: Callable[[], Controller]) -> None:
    c = make()
    ds = _pictures(c, [measurement()] * 3, "no_seam")
    _require(all(d.search or d.finished or d.lost for d in ds), "no_seam",
             "with no seam in sight it neither searched nor ended the run")


def _same_pictures_same_answers(make: Callable[[], Controller]) -> None:
    seq = ([measurement(straight_line(math.radians(87.0), -2.0))] * 3
           + [measurement(straight_line(math.radians(92.0), 1.0))] * 3)
    a, b = _pictures(make(), seq, "deterministic"), _pictures(make(), seq, "deterministic")
    _require(a == b, "deterministic", "two fresh controllers answered the same pictures differently")


#: The checks :func:`check_controller` runs, by name, each on fresh controllers.
CONTROLLER_CHECKS: dict[str, Callable[[Callable[[], Controller]], None]] = {
    "attributes": _attributes,
    "follows_a_seam_straight_ahead": _follows_a_seam_straight_ahead,
    "corrects_towards_a_seam_to_the_side": _corrects_towards_a_seam_to_the_side,
    "searches_or_stops_when_no_seam_is_seen": _searches_or_stops_when_no_seam_is_seen,
    "same_pictures_same_answers": _same_pictures_same_answers,
}


def check_controller(make_controller: Callable[[], Controller], *, only: Sequence[str] | None = None) -> list[str]:
    """Run a controller through :data:`CONTROLLER_CHECKS` (or the ``only`` ones), each on
    fresh controllers from ``make_controller()``, fed the reference head's measurements
    of straight seams (:mod:`seamtrack.messages.examples`) at the odom origin."""
    names = list(CONTROLLER_CHECKS) if only is None else list(only)
    for name in names:
        CONTROLLER_CHECKS[name](make_controller)
    return names
