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
        from seamtrack.vision.seam import EdgeBreak

        if isinstance(value, EdgeBreak):
            return value
        try:
            return EdgeBreak.parse(value)
        except ValueError as exc:
            self.fail(str(exc), param, ctx)


EDGE_BREAK_HELP = ("The panels' edge break, from the part's drawing: sharp, R<mm> (round) or C<mm> (45° chamfer); "
                   "the gap is then reported wall to wall, as a feeler gauge reads it (a model: see "
                   "vision.EdgeBreak).")
