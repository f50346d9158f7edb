"""`seamtrack calibrate ...`: the sensor head from ChArUco images (see seamtrack.calibration)."""

from __future__ import annotations

import json
from pathlib import Path

import click

from seamtrack.calibration.head_out import VALID_DAYS
from seamtrack.cli.common import SEED, CliError
from seamtrack.cli.render_cmd import check_writable, load_robot_or_fail, load_sensor_or_fail

SENSOR_HELP = "The drawing's sensor head file (default: the reference head): its model, image size and lasers."


# The options several commands share, declared once.
_SET_OUT = click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Folder to write the set into (created; must be empty or new).",
)
_SENSOR = click.option("--sensor", "sensor_path", default=None, type=click.Path(dir_okay=False), help=SENSOR_HELP)
_ROBOT = click.option(
    "--robot",
    "robot_path",
    default=None,
    type=click.Path(dir_okay=False),
    help="Robot file (default: the reference robot).",
)
_JSON = click.option("--json", "as_json", is_flag=True, help="Print JSON instead of text.")
_NOISES = click.Choice(["ideal", "realistic", "harsh"])


def _groups(default: int, help: str):
    return click.option("--groups", type=click.IntRange(0, 50), default=default, show_default=True, help=help)


def _new_set_folder(out_dir: Path) -> None:
    """Refuse a set folder that exists and is not empty (a set is never written over another)."""
    if out_dir.exists() and (not out_dir.is_dir() or any(out_dir.iterdir())):
        raise CliError(f"cannot write the set into {out_dir}: it exists and is not an empty folder")


def _fail(exc: Exception) -> CliError:
    return CliError(str(exc).splitlines()[0] if str(exc) else exc.__class__.__name__)


def _measure(folder: Path, sensor_path: str | None):
    """The set's measurements (one-line errors for a bad set)."""
    from seamtrack.calibration.dataset import load_set
    from seamtrack.calibration.errors import CalibrationError
    from seamtrack.calibration.pipeline import measure_set

    nominal = load_sensor_or_fail(sensor_path)
    try:
        cset = load_set(folder)
        return nominal, cset, measure_set(cset, nominal)
    except CalibrationError as exc:
        raise _fail(exc) from None


@click.group("calibrate")
def calibrate_group() -> None:
    """Calibrate the sensor head from images of a ChArUco plate (camera, lasers, mount)."""


@calibrate_group.command("simulate")
@click.option("--seed", type=SEED, default=1, show_default=True, help="Seed of the built head, the noise and the slip.")
@_SET_OUT
@click.option("--noise", type=_NOISES, default="realistic", show_default=True)
@_SENSOR
@_ROBOT
def simulate_command(seed, out_dir, noise, sensor_path, robot_path) -> None:
    """Render a complete simulated calibration set, with DIR/true_head.toml (the head that made it)."""
    from seamtrack.sim.calibration_set import simulate_set

    nominal = load_sensor_or_fail(sensor_path)
    robot = load_robot_or_fail(robot_path)
    _new_set_folder(out_dir)
    check_writable(out_dir / "set.toml") if out_dir.exists() else check_writable(out_dir)
    try:
        truth = simulate_set(out_dir, nominal=nominal, robot=robot, seed=seed, noise=noise)
    except OSError as exc:
        raise CliError(f"cannot write the set into {out_dir}: {exc}") from None
    click.echo(
        f"wrote {len(truth['images'])} images, set.toml, board.toml, true_head.toml and truth.json "
        f"to {out_dir} (seed {seed}, noise {noise})"
    )


class _ConsoleOperator:
    """The person at the robot: told what to place, confirms with Enter."""

    def place(self, step) -> None:
        click.prompt(f"Place the plate: {step.instruction()} — then press Enter", default="", show_default=False)

    def lasers(self, on: bool) -> None:
        click.prompt(f"Switch the lasers {'ON' if on else 'OFF'} — then press Enter", default="", show_default=False)

    def tell(self, message: str) -> None:
        click.echo(message)


@calibrate_group.command("capture")
@click.option(
    "--camera",
    "camera_spec",
    default="sim",
    show_default=True,
    help="sim, or the camera as `seamtrack run --camera` takes it.",
)
@click.option("--base", "base_spec", default="sim", show_default=True, help="sim, or serial:DEVICE.")
@_SET_OUT
@click.option("--seed", type=SEED, default=1, show_default=True, help="Simulation only: the robot built and its noise.")
@click.option("--noise", type=_NOISES, default="realistic", show_default=True, help="Simulation only.")
@_SENSOR
@_ROBOT
def capture_command(camera_spec, base_spec, out_dir, seed, noise, sensor_path, robot_path) -> None:
    """Make a calibration set: says what plate placements to make, checks each frame as it comes,
    drives the turns and straight drives itself, and says when the set is complete."""
    from seamtrack.calibration.board import Board
    from seamtrack.calibration.capture import capture_set

    nominal = load_sensor_or_fail(sensor_path)
    robot = load_robot_or_fail(robot_path)
    _new_set_folder(out_dir)
    if (camera_spec == "sim") != (base_spec == "sim"):
        raise CliError("--camera sim and --base sim go together (the simulated camera sees the simulated robot)")
    if camera_spec == "sim":
        from seamtrack.sim.calibration_set import simulate_set

        truth = simulate_set(out_dir, nominal=nominal, robot=robot, seed=seed, noise=noise, progress=click.echo)
        click.echo(f"simulated capture: {len(truth['images'])} images in {out_dir} (with true_head.toml)")
        return
    from seamtrack.assembly import RunSetupError, open_hardware
    from seamtrack.robot.base import LinkError

    try:
        camera, base = open_hardware(camera_spec, base_spec, robot)
    except RunSetupError as exc:
        raise CliError(str(exc)) from None
    try:
        capture_set(camera, base, Board(), out_dir, _ConsoleOperator())
    except (LinkError, OSError, RuntimeError) as exc:
        raise CliError(f"capture stopped: {exc}") from None
    finally:
        base.close()
        camera.close()


def _step(folder: Path, sensor_path: str | None, as_json: bool, step) -> None:
    """Run one calibration step (``step(measurements) -> summary dict``) and print its summary."""
    from seamtrack.calibration.errors import CalibrationError

    _, _, m = _measure(folder, sensor_path)
    try:
        out = step(m)
    except CalibrationError as exc:
        raise _fail(exc) from None
    click.echo(json.dumps(out, indent=2) if as_json else _text(out))


def _step_options(f):
    return click.argument("folder", type=click.Path(path_type=Path))(_SENSOR(_JSON(f)))


@calibrate_group.command("camera")
@_step_options
def camera_command(folder, sensor_path, as_json) -> None:
    """Camera intrinsics and distortion from the set's camera and laser images."""
    from seamtrack.calibration.pipeline import solve_camera
    from seamtrack.calibration.summary import camera_summary

    _step(folder, sensor_path, as_json, lambda m: camera_summary(solve_camera(m)))


@calibrate_group.command("lasers")
@_step_options
def lasers_command(folder, sensor_path, as_json) -> None:
    """Each laser sheet's plane (camera frame) from the set's laser images."""
    from seamtrack.calibration.pipeline import solve_camera, solve_lasers
    from seamtrack.calibration.summary import lasers_summary

    _step(folder, sensor_path, as_json, lambda m: lasers_summary(solve_lasers(m, solve_camera(m)), m.stripes))


@calibrate_group.command("mount")
@_step_options
def mount_command(folder, sensor_path, as_json) -> None:
    """The camera's pose on the base from the set's turn and drive images."""
    from seamtrack.calibration.pipeline import solve_camera, solve_mount
    from seamtrack.calibration.summary import mount_summary

    _step(folder, sensor_path, as_json, lambda m: mount_summary(solve_mount(m, solve_camera(m))))


@calibrate_group.command("all")
@click.argument("folder", type=click.Path(path_type=Path))
@click.option(
    "--out",
    "out_path",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Head file to write (the format --sensor takes, with an [uncertainty] table).",
)
@click.option(
    "--report",
    "report_path",
    default=None,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Also write the calibration report (one self-contained HTML page).",
)
@click.option("--json", "as_json", is_flag=True, help="Print every parameter with its uncertainty as JSON.")
@_SENSOR
@_groups(10, "Jackknife groups for the uncertainties (0: none).")
@click.option(
    "--valid-days",
    type=click.IntRange(0, 3650),
    default=VALID_DAYS,
    show_default=True,
    help="How long the calibration holds: the head file's [calibration] valid_until is this many days on.",
)
@click.option(
    "--by",
    default="seamtrack calibrate all",
    show_default=True,
    help="Who (or what procedure) calibrated: the head file's [calibration] by.",
)
def all_command(folder, out_path, report_path, as_json, sensor_path, groups, valid_days, by) -> None:
    """Camera, lasers and mount in order; writes the calibrated head file (and the report)."""
    from seamtrack.calibration.errors import CalibrationError
    from seamtrack.calibration.head_out import calibrated_head_toml
    from seamtrack.calibration.pipeline import calibrate
    from seamtrack.calibration.summary import full_summary

    for p in (out_path, report_path):
        if p is not None:
            check_writable(p)
    _, cset, m = _measure(folder, sensor_path)
    try:
        cal = calibrate(m, groups=groups)
    except CalibrationError as exc:
        raise _fail(exc) from None
    text = calibrated_head_toml(cal, source=str(folder), valid_days=valid_days, by=by)
    report = None
    if report_path is not None:
        from seamtrack.calibration.report import report_html

        report = report_html(cal, m, title=f"Calibration of {folder}")
    try:
        out_path.write_text(text, encoding="utf-8")
        if report is not None:
            report_path.write_text(report, encoding="utf-8")
    except OSError as exc:
        raise CliError(f"cannot write {exc.filename}: {exc.strerror}") from None
    summary = full_summary(cal)
    if as_json:
        click.echo(json.dumps(summary, indent=2))
    else:
        click.echo(f"wrote {out_path}" + (f" and {report_path}" if report_path else ""))
        click.echo(_text({k: summary[k] for k in ("camera", "mount")}))


@calibrate_group.command("check")
@click.argument("head_path", metavar="HEAD.toml", type=click.Path(dir_okay=False))
@click.argument("folder", type=click.Path(path_type=Path))
@_JSON
@_groups(0, "Jackknife groups for the fresh set's uncertainty (0: none).")
def check_command(head_path, folder, as_json, groups) -> None:
    """Check a head file against a fresh set: calibrate the set and compare where it matters."""
    from seamtrack.calibration.compare import compare_heads
    from seamtrack.calibration.errors import CalibrationError
    from seamtrack.calibration.pipeline import calibrate

    head = load_sensor_or_fail(head_path)
    _, _, m = _measure(folder, head_path)
    try:
        cal = calibrate(m, groups=groups)
    except CalibrationError as exc:
        raise _fail(exc) from None
    diff = compare_heads(head, cal.head).to_json()
    if as_json:
        click.echo(json.dumps(diff, indent=2))
    else:
        mp = diff["mapping_mm"]
        click.echo(
            f"{head_path} against a fresh calibration from {folder}: mapping p95 {mp['p95']:.4f} mm, "
            f"max {mp['max']:.4f} mm; θ up to {diff['theta_deg']['max']:.4f}°, offset up to "
            f"{diff['offset_mm']['max']:.4f} mm"
        )


@calibrate_group.command("compare")
@click.argument("a_path", metavar="A.toml", type=click.Path(dir_okay=False))
@click.argument("b_path", metavar="B.toml", type=click.Path(dir_okay=False))
@_JSON
def compare_command(a_path, b_path, as_json) -> None:
    """How far two head files differ: the pixel -> skin mapping of each stripe over the image and the
    ±2.5 mm window, and the seam's θ and offset each would read on the same frame."""
    from seamtrack.calibration.compare import compare_heads

    a = load_sensor_or_fail(a_path)
    b = load_sensor_or_fail(b_path)
    try:
        diff = compare_heads(a, b).to_json()
    except ValueError as exc:
        raise _fail(exc) from None
    if as_json:
        click.echo(json.dumps(diff, indent=2))
        return
    mp = diff["mapping_mm"]
    click.echo(f"mapping: p95 {mp['p95']:.4f} mm, max {mp['max']:.4f} mm")
    for name, v in diff["by_laser_mm"].items():
        click.echo(f"  laser {name}: p95 {v['p95']:.4f} mm, max {v['max']:.4f} mm")
    click.echo(
        f"θ differs by up to {diff['theta_deg']['max']:.4f}°, the offset by up to {diff['offset_mm']['max']:.4f} mm"
    )


def _text(d, indent: int = 0) -> str:
    lines = []
    pad = "  " * indent
    for k, v in d.items():
        if isinstance(v, dict):
            lines.append(f"{pad}{k}:")
            lines.append(_text(v, indent + 1))
        elif isinstance(v, float):
            lines.append(f"{pad}{k}: {v:.6g}")
        elif isinstance(v, (list, tuple)):
            lines.append(f"{pad}{k}: " + ("; ".join(str(x) for x in v) if v else "none"))
        else:
            lines.append(f"{pad}{k}: {v}")
    return "\n".join(lines)
