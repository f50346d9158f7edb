"""The mission loop: camera -> vision -> controller -> base, and what happened.

One loop for simulation and hardware: only the camera and the base behind it
differ. Every image's measurement, the decision and the odometry are
recorded; in simulation an ``observer`` also records the ground truth, kept
apart from anything the controller sees.

The loop ends when the controller says the run is finished, when the seam is
lost for good, on a link or camera fault (the wheels stopped first), when the
camera has no more frames, or on a stop request (the wheels stopped, the record
kept).

Stop requests come through a :class:`~seamtrack.stopping.StopSwitch` (``stop=``):
while the loop runs, the switch has ``base.emergency_stop`` armed, so a request —
from a signal's watcher thread, whatever this thread is blocked in — puts the stop
on the wire at once; the loop polls the flag between its steps and ends
``interrupted``. This loop is the one place that catches ``KeyboardInterrupt`` (for
callers that install no signal handling): nothing else may swallow it.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from seamtrack.camera import Camera, CameraError
from seamtrack.control.controller import Controller
from seamtrack.messages import Decision, Measurement, Move, SeamAhead, Truth, Twist
from seamtrack.robot.base import Base, LinkError, Odometry
from seamtrack.sensor.model import SensorHead
from seamtrack.stopping import StopSwitch
from seamtrack.vision.exposure import next_exposure
from seamtrack.vision.measure import measure

__all__ = ["MissionParams", "ImageRecord", "RunResult", "run_mission", "Controller"]


@dataclass(frozen=True)
class MissionParams:
    """Timing of the loop.

    ``image_time_s`` is what one picture costs a stop-and-go method (capture
    and process) before it can move again — by default the same as a frame of
    the continuous tracker, so that both are given the same time per image;
    ``frame_period_s`` is the camera's frame period in continuous tracking and
    ``latency_s`` the time from capture to the command taking effect
    (processing and the link).
    """

    image_time_s: float = 0.04
    frame_period_s: float = 0.04
    latency_s: float = 0.015
    move_timeout_s: float = 60.0
    max_images: int = 20000
    max_time_s: float = 3600.0
    #: a run that has seen no seam in any image for this long (the robot's clock) ends ``lost``:
    #: nothing to follow (placed off the seam, a seamless skin, a head that sees nothing); a
    #: start-up search (the stepwise 90°/180° turns: under 10 s) fits well inside it
    no_seam_timeout_s: float = 30.0

    def __post_init__(self) -> None:
        if not (self.frame_period_s > 0 and 0 <= self.latency_s < self.frame_period_s):
            raise ValueError("need frame_period_s > 0 and 0 <= latency_s < frame_period_s")
        if not self.no_seam_timeout_s > 0:
            raise ValueError("need no_seam_timeout_s > 0")


@dataclass(frozen=True)
class ImageRecord:
    """One picture of a run and what was done with it."""

    index: int
    t_s: float
    measurement: Measurement
    odometry: Odometry
    decision: Decision
    truth: Truth | None = None  # simulation only: what the observer says was true at the capture
    vision_ms: float = math.nan
    control_ms: float = math.nan


@dataclass
class RunResult:
    """How a run went."""

    controller: str
    records: list[ImageRecord] = field(default_factory=list)
    ended: str = ""  # finished | lost | fault | camera | interrupted | limit
    reason: str = ""
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0

    @property
    def completed(self) -> bool:
        return self.ended == "finished"

    @property
    def lost(self) -> bool:
        return self.ended == "lost"

    @property
    def odometry_path_mm(self) -> float:
        xy = np.array([r.odometry.pose.xy for r in self.records]) if self.records else np.zeros((0, 2))
        return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()) if len(xy) > 1 else 0.0


def _execute(base: Base, decision: Decision, params: MissionParams) -> None:
    for action in decision.actions:
        if isinstance(action, Move):
            base.move(action.forward_mm, action.left_mm, action.yaw)
            if not base.wait_until_idle(params.move_timeout_s):
                raise LinkError(f"a move did not finish within {params.move_timeout_s:g} s")
        elif isinstance(action, Twist):
            base.drive(action.vx, action.vy, action.omega)
        else:
            raise TypeError(f"unknown action {action!r}")


def _control_exposure(camera: Camera, m: Measurement, head: SensorHead, image: np.ndarray) -> None:
    """Keep the stripes' peak in the camera's range for the next frame (vision.exposure)."""
    ctl = camera.exposure_control()  # None: a camera without exposure control (the interface's default)
    if ctl is None:
        return
    px = [s.pixels for s in m.stripes if s.n_points]
    clipped = 0.0
    if px:
        uv = np.rint(np.concatenate(px)).astype(int)
        clipped = float(np.mean(image[uv[:, 1], uv[:, 0]] >= head.camera.max_value))
    levels = [s.level for s in m.stripes if s.level > 0]
    level = sorted(levels)[len(levels) // 2] if levels else 0.0
    exp, power = next_exposure(
        level,
        max_value=head.camera.max_value,
        exposure_s=ctl.exposure_s,
        exposure_limits_s=ctl.exposure_limits_s,
        laser_power=ctl.laser_power,
        power_limits=ctl.power_limits,
        saturated="saturated" in m.reason,
        dark="dark" in m.reason,
        clipped=clipped,
    )
    if exp != ctl.exposure_s or power != ctl.laser_power:
        camera.set_exposure(exp, power)


def _no_seam_reason(result: RunResult, note: str) -> str:
    n = len(result.records)
    return (
        f"no seam seen in any of the {n} image{'s' if n != 1 else ''} (nothing to follow: the robot off "
        f"the seam, a seamless skin, or a head that sees nothing); the controller: {note}"
    )


def run_mission(
    camera: Camera,
    base: Base,
    controller: Controller,
    head: SensorHead,
    *,
    params: MissionParams = MissionParams(),
    observer: Callable[[], Truth] | None = None,
    on_image: Callable[[ImageRecord], None] | None = None,
    on_frame: Callable[[ImageRecord, Any], None] | None = None,
    measure_fn: Callable[..., Measurement] = measure,
    stop: StopSwitch | None = None,
    until: Callable[[ImageRecord], str] | None = None,
) -> RunResult:
    """Run the tracking loop until it ends; never raises for a fault, Ctrl-C or a lost seam.

    ``observer`` (simulation only) is called at each capture and the
    :class:`Truth` it returns is stored beside the record; ``on_image`` is called with every record as it is
    made (progress display, the results database); ``on_frame`` with every
    record and the camera :class:`Frame` it was measured from (the run's log,
    which keeps the pixels; the record does not). ``stop``: the run's stop switch (module
    notes); a request made before the call ends the run before its first image.
    ``until(record)`` may end the run early: a non-empty reason ends it as
    ``limit`` (a partial lap, say).
    """
    result = RunResult(controller=controller.name)
    t_wall = time.perf_counter()
    t0 = base.now_s()
    seen_seam = False  # has any image shown a seam? a run that never saw one did not finish anything
    ahead: SeamAhead | None = None  # where the last decision expects the seam in the next picture

    def stopping() -> bool:
        if stop is not None and stop.requested:
            result.ended, result.reason = "interrupted", stop.reason
            return True
        return False

    armed = stop.armed(base.emergency_stop) if stop is not None else contextlib.nullcontext()
    armed.__enter__()
    try:
        while True:
            if stopping():
                break
            if len(result.records) >= params.max_images or base.now_s() - t0 > params.max_time_s:
                result.ended, result.reason = "limit", "image or time limit reached"
                break
            frame = camera.capture()
            if frame is None:
                result.ended, result.reason = "camera", "the camera has no more frames"
                break
            truth = observer() if observer is not None else None
            odom = base.odometry()
            tv = time.perf_counter()
            # where the controller's map expects the seam, placed in this picture by odometry
            # (a lone crossing on it has its gap read across the map's direction)
            if ahead is not None:
                m = measure_fn(frame.image, head, seam_hint=ahead.hint_at(odom.pose))
            else:
                m = measure_fn(frame.image, head)
            _control_exposure(camera, m, head, frame.image)
            tc = time.perf_counter()
            decision = controller.decide(m, odom.pose)
            ahead = decision.seam_ahead
            te = time.perf_counter()
            rec = ImageRecord(
                len(result.records), base.now_s() - t0, m, odom, decision, truth, (tc - tv) * 1000.0, (te - tc) * 1000.0
            )
            result.records.append(rec)
            seen_seam = seen_seam or m.case != "none"
            if on_image is not None:
                on_image(rec)
            if on_frame is not None:
                on_frame(rec, frame)
            if stopping():
                break
            if decision.finished or decision.lost:
                base.stop()
                result.ended = "finished" if decision.finished and seen_seam else "lost"
                result.reason = decision.note if seen_seam else _no_seam_reason(result, decision.note)
                break
            if not seen_seam and rec.t_s > params.no_seam_timeout_s:
                base.stop()
                result.ended, result.reason = "lost", _no_seam_reason(result, decision.note)
                break
            if until is not None and (why := until(rec)):
                base.stop()
                result.ended, result.reason = "limit", why
                break
            if controller.continuous:
                base.wait(params.latency_s)
                _execute(base, decision, params)
                base.wait(params.frame_period_s - params.latency_s)
            else:
                _execute(base, decision, params)
                base.wait(params.image_time_s)
    except KeyboardInterrupt:
        result.ended, result.reason = "interrupted", "stopped by the operator (Ctrl-C)"
        if stop is not None:
            stop.request(result.reason, signum=2)
    except LinkError as exc:
        result.ended, result.reason = "fault", str(exc)
    except CameraError as exc:
        result.ended, result.reason = "fault", f"camera: {exc}"
    except Exception as exc:  # noqa: BLE001 - a bug must still stop the wheels and keep the record
        result.ended, result.reason = "fault", f"internal error: {type(exc).__name__}: {exc}"
    finally:
        # A stop request outranks the fault it caused (a motion command refused after
        # the emergency stop): the run ended because it was asked to.
        if result.ended in ("", "fault"):
            stopping()
        try:
            base.stop()
        except Exception:  # noqa: BLE001 - stopping must never hide how the run ended
            pass
        armed.__exit__(None, None, None)
    result.sim_time_s = base.now_s() - t0
    result.wall_time_s = time.perf_counter() - t_wall
    return result
