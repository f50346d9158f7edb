"""`seamtrack log recover`: a complete MCAP file from what a killed run's log holds."""

from __future__ import annotations

import json
from pathlib import Path

import click

from seamtrack.cli.common import CliError


@click.group("log")
def log_group() -> None:
    """Run logs (MCAP)."""


@log_group.command("recover")
@click.argument("log_path", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--out",
    "out_path",
    default=None,
    type=click.Path(dir_okay=False, path_type=Path),
    help="The recovered log (default LOG-recovered.mcap beside it).",
)
@click.option("--json", "as_json", is_flag=True, help="Print what was recovered as one JSON object.")
def recover_command(log_path: Path, out_path: Path | None, as_json: bool) -> None:
    """Write every message a (killed) run's log still holds into a complete MCAP file.

    A run killed with SIGKILL leaves its log without the chunk being filled and without its
    summary; everything up to the last finished chunk is read, checked and written whole.
    The original is left as it is.
    """
    from seamtrack.records.mcap_read import LogReadError, recover

    if not log_path.is_file():
        raise CliError(f"no log at {log_path}")
    out_path = out_path or log_path.with_name(f"{log_path.stem}-recovered.mcap")
    if not (out_path.parent.is_dir() or not str(out_path.parent)):
        raise CliError(f"cannot write {out_path}: no folder {out_path.parent}")
    try:
        res = recover(log_path, out_path)
    except LogReadError as exc:
        raise CliError(str(exc)) from None
    except OSError as exc:
        raise CliError(f"cannot write {out_path}: {exc.strerror or exc}") from None
    if as_json:
        click.echo(json.dumps(res.to_json()))
        return
    click.echo(f"{res.messages} messages from {res.chunks_read} chunks of {log_path} written to {out_path}")
    click.echo(f"  {'the log was complete' if res.cut is None else res.cut.describe()}")
