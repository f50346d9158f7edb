"""`seamtrack mcu`: run a virtual motor controller on a pseudo-terminal until Ctrl-C."""

from __future__ import annotations

import math

import click

from seamtrack.cli.common import SEED, CliError
from seamtrack.cli.render_cmd import load_robot_or_fail


@click.command("mcu")
@click.option(
    "--robot",
    "robot_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Robot file (default: the reference robot; see seamtrack/data/robot.toml).",
)
@click.option(
    "--profile",
    type=click.Choice(["ideal", "realistic", "harsh"]),
    default="realistic",
    show_default=True,
    help="Wheel-slip profile of the simulated robot.",
)
@click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of the slip model.")
@click.option(
    "--clock",
    type=click.Choice(["realtime", "lockstep"]),
    default="realtime",
    show_default=True,
    help="realtime: behaves like hardware (connect with mode=hardware); lockstep: simulated time "
    "advances only on SIM_STEP (connect with mode=lockstep).",
)
@click.option(
    "--duration",
    "duration_s",
    type=float,
    default=None,
    help="Stop after this many seconds instead of waiting for Ctrl-C.",
)
def mcu_command(robot_path: str | None, profile: str, seed: int, clock: str, duration_s: float | None) -> None:
    """Start a virtual motor controller and print the device path to connect to."""
    from seamtrack.sim.mcu import VirtualMcu
    from seamtrack.sim.slip_base import SlipPlant

    if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0):
        raise CliError(f"--duration must be a positive number of seconds, got {duration_s}")
    config = load_robot_or_fail(robot_path)
    try:
        mcu = VirtualMcu(SlipPlant(config, profile=profile, seed=seed), clock=clock)
    except OSError as exc:
        raise CliError(f"cannot create a pseudo-terminal: {exc}") from None
    from seamtrack.stopping import StopSwitch, install_stop_signals

    stop = StopSwitch()  # Ctrl-C, SIGTERM or SIGHUP end it (no KeyboardInterrupt to catch)
    uninstall = install_stop_signals(stop)
    try:
        with mcu:
            click.echo(mcu.device)
            click.echo(
                f"virtual MCU for robot {config.name!r} ({clock} clock, {profile} slip, seed {seed}) "
                f"on {mcu.device}; Ctrl-C to stop",
                err=True,
            )
            stop.wait(duration_s)
    finally:
        uninstall()
    pose = mcu.plant.true_pose
    click.echo(f"stopped; true pose x={pose.x:.1f} mm y={pose.y:.1f} mm yaw={math.degrees(pose.yaw):.2f} deg", err=True)
