"""The command line: thin wrappers that parse arguments and call the packages.

Each command lives in its own module; this package builds the command group
from them (:data:`main`). Errors the user can fix raise :class:`CliError` (one
line ``Error: ...``, exit code 2), never a traceback.
"""

from __future__ import annotations

import signal
import sys

import click

from seamtrack import __version__
from seamtrack.cli import (
    calibrate_cmd,
    campaign_cmd,
    log_cmd,
    mcu_cmd,
    measure_cmd,
    render_cmd,
    run_cmd,
    runs_cmd,
    sensor_cmd,
    study_cmd,
)
from seamtrack.cli.common import COUNT, EDGE_BREAK_HELP, PORT, RUN_ID, SEED, CliError, EdgeBreakType

__all__ = ["main", "run", "CliError", "EdgeBreakType", "EDGE_BREAK_HELP", "SEED", "RUN_ID", "PORT", "COUNT"]


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="seamtrack")
def main() -> None:
    """Seam following and gap-and-flush measurement for a Mecanum robot."""


def run() -> None:
    """The console entry point: like ``main()``, but every usage error is one line."""
    try:
        code = main.main(standalone_mode=False)
    except click.exceptions.Abort as exc:
        # click turns a KeyboardInterrupt into Abort: Ctrl-C exits 130; a stop that says which
        # signal it was (a campaign's SIGTERM) 128 + that signal
        click.echo("Aborted.", err=True)
        sys.exit(128 + int(getattr(exc.__cause__, "signum", signal.SIGINT)))
    except click.UsageError as exc:
        click.echo(f"Error: {exc.format_message()}", err=True)
        sys.exit(2)
    except click.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    sys.exit(code if isinstance(code, int) else 0)


for _command in (
    run_cmd.run_command,
    measure_cmd.measure_command,
    render_cmd.render_command,
    render_cmd.worlds_command,
    sensor_cmd.sensor_command,
    mcu_cmd.mcu_command,
    runs_cmd.runs_command,
    runs_cmd.report_command,
    runs_cmd.export_command,
    runs_cmd.replay_command,
    runs_cmd.db_check_command,
    log_cmd.log_group,
    calibrate_cmd.calibrate_group,
    campaign_cmd.campaign_command,
    study_cmd.study_command,
):
    main.add_command(_command)
