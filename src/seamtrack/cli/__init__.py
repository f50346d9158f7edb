"""The command line: thin wrappers that parse arguments and call the packages.

Each command lives in its own module and registers itself on :data:`main`;
errors the user can fix raise :class:`CliError` (one line ``Error: ...``,
exit code 2), never a traceback.
"""

from __future__ import annotations

import sys

import click

from seamtrack import __version__


class CliError(click.ClickException):
    """A one-line error for the user, exit code 2."""

    exit_code = 2


class EdgeBreakType(click.ParamType):
    """``sharp``, ``R0.1`` or ``C0.1``: the part's edge break from its drawing (vision.EdgeBreak)."""

    name = "EDGE"

    def convert(self, value, param, ctx):
        from seamtrack.vision.seam import EdgeBreak

        if isinstance(value, EdgeBreak):
            return value
        try:
            return EdgeBreak.parse(value)
        except ValueError as exc:
            self.fail(str(exc), param, ctx)


#: Ranges of the numbers the commands take, checked by click before a command does anything
#: (no folder made, no row written): a seed is stored in the results database, whose integers
#: are signed 64-bit; a run id is such an integer, from 1; a TCP port is 0-65535 (0: any free one).
INT64_MAX = 2**63 - 1
SEED = click.IntRange(0, INT64_MAX)
RUN_ID = click.IntRange(1, INT64_MAX)
PORT = click.IntRange(0, 65535)
COUNT = click.IntRange(1, INT64_MAX)


EDGE_BREAK_HELP = ("The panels' edge break, from the part's drawing: sharp, R<mm> (round) or C<mm> (45° chamfer); "
                   "the gap is then reported wall to wall, as a feeler gauge reads it (a model: see "
                   "vision.EdgeBreak).")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="seamtrack")
def main() -> None:
    """Seam following and gap-and-flush measurement for a Mecanum robot."""


def run() -> None:
    """The console entry point: like ``main()``, but every usage error is one line."""
    try:
        code = main.main(standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("Aborted.", err=True)
        sys.exit(130)
    except click.UsageError as exc:
        click.echo(f"Error: {exc.format_message()}", err=True)
        sys.exit(2)
    except click.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    sys.exit(code if isinstance(code, int) else 0)


def _register() -> None:
    # Imported here so that each command module can import `main` from this one.
    from seamtrack.cli import log_cmd, mcu_cmd, measure_cmd, render_cmd, run_cmd, runs_cmd, sensor_cmd  # noqa: F401
    from seamtrack.cli import calibrate_cmd  # noqa: F401


_register()
