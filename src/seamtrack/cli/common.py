"""What the command modules share: the one-line user error and the edge-break option.

The command modules import this module, never the package :mod:`seamtrack.cli`
(which imports them to build the command group): imports run one way.
"""

from __future__ import annotations

import click


class CliError(click.ClickException):
    """A one-line error for the user, exit code 2."""

    exit_code = 2


class EdgeBreakType(click.ParamType):
    """``sharp``, ``R0.1`` or ``C0.1``: the part's edge break from its drawing (vision.EdgeBreak)."""

    name = "EDGE"

    def convert(self, value, param, ctx):
        from seamtrack.vision.edge_break import EdgeBreak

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


EDGE_BREAK_HELP = (
    "The panels' edge break, from the part's drawing: sharp, R<mm> (round) or C<mm> (45° chamfer); "
    "the gap is then reported wall to wall, as a feeler gauge reads it (a model: see "
    "vision.EdgeBreak)."
)
