"""One run, assembled by the library: rig, controller, recording, mission, summary.

:class:`RunSpec` says everything a run is (world, controller, noise, seed,
start, limits, what is recorded); :func:`run` builds the rig (camera, base
and the link between them, simulated or the robot's), the controller from
the sensor head and the motion limits, and the recording, runs the mission
and returns a :class:`RunOutcome` whose :meth:`~RunOutcome.summary_json` is
the object ``seamtrack run --json`` prints. The command line, the campaigns,
the benchmarks and the tests all go through here, so a run means one thing
wherever it is started.

A simulated run is fully determined by its spec: the same spec gives the
same images, the same moves and the same ``images.csv``.

Errors a user can fix (an unknown world, a missing sensor file, a run folder
that cannot be made, a database that will not open) raise
:class:`RunSetupError` with one line that says what is wrong; nothing has
moved by then.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

from seamtrack.configfile import ConfigError
from seamtrack.recording import (
    Recording,
    RecordingError,
    default_log_every,
    sensor_text_of,
    start_recording,
)

if TYPE_CHECKING:
    from seamtrack.mission import RunResult
    from seamtrack.sensor.model import SensorHead
    from seamtrack.sim.world import World

__all__ = [
    "CONTROLLERS",
    "NOISE_PROFILES",
    "RunOutcome",
    "RunSetupError",
    "RunSpec",
    "declared_edge_break",
    "make_controller",
    "open_hardware",
    "run",
    "run_trace",
]

CONTROLLERS = ("stepwise", "continuous")
NOISE_PROFILES = ("ideal", "realistic", "harsh", "randomized")  # sim.noise.PROFILES


class RunSetupError(Exception):
    """The run cannot be set up as specified (one line, for the user; nothing has moved)."""


@dataclass(frozen=True)
class RunSpec:
    """Everything one run is.

    Simulation (``camera == base == "sim"``): ``world`` is a built-in world's
    name or a world file; ``noise`` and ``seed`` fix every random draw of the
    renderer and the slipping base. ``start_offset_mm`` / ``start_yaw_deg``
    place the robot relative to the seam point nearest the world's start (O
    that far to the seam's left, heading that far counter-clockwise of the
    seam's direction; both None: the world's own start pose).
    ``max_speed_mm_s`` replaces the robot's speed limit (the controller is
    built for it), ``max_accel_mm_s2`` / ``max_yaw_accel_deg_s2`` its
    acceleration limits (held to the robot file's traction, robot.traction),
    ``frame_rate_hz`` the camera's frame rate (and a stop-and-go image's
    time), ``latency_ms`` the capture-to-command time; ``frame_timing``,
    ``transfer_ms``, ``clock_skew_ms`` and ``blur_limit_px`` time and expose
    the simulated picture as a real camera's (sim.timing); ``max_time_s`` /
    ``max_images`` end the run early (``ended == "limit"``), and so does ``max_seam_mm`` (simulation
    only): once O has truly advanced that far along the seam — a partial lap
    of the same length for every controller, however fast it goes.

    Recording: ``record`` (the results database at ``db_path``), ``write_log``
    (the MCAP log at ``mcap_path``, default ``OUT/run.mcap``), ``live``
    (host, port of the Foxglove server), ``write_folder`` (summary.json,
    images.csv and the charts in ``out_dir``, default
    ``runs/WORLD-CONTROLLER-NOISE-sSEED``).
    """

    world: str = "paper-sawtooth"
    controller: str = "stepwise"
    noise: str = "realistic"
    seed: int = 1
    link: str = "direct"
    camera: str = "sim"
    skip_unreadable: bool = False  # a folder camera skips the image files it cannot read (counted in the summary)
    base: str = "sim"
    ambient: bool = True
    seam: str = "auto"  # auto | closed | open
    edge_break: str | None = None  # the part's edge break callout; None: the world's (simulation) or sharp
    sensor_path: str | None = None
    robot_path: str | None = None
    # simulation: the head that renders (the physical head), given exactly; None: the vision's head off by
    # the noise profile's calibration residuals (drawn with the seed). A gauge study fixes it across runs.
    true_sensor_path: str | None = None
    # traceability (docs/records.md): which part and seam were measured, and by whom
    part: str | None = None
    seam_id: str | None = None
    operator: str | None = None
    start_offset_mm: float | None = None
    start_yaw_deg: float | None = None
    max_speed_mm_s: float | None = None
    max_accel_mm_s2: float | None = None
    max_yaw_accel_deg_s2: float | None = None
    frame_rate_hz: float | None = None
    # simulation: the picture's timing (sim.timing: of its exposure's mid-time, transfer_ms old, the
    # camera's clock clock_skew_ms behind the odometry's); off: a picture of the instant it is read
    frame_timing: bool = False
    transfer_ms: float = 2.0
    clock_skew_ms: float = 0.0
    latency_ms: float | None = None  # capture to command (vision, control, link); None: the mission's
    # simulation: the camera's exposure held short enough that the skin moves at most this many pixels
    # during it at the robot's top speed (sim.timing.blur_bounded_exposure_s); None: the camera's own range
    blur_limit_px: float | None = None
    max_time_s: float | None = None
    max_images: int | None = None
    max_seam_mm: float | None = None
    out_dir: Path | None = None
    write_folder: bool = True
    record: bool = True
    db_path: Path | None = None
    tolerances_path: str | None = None
    write_log: bool = True
    mcap_path: Path | None = None
    log_every: int | None = None
    live: tuple[str, int] | None = None

    @property
    def simulated(self) -> bool:
        return self.camera == "sim" and self.base == "sim"

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLERS:
            raise RunSetupError(f"controller: unknown {self.controller!r} (expected {' or '.join(CONTROLLERS)})")
        if self.noise not in NOISE_PROFILES:
            raise RunSetupError(f"noise: unknown profile {self.noise!r} (expected {', '.join(NOISE_PROFILES)})")
        if self.seam not in ("auto", "closed", "open"):
            raise RunSetupError(f"seam: expected auto, closed or open, got {self.seam!r}")
        if (self.camera == "sim") != (self.base == "sim"):
            raise RunSetupError(
                "--camera sim and --base sim go together (the simulated camera sees the simulated robot)"
            )
        for name in (
            "max_speed_mm_s",
            "max_accel_mm_s2",
            "max_yaw_accel_deg_s2",
            "frame_rate_hz",
            "max_time_s",
            "max_seam_mm",
            "blur_limit_px",
        ):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise RunSetupError(f"{name}: must be a positive number, got {v!r}")
        for name in ("transfer_ms", "latency_ms"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v >= 0):
                raise RunSetupError(f"{name}: must be a number >= 0, got {v!r}")
        for name in ("start_offset_mm", "start_yaw_deg", "clock_skew_ms"):
            v = getattr(self, name)
            if v is not None and not math.isfinite(v):
                raise RunSetupError(f"{name}: must be a finite number, got {v!r}")
        if self.true_sensor_path is not None and not self.simulated:
            raise RunSetupError("true_sensor_path: needs the simulation (on the robot the head is what it is)")
        if self.clock_skew_ms and not self.frame_timing:
            raise RunSetupError("clock_skew_ms: needs frame_timing (the skew is part of the picture's timing)")
        if (self.frame_timing or self.blur_limit_px is not None) and not self.simulated:
            raise RunSetupError("frame_timing, blur_limit_px: need the simulation (a real camera is timed as it is)")
        if self.max_seam_mm is not None and not self.simulated:
            raise RunSetupError("max_seam_mm: needs the simulation (it is judged on the true pose)")
        if self.max_images is not None and self.max_images < 1:
            raise RunSetupError(f"max_images: must be at least 1, got {self.max_images!r}")


@dataclass
class RunOutcome:
    """How a run went: the mission's result, its summary and where things were written."""

    spec: RunSpec
    result: RunResult
    summary: dict
    recording: Recording
    out_dir: Path | None
    head: SensorHead  # the sensor head the vision measured with
    warning: str | None = None
    files: list[Path] = field(default_factory=list)
    world: World | None = None  # the simulated world, None on the robot
    charts: bool = True  # the run folder's charts drawn (not after a stop request: finish quickly)

    def summary_json(self) -> dict:
        """The object ``seamtrack run --json`` prints: the summary and where the run was recorded."""
        return {**self.summary, **self.recording.describe()}


def make_controller(name: str, head, closed: bool, limits, *, frame_period_s: float = 0.04, odometry=None):
    """The controller ``name`` for this sensor head and these motion limits.

    The stepwise method's image centre is the head's (stripe ``b``); the
    continuous tracker looks at the rear stripe, turns about the stripes'
    centre and plans within the base's speed, acceleration and turn limits,
    its clock ticking once a picture at the camera's ``frame_period_s``, and
    believes the robot file's ``odometry`` (an OdometryNoise; None: its defaults) on
    how far a turn in place drifts.
    """
    if name == "stepwise":
        from seamtrack.control.stepwise import StepwiseController, StepwiseParams

        return StepwiseController(StepwiseParams(b_mm=head.image_centre_x_mm, closed_seam=closed))
    if name != "continuous":
        raise ValueError(f"unknown controller {name!r}")
    from seamtrack.control.continuous import ContinuousController, ContinuousParams

    return ContinuousController(
        ContinuousParams.from_head(head, limits, closed_seam=closed, frame_period_s=frame_period_s, odometry=odometry)
    )


def _sensor_text(spec: RunSpec, head) -> str:
    """The head file kept with the run (for replay): the one given, with the simulated
    calibration's stated uncertainty added where the file states none (what the vision used)."""
    text = sensor_text_of(spec.sensor_path)
    unc = getattr(head, "uncertainty", None)
    if not spec.simulated or unc is None or "[uncertainty" in text:
        return text
    from seamtrack.sensor.head_file import uncertainty_lines

    cov = (unc.names, unc.matrix()) if unc.names else None
    return text.rstrip("\n") + "\n\n" + "\n".join(uncertainty_lines(unc.as_dict(), cov)) + "\n"


def declared_edge_break(world):
    """The edge break a simulated part is drawn with (its world file's finish), as a user gives it
    from the drawing: sharp where there is no world (the robot on a real part, unless told) or no
    seam, None where its seams are finished differently (one ``measure`` setting will not do)."""
    from seamtrack.vision.edge_break import EdgeBreak

    finishes = {
        ("sharp", 0.0) if s.edge.width <= 0 else (s.edge.kind, s.edge.width)
        for s in (world.seams if world is not None else ())
    }
    if not finishes:
        return EdgeBreak()
    return EdgeBreak(*finishes.pop()) if len(finishes) == 1 else None


def run_trace(spec: RunSpec):
    """The traceability record (seamtrack.traceability.Trace) of the run ``spec`` describes: its part,
    seam and operator, the robot's and head's serials, the calibration the vision measures with.
    RunSetupError when a file cannot be read; an expired calibration is in ``Trace.warnings()``."""
    from seamtrack.robot.config import default_robot_text
    from seamtrack.traceability import TraceError, trace_of

    try:
        robot_text = default_robot_text() if spec.robot_path is None else Path(spec.robot_path).read_text("utf-8")
        return trace_of(
            sensor_text=sensor_text_of(spec.sensor_path),
            robot_text=robot_text,
            part=spec.part,
            seam_id=spec.seam_id,
            operator=spec.operator,
        )
    except (OSError, UnicodeDecodeError, RecordingError, TraceError) as exc:
        raise RunSetupError(f"traceability: {exc}") from None


def _load(spec: RunSpec):
    from seamtrack.records.tolerances import load_tolerances
    from seamtrack.robot.config import load_robot_config
    from seamtrack.sensor.config import load_sensor_config
    from seamtrack.sim.world_file import load_world

    try:
        head = load_sensor_config(spec.sensor_path)
        robot = load_robot_config(spec.robot_path)
        world = load_world(spec.world) if spec.simulated else None
        true_head = load_sensor_config(spec.true_sensor_path) if spec.true_sensor_path is not None else None
        if spec.record or spec.write_log:  # every settings file is read before the run folder is made
            load_tolerances(spec.tolerances_path)
    except ConfigError as exc:
        raise RunSetupError(str(exc)) from None
    return head, _limited(robot, spec), world, true_head


def _limited(robot, spec: RunSpec):
    """The robot with the spec's speed and acceleration limits, held to its traction."""
    from seamtrack.robot.config import traction_problem

    changes: dict = {}
    if spec.max_speed_mm_s is not None:
        changes["max_speed_mm_s"] = float(spec.max_speed_mm_s)
    if spec.max_accel_mm_s2 is not None:
        changes["max_accel_mm_s2"] = float(spec.max_accel_mm_s2)
    if spec.max_yaw_accel_deg_s2 is not None:
        changes["max_yaw_accel"] = math.radians(spec.max_yaw_accel_deg_s2)
    if not changes:
        return robot
    limits = replace(robot.limits, **changes)
    if robot.traction is not None and (why := traction_problem(limits, robot.traction)):
        raise RunSetupError(f"max_accel_mm_s2: {why}")
    return replace(robot, limits=limits)


def _edge_break(spec: RunSpec, world):
    from seamtrack.vision.edge_break import EdgeBreak

    if spec.edge_break is not None:
        try:
            return EdgeBreak.parse(spec.edge_break)
        except ValueError as exc:
            raise RunSetupError(f"edge_break: {exc}") from None
    # seams finished differently: no single correction, the gap as the light shows it
    return declared_edge_break(world) or EdgeBreak()


def _start_pose(spec: RunSpec, world):
    if spec.start_offset_mm is None and spec.start_yaw_deg is None:
        return None
    from seamtrack.sim.rig import start_near_seam

    try:
        return start_near_seam(world, spec.start_offset_mm or 0.0, math.radians(spec.start_yaw_deg or 0.0))
    except ValueError as exc:
        raise RunSetupError(f"world {world.name!r}: {exc}") from None


def _frame_timing(spec: RunSpec):
    if not spec.frame_timing:
        return None
    from seamtrack.sim.timing import FrameTiming

    return FrameTiming(mid_exposure=True, transfer_s=spec.transfer_ms / 1000.0, skew_s=spec.clock_skew_ms / 1000.0)


def seam_progress_limit(world, limit_mm: float) -> Callable:
    """``until`` for the mission: ends the run once O has truly advanced ``limit_mm`` along the seam
    (evaluate.SeamProgress). Simulation only: it reads the truth the observer recorded, which the
    controller never sees."""
    from seamtrack.evaluate import SeamProgress

    progress = SeamProgress(world)

    def until(rec) -> str:
        if rec.truth is None:
            return ""
        done = progress.update(rec.truth.pose)
        return f"partial lap: {limit_mm:g} mm of seam followed" if done >= limit_mm else ""

    return until


def mission_params(spec: RunSpec):
    """The mission's timing and limits for this spec (the defaults, but for what the spec sets)."""
    from seamtrack.mission import MissionParams

    params = MissionParams()
    changes: dict = {}
    if spec.frame_rate_hz is not None:
        changes["frame_period_s"] = changes["image_time_s"] = 1.0 / spec.frame_rate_hz
    if spec.latency_ms is not None:
        changes["latency_s"] = spec.latency_ms / 1000.0
    if spec.max_time_s is not None:
        changes["max_time_s"] = float(spec.max_time_s)
    if spec.max_images is not None:
        changes["max_images"] = int(spec.max_images)
    try:
        return replace(params, **changes)
    except ValueError as exc:
        raise RunSetupError(f"{'latency_ms' if spec.latency_ms is not None else 'frame_rate_hz'}: {exc}") from None


def _open_hardware(spec: RunSpec, robot):
    return open_hardware(spec.camera, spec.base, robot, skip_unreadable=spec.skip_unreadable)


def open_hardware(camera_spec: str, base_spec: str, robot, *, skip_unreadable: bool = False):
    """The robot's own camera and base (``serial:DEVICE``), opened; :class:`RunSetupError`
    says which could not be (nothing is left open then)."""
    from seamtrack.camera import CameraError, open_camera_spec
    from seamtrack.robot.base import LinkError
    from seamtrack.robot.serial_base import SerialBase

    kind, _, device = base_spec.partition(":")
    if kind != "serial" or not device:
        raise RunSetupError(f"unknown base {base_spec!r}: expected sim or serial:DEVICE")
    try:
        camera = open_camera_spec(camera_spec, skip_unreadable=skip_unreadable)
    except CameraError as exc:
        raise RunSetupError(str(exc)) from None
    try:
        base = SerialBase(device, robot, mode="hardware")
    except (LinkError, ValueError) as exc:
        camera.close()
        raise RunSetupError(str(exc)) from None
    return camera, base


def _folder(out_dir: Path | None) -> Path:
    """The run folder, made whenever the folder or a log in it is written (:func:`run`)."""
    if out_dir is None:
        raise RuntimeError("the run folder was not made")  # the conditions in run() say it always is
    return out_dir


def default_out_dir(spec: RunSpec, world) -> Path:
    """``runs/WORLD-CONTROLLER-NOISE-sSEED`` (``robot`` and ``hw`` on the robot)."""
    tag = world.name if world is not None else "robot"
    return Path("runs") / f"{tag}-{spec.controller}-{spec.noise if spec.simulated else 'hw'}-s{spec.seed}"


def run(
    spec: RunSpec, *, on_image: Callable | None = None, on_live: Callable[[str], None] | None = None, stop=None
) -> RunOutcome:
    """Assemble the run ``spec`` describes, run it to its end and summarise it.

    ``on_image(record)`` is called with every image record as it is made
    (after the recording has taken it), a progress display say; ``on_live``
    is told the live server's address; ``stop`` is the run's stop switch
    (seamtrack.stopping.StopSwitch: the signals the caller installed reach the
    wheels through it, docs/stopping.md). Raises :class:`RunSetupError` before
    anything moves when the spec cannot be set up; a run that starts always
    ends with an outcome (a fault or Ctrl-C is how it ended, not an error).
    """
    from seamtrack.mission import run_mission
    from seamtrack.summary import RunMeta, summarize, write_run_folder
    from seamtrack.vision.measure import measure

    head, robot, world, true_head = _load(spec)
    trace = run_trace(spec)
    edge_break = _edge_break(spec, world)
    if spec.seam == "auto":
        closed = bool(world.seams and world.seams[0].closed) if world is not None else True
    else:
        closed = spec.seam == "closed"
    out_dir = None
    if spec.write_folder or (spec.write_log and spec.mcap_path is None):
        out_dir = spec.out_dir if spec.out_dir is not None else default_out_dir(spec, world)
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RunSetupError(f"cannot make the run folder {out_dir}: {exc.strerror}") from None
    params = mission_params(spec)

    start = None
    if spec.simulated:
        if world.start is None:
            raise RunSetupError(f"world {world.name!r} has no start pose")
        start = _start_pose(spec, world) or world.start
    rig = None
    closers: list = []
    try:
        if spec.simulated:
            from seamtrack.sim.rig import build_sim_rig

            rig = build_sim_rig(
                world,
                head,
                robot,
                noise=spec.noise,
                seed=spec.seed,
                link=spec.link,
                ambient=spec.ambient,
                start=start,
                true_head=true_head,
                timing=_frame_timing(spec),
                blur_limit_px=spec.blur_limit_px,
            )
            camera, base, observer = rig.camera, rig.base, rig.observer
            head = rig.head  # with the simulated calibration's stated uncertainty
        else:
            camera, base = _open_hardware(spec, robot)
            observer = None
            closers = [base.close, camera.close]
        ctl = make_controller(
            spec.controller, head, closed, robot.limits, frame_period_s=params.frame_period_s, odometry=robot.odometry
        )
        mcap_path = None
        if spec.write_log:
            mcap_path = spec.mcap_path if spec.mcap_path is not None else _folder(out_dir) / "run.mcap"
        try:
            recording = start_recording(
                db_path=spec.db_path,
                record=spec.record,
                tolerances_path=spec.tolerances_path,
                mcap_path=mcap_path,
                live=spec.live,
                world=world,
                head=head,
                sensor_text=_sensor_text(spec, head),
                robot=robot,
                controller=spec.controller,
                noise=spec.noise,
                seed=spec.seed,
                simulated=spec.simulated,
                log_every=spec.log_every or default_log_every(ctl.continuous),
                edge_break=str(edge_break),
                on_live=on_live,
                trace=trace.to_dict(),
            )
        except RecordingError as exc:
            raise RunSetupError(str(exc)) from None

        def image(rec):
            recording.on_image(rec)
            if on_image is not None:
                on_image(rec)

        ran = False
        try:
            until = seam_progress_limit(world, spec.max_seam_mm) if spec.max_seam_mm and world is not None else None
            result = run_mission(
                camera,
                base,
                ctl,
                head,
                params=params,
                observer=observer,
                on_image=image,
                measure_fn=functools.partial(measure, edge_break=edge_break),
                on_frame=recording.on_frame,
                stop=stop,
                until=until,
            )
            ran = True
        finally:
            if not ran:  # the records are closed as aborted; what ended the run goes on up
                recording.abort()
    finally:
        if rig is not None:
            rig.close()
        for c in closers:
            try:
                c()
            except Exception:  # noqa: BLE001 - closing must go on
                pass
    meta = RunMeta(
        world.name if world else "robot",
        spec.controller,
        spec.noise if spec.simulated else None,
        spec.seed if spec.simulated else None,
        head.image_centre_x_mm,
    )
    summary = summarize(result, meta, world)
    summary["edge_break"] = str(edge_break)  # what the gaps were corrected for (wall to wall)
    summary["traceability"] = {**trace.to_dict(), "warnings": trace.warnings()}
    skipped = getattr(camera, "skipped", None)
    if skipped is not None:  # a folder camera: the files it could not read and skipped
        summary["camera_skipped"] = {"files": len(skipped), "first": [f"{f}: {why}" for f, why in skipped[:5]]}
    warning = recording.finish(result, summary)  # the wheels are stopped: the run's row is ended first
    # after a stop request, finish quickly: the summary and the table, not the charts
    # (seamtrack report draws them from the database)
    charts = not (stop is not None and stop.requested)
    files: list[Path] = []
    if spec.write_folder:
        files = write_run_folder(
            _folder(out_dir), result, summary, world, b_mm=head.image_centre_x_mm, start_pose=start, charts=charts
        )
    return RunOutcome(spec, result, summary, recording, out_dir, head, warning, files, world, charts)
