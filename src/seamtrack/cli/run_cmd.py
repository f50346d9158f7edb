"""`seamtrack run`: a mission, in simulation or on the robot."""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path

import click

from seamtrack.cli import EDGE_BREAK_HELP, SEED, CliError, EdgeBreakType, main
from seamtrack.cli.render_cmd import load_robot_or_fail, load_sensor_or_fail, load_world_or_fail
from seamtrack.cli.runs_cmd import default_log_every, recording_options, sensor_text_of, start_recording


def _controller(name: str, head, closed: bool, limits):
    if name == "stepwise":
        from seamtrack.control.stepwise import StepwiseController, StepwiseParams

        return StepwiseController(StepwiseParams(b_mm=head.image_centre_x_mm, closed_seam=closed))
    from seamtrack.control.continuous import ContinuousController, ContinuousParams

    return ContinuousController(ContinuousParams.from_head(head, limits, closed_seam=closed))


def declared_edge_break(world):
    """The edge break a simulated part is drawn with (its world file's finish), as a user gives it
    from the drawing: sharp where there is no world (the robot on a real part, unless told) or no
    seam, None where its seams are finished differently (one ``measure`` setting will not do)."""
    from seamtrack.vision.seam import EdgeBreak

    finishes = {("sharp", 0.0) if s.edge.width <= 0 else (s.edge.kind, s.edge.width)
                for s in (world.seams if world is not None else ())}
    if not finishes:
        return EdgeBreak()
    return EdgeBreak(*finishes.pop()) if len(finishes) == 1 else None


class _Progress:
    """A rich live line on stderr: images, distance, case."""

    def __init__(self, enabled: bool, label: str) -> None:
        self.enabled = enabled
        if enabled:
            from rich.console import Console
            from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

            self.progress = Progress(SpinnerColumn(), TextColumn("[bold]{task.description}"),
                                     TextColumn("{task.fields[info]}"), TimeElapsedColumn(),
                                     console=Console(stderr=True), transient=False)
            self.task = self.progress.add_task(label, info="starting", total=None)
        self.path = 0.0
        self._last = None

    def __enter__(self):
        if self.enabled:
            self.progress.start()
        return self

    def __exit__(self, *exc):
        if self.enabled:
            self.progress.stop()

    def __call__(self, rec) -> None:
        if not self.enabled:
            return
        xy = rec.odometry.pose.xy
        if self._last is not None:
            self.path += float(math.hypot(*(xy - self._last)))
        self._last = xy
        case = rec.measurement.case
        self.progress.update(self.task, info=f"image {rec.index + 1}  {self.path / 1000:.2f} m  {case:<6}  "
                                             f"t={rec.t_s:.1f} s  {rec.decision.note[:40]}")


@main.command("run")
@click.option("--world", "world_name", default="paper-sawtooth", show_default=True,
              help="Built-in world or world file (simulation).")
@click.option("--controller", type=click.Choice(["stepwise", "continuous"]), default="stepwise", show_default=True)
@click.option("--noise", type=click.Choice(["ideal", "realistic", "harsh", "randomized"]), default="realistic",
              show_default=True)
@click.option("--seed", type=SEED, default=1, show_default=True)
@click.option("--link", type=click.Choice(["direct", "serial"]), default="direct", show_default=True,
              help="serial: the simulated base behind a virtual MCU on a pseudo-terminal.")
@click.option("--camera", "camera_spec", default="sim", show_default=True, help="sim, folder:DIR or opencv:SPEC")
@click.option("--skip-unreadable", is_flag=True,
              help="folder camera: skip image files it cannot read (counted in the summary) instead of "
                   "stopping the run at the first.")
@click.option("--base", "base_spec", default="sim", show_default=True, help="sim or serial:DEVICE")
@click.option("--ambient/--no-ambient", default=True, show_default=True,
              help="Simulation: --no-ambient filters the ambient light out (stripes alone).")
@click.option("--seam", type=click.Choice(["auto", "closed", "open"]), default="auto", show_default=True,
              help="The job: go once round a closed seam, or follow an open one to its end (auto: from the world).")
@click.option("--edge-break", type=EdgeBreakType(), default=None,
              help=EDGE_BREAK_HELP + " Default: in simulation the world's, as its file declares; else sharp.")
@click.option("--sensor", "sensor_path", default=None, type=click.Path(dir_okay=False))
@click.option("--robot", "robot_path", default=None, type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", default=None, type=click.Path(file_okay=False, path_type=Path),
              help="The run's folder (default runs/WORLD-CONTROLLER-NOISE-sSEED).")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as one JSON object.")
@recording_options
def run_command(world_name, controller, noise, seed, link, camera_spec, skip_unreadable, base_spec, ambient, seam, edge_break,
                sensor_path, robot_path, out_dir, as_json, db_path, tolerances_path, record, write_log, log_every, mcap_path,
                live, live_host, live_port) -> None:
    """Follow a seam and measure its gap and flush (default: the reference experiment in simulation).

    Exit status: 0 completed and passed, 2 bad input, 3 inspection failed, 4 not completed,
    5 fault, 128+n stopped by signal n (130 Ctrl-C, 143 SIGTERM); see docs/stopping.md."""
    from seamtrack.stopping import StopSwitch, install_stop_signals

    # First of all: from here on Ctrl-C, SIGTERM and SIGHUP stop the run cleanly (docs/stopping.md).
    stop = StopSwitch()
    click.get_current_context().call_on_close(install_stop_signals(stop))
    from seamtrack.exit_codes import run_exit_code
    from seamtrack.mission import MissionParams, run_mission
    from seamtrack.summary import RunMeta, summarize, write_run_folder
    from seamtrack.vision.measure import measure
    from seamtrack.vision.seam import EdgeBreak

    head = load_sensor_or_fail(sensor_path)
    robot = load_robot_or_fail(robot_path)
    simulated = camera_spec == "sim" and base_spec == "sim"
    if (camera_spec == "sim") != (base_spec == "sim"):
        raise CliError("--camera sim and --base sim go together (the simulated camera sees the simulated robot)")
    world = load_world_or_fail(world_name) if simulated else None
    if edge_break is None:
        # seams finished differently: no single correction, the gap as the light shows it
        edge_break = declared_edge_break(world) or EdgeBreak()
    if seam == "auto":
        closed = bool(world.seams and world.seams[0].closed) if world is not None else True
    else:
        closed = seam == "closed"
    if out_dir is None:
        tag = world.name if world is not None else "robot"
        out_dir = Path("runs") / f"{tag}-{controller}-{noise if simulated else 'hw'}-s{seed}"
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(f"cannot make the run folder {out_dir}: {exc.strerror}") from None

    rig = None
    try:
        if simulated:
            from seamtrack.sim.rig import build_sim_rig

            if world.start is None:
                raise CliError(f"world {world.name!r} has no start pose")
            rig = build_sim_rig(world, head, robot, noise=noise, seed=seed, link=link, ambient=ambient)
            camera, base, observer = rig.camera, rig.base, rig.observer
            closers = [rig.close]
        else:
            from seamtrack.camera import CameraError, open_camera_spec
            from seamtrack.robot.base import LinkError
            from seamtrack.robot.serial_base import SerialBase

            kind, _, device = base_spec.partition(":")
            if kind != "serial" or not device:
                raise CliError(f"unknown base {base_spec!r}: expected sim or serial:DEVICE")
            try:
                camera = open_camera_spec(camera_spec, skip_unreadable=skip_unreadable)
            except CameraError as exc:
                raise CliError(str(exc)) from None
            try:
                base = SerialBase(device, robot, mode="hardware")
            except (LinkError, ValueError) as exc:
                camera.close()
                raise CliError(str(exc)) from None
            observer = None
            closers = [base.close, camera.close]
        ctl = _controller(controller, head, closed, robot.limits)
        params = MissionParams()
        label = f"{controller} on {world.name if world else 'the robot'}"
        recording = start_recording(
            db_path=db_path, record=record, tolerances_path=tolerances_path,
            mcap_path=(mcap_path or out_dir / "run.mcap") if write_log else None,
            live=(live_host, live_port) if live else None, world=world, head=head,
            sensor_text=sensor_text_of(sensor_path), robot=robot, controller=controller, noise=noise, seed=seed,
            simulated=simulated, log_every=log_every or default_log_every(ctl.continuous), edge_break=str(edge_break))

        with _Progress(not as_json, label) as progress:
            def on_image(rec):
                progress(rec)
                recording.on_image(rec)

            try:
                result = run_mission(camera, base, ctl, head, params=params, observer=observer, on_image=on_image,
                                     measure_fn=functools.partial(measure, edge_break=edge_break),
                                     on_frame=recording.on_frame, stop=stop)
            except BaseException:
                recording.abort()
                raise
    finally:
        if rig is not None:
            rig.close()
        elif "closers" in locals():
            for c in closers:
                try:
                    c()
                except Exception:  # noqa: BLE001
                    pass
    meta = RunMeta(world.name if world else "robot", controller, noise if simulated else None,
                   seed if simulated else None, head.image_centre_x_mm)
    summary = summarize(result, meta, world)
    summary["edge_break"] = str(edge_break)  # what the gaps were corrected for (wall to wall)
    skipped = getattr(camera, "skipped", None)
    if skipped is not None:  # a folder camera: the files it could not read and skipped
        summary["camera_skipped"] = {"files": len(skipped), "first": [f"{f}: {why}" for f, why in skipped[:5]]}
    warning = recording.finish(result, summary)  # the wheels are stopped: the run's row is ended first
    # After a stop request, finish quickly: the summary and the table, not the charts
    # (seamtrack report draws them from the database). Further requests only set the flag.
    charts = not stop.requested
    write_run_folder(out_dir, result, summary, world, head.image_centre_x_mm,
                     start_pose=world.start if world is not None else None, charts=charts)
    code = run_exit_code(result.ended, recording.verdict, stop.signum if result.ended == "interrupted" else None)
    if as_json:
        click.echo(json.dumps({**summary, **recording.describe(), "verdict": recording.verdict, "exit_code": code}))
    else:
        _print_summary(summary, out_dir)
        click.echo(recording.describe_line())
    if warning:
        click.echo(f"Warning: {warning}", err=True)
    if not charts:
        click.echo("Note: stopped on request: the charts were not drawn (seamtrack report draws them).", err=True)
    if code:
        click.get_current_context().exit(code)


def _fmt(v, unit="", nd=2):
    return "n/a" if v is None else f"{v:.{nd}f}{unit}"


def _print_summary(s: dict, out_dir: Path) -> None:
    st = s["straight"]
    click.echo(f"{s['controller']} on {s['world']} ({s['noise']}, seed {s['seed']}): "
               f"{'completed' if s['completed'] else 'NOT completed'} ({s['ended']}: {s['reason']})")
    click.echo(f"  images {s['images']}, searches {s['searches']}, simulated time {s['sim_time_s']:.1f} s, "
               f"path {s['path_mm'] / 1000:.2f} m")
    if st["images"]:
        click.echo(f"  straight runs ({st['images']} images): position error max {_fmt(st['position_error_mm']['max'], ' mm')}"
                   f" rms {_fmt(st['position_error_mm']['rms'], ' mm')}; angle error max "
                   f"{_fmt(st['angle_error_deg']['max'], '°')} rms {_fmt(st['angle_error_deg']['rms'], '°')}")
    if s.get("coverage"):
        click.echo(f"  gap/flush coverage {100 * s['coverage']['fraction']:.1f} % of {s['coverage']['seam_mm']:.0f} mm; "
                   f"gap error p95 {_fmt(s['gap_error_mm']['p95'], ' mm', 3)}, flush error p95 "
                   f"{_fmt(s['flush_error_mm']['p95'], ' mm', 3)}")
    if s.get("corners"):
        click.echo(f"  corners passed {s['corners']['passed']} of {s['corners']['total']}")
    if s.get("camera_skipped", {}).get("files"):
        sk = s["camera_skipped"]
        click.echo(f"  {sk['files']} unreadable image file{'s' if sk['files'] != 1 else ''} skipped "
                   f"(--skip-unreadable), the first: {sk['first'][0]}")
    click.echo(f"  written to {out_dir}/")
