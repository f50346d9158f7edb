"""`seamtrack run`: a mission, in simulation or on the robot."""

from __future__ import annotations

import json
import math
from pathlib import Path

import click

from seamtrack.cli.common import EDGE_BREAK_HELP, SEED, CliError, EdgeBreakType
from seamtrack.cli.runs_cmd import recording_options


class _Progress:
    """A rich live line on stderr: images, distance, case."""

    def __init__(self, enabled: bool, label: str) -> None:
        self.enabled = enabled
        if enabled:
            from rich.console import Console
            from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

            self.progress = Progress(
                SpinnerColumn(),
                TextColumn("[bold]{task.description}"),
                TextColumn("{task.fields[info]}"),
                TimeElapsedColumn(),
                console=Console(stderr=True),
                transient=False,
            )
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
        self.progress.update(
            self.task,
            info=f"image {rec.index + 1}  {self.path / 1000:.2f} m  {case:<6}  "
            f"t={rec.t_s:.1f} s  {rec.decision.note[:40]}",
        )


@click.command("run")
@click.option(
    "--world",
    "world_name",
    default="paper-sawtooth",
    show_default=True,
    help="Built-in world or world file (simulation).",
)
@click.option("--controller", type=click.Choice(["stepwise", "continuous"]), default="stepwise", show_default=True)
@click.option(
    "--noise", type=click.Choice(["ideal", "realistic", "harsh", "randomized"]), default="realistic", show_default=True
)
@click.option("--seed", type=SEED, default=1, show_default=True)
@click.option(
    "--link",
    type=click.Choice(["direct", "serial"]),
    default="direct",
    show_default=True,
    help="serial: the simulated base behind a virtual MCU on a pseudo-terminal.",
)
@click.option("--camera", "camera_spec", default="sim", show_default=True, help="sim, folder:DIR or opencv:SPEC")
@click.option(
    "--skip-unreadable",
    is_flag=True,
    help="folder camera: skip image files it cannot read (counted in the summary) instead of "
    "stopping the run at the first.",
)
@click.option("--base", "base_spec", default="sim", show_default=True, help="sim or serial:DEVICE")
@click.option(
    "--ambient-filter",
    "ambient",
    flag_value=False,
    default=True,
    help="Simulation: a band-pass filter in front of the lens takes the ambient light out "
    "(the camera sees the stripes alone).",
)
@click.option(
    "--seam",
    type=click.Choice(["auto", "closed", "open"]),
    default="auto",
    show_default=True,
    help="The job: go once round a closed seam, or follow an open one to its end (auto: from the world).",
)
@click.option(
    "--edge-break",
    type=EdgeBreakType(),
    default=None,
    help=EDGE_BREAK_HELP + " Default: in simulation the world's, as its file declares; else sharp.",
)
@click.option("--sensor", "sensor_path", default=None, type=click.Path(dir_okay=False))
@click.option("--robot", "robot_path", default=None, type=click.Path(dir_okay=False))
@click.option(
    "--out",
    "out_dir",
    default=None,
    type=click.Path(file_okay=False, path_type=Path),
    help="The run's folder (default runs/WORLD-CONTROLLER-NOISE-sSEED).",
)
@click.option("--part", "part_id", default=None, help="Traceability: the part's identifier (serial number).")
@click.option("--seam-id", default=None, help="Traceability: the seam's identifier on that part.")
@click.option("--operator", default=None, help="Traceability: who runs the inspection.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as one JSON object.")
@click.option(
    "--verdict-exit",
    is_flag=True,
    help="Exit 3 when the inspection's verdict is FAIL and 4 when a leg was not measured (a completed "
    "run exits 0 otherwise, whatever it measured).",
)
@recording_options
def run_command(
    world_name,
    controller,
    noise,
    seed,
    link,
    camera_spec,
    skip_unreadable,
    base_spec,
    ambient,
    seam,
    edge_break,
    sensor_path,
    robot_path,
    out_dir,
    part_id,
    seam_id,
    operator,
    as_json,
    verdict_exit,
    db_path,
    tolerances_path,
    record,
    write_log,
    log_every,
    mcap_path,
    live,
    live_host,
    live_port,
) -> None:
    """Follow a seam and measure its gap and flush (default: the reference experiment in simulation).

    Exit status: 0 completed and passed, 2 bad input, 3 inspection failed, 4 not completed,
    5 fault, 128+n stopped by signal n (130 Ctrl-C, 143 SIGTERM); see docs/stopping.md."""
    from seamtrack.stopping import StopSwitch, install_stop_signals

    # First of all: from here on Ctrl-C, SIGTERM and SIGHUP stop the run cleanly (docs/stopping.md).
    stop = StopSwitch()
    click.get_current_context().call_on_close(install_stop_signals(stop))
    from seamtrack.assembly import RunSetupError, RunSpec, run, run_trace
    from seamtrack.exit_codes import run_exit_code

    try:
        spec = RunSpec(
            world=world_name,
            controller=controller,
            noise=noise,
            seed=seed,
            link=link,
            camera=camera_spec,
            base=base_spec,
            ambient=ambient,
            seam=seam,
            edge_break=None if edge_break is None else str(edge_break),
            sensor_path=sensor_path,
            robot_path=robot_path,
            out_dir=out_dir,
            record=record,
            db_path=db_path,
            tolerances_path=tolerances_path,
            write_log=write_log,
            mcap_path=mcap_path,
            log_every=log_every,
            live=(live_host, live_port) if live else None,
            skip_unreadable=skip_unreadable,
            part=part_id,
            seam_id=seam_id,
            operator=operator,
        )
        for w in run_trace(spec).warnings():  # before anything moves: the operator may stop here
            click.echo(f"Warning: {w}", err=True)
        label = f"{controller} on {world_name if spec.simulated else 'the robot'}"
        with _Progress(not as_json, label) as progress:
            outcome = run(
                spec,
                on_image=progress,
                stop=stop,
                on_live=lambda url: click.echo(f"serving the run live on {url} (open it in Foxglove)", err=True),
            )
    except RunSetupError as exc:
        raise CliError(str(exc)) from None
    result, verdict = outcome.result, outcome.recording.verdict
    code = run_exit_code(
        result.ended, verdict if verdict_exit else None, stop.signum if result.ended == "interrupted" else None
    )
    if as_json:
        click.echo(json.dumps({**outcome.summary_json(), "verdict": verdict, "exit_code": code}))
    else:
        _print_summary(outcome.summary, outcome.out_dir)
        click.echo(outcome.recording.describe_line())
    if outcome.warning:
        click.echo(f"Warning: {outcome.warning}", err=True)
    if not outcome.charts:
        click.echo("Note: stopped on request: the charts were not drawn (seamtrack report draws them).", err=True)
    if code:
        click.get_current_context().exit(code)


def _fmt(v, unit="", nd=2):
    return "n/a" if v is None else f"{v:.{nd}f}{unit}"


def _print_summary(s: dict, out_dir: Path | None) -> None:
    st = s["straight"]
    click.echo(
        f"{s['controller']} on {s['world']} ({s['noise']}, seed {s['seed']}): "
        f"{'completed' if s['completed'] else 'NOT completed'} ({s['ended']}: {s['reason']})"
    )
    click.echo(
        f"  images {s['images']}, searches {s['searches']}, simulated time {s['sim_time_s']:.1f} s, "
        f"path {s['path_mm'] / 1000:.2f} m"
    )
    if st["images"]:
        click.echo(
            f"  straight runs ({st['images']} images): "
            f"position error max {_fmt(st['position_error_mm']['max'], ' mm')}"
            f" rms {_fmt(st['position_error_mm']['rms'], ' mm')}; angle error max "
            f"{_fmt(st['angle_error_deg']['max'], '°')} rms {_fmt(st['angle_error_deg']['rms'], '°')}"
        )
    if s.get("coverage"):
        click.echo(
            f"  gap/flush coverage {100 * s['coverage']['fraction']:.1f} % "
            f"of {s['coverage']['seam_mm']:.0f} mm; "
            f"gap error p95 {_fmt(s['gap_error_mm']['p95'], ' mm', 3)}, flush error p95 "
            f"{_fmt(s['flush_error_mm']['p95'], ' mm', 3)}"
        )
    if s.get("corners"):
        click.echo(f"  corners passed {s['corners']['passed']} of {s['corners']['total']}")
    if s.get("camera_skipped", {}).get("files"):
        sk = s["camera_skipped"]
        click.echo(
            f"  {sk['files']} unreadable image file{'s' if sk['files'] != 1 else ''} skipped "
            f"(--skip-unreadable), the first: {sk['first'][0]}"
        )
    if out_dir is not None:
        click.echo(f"  written to {out_dir}/")
