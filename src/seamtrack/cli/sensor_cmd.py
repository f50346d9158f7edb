"""`seamtrack sensor`: show or check a sensor head file."""

from __future__ import annotations

import click

from seamtrack.cli.common import CliError
from seamtrack.sensor.config import ConfigError, default_sensor_text, load_sensor_config


@click.command("sensor")
@click.option(
    "--check",
    "check_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Check this sensor file and print a summary instead of the defaults.",
)
def sensor_command(check_path: str | None) -> None:
    """Print the default sensor head file (copy it to edit), or check one."""
    if check_path is None:
        click.echo(default_sensor_text(), nl=False)
        return
    try:
        head = load_sensor_config(check_path)
    except ConfigError as exc:
        raise CliError(str(exc)) from None
    cam = head.camera
    click.echo(
        f"{head.name}: camera {cam.width}x{cam.height}, {cam.bit_depth}-bit; lasers "
        + ", ".join(f"{l.name} at x={l.x_mm:g} mm" for l in head.lasers)
    )
