"""`seamtrack runs | report | export | replay`, and the recording options of `seamtrack run`.

Reading commands never write: a missing, foreign or corrupt database, or an
unknown run id, is a one-line error with exit code 2, and no output file is
touched.
"""

from __future__ import annotations

import csv
import json
import os
import sqlite3
import time
from pathlib import Path

import click

from seamtrack.cli.common import COUNT, PORT, RUN_ID, CliError
from seamtrack.configfile import ConfigError
from seamtrack.recording import results_db_path

__all__ = ["db_option", "tolerances_option", "recording_options"]


def db_option(f):
    return click.option(
        "--db",
        "db_path",
        default=None,
        type=click.Path(dir_okay=False, path_type=Path),
        help="Results database (default ./seamtrack.db, or $SEAMTRACK_DB).",
    )(f)


def tolerances_option(f):
    return click.option(
        "--tolerances",
        "tolerances_path",
        default=None,
        type=click.Path(dir_okay=False),
        help="Tolerances file (TOML; default gap 0.5–1.5 mm, |flush| ≤ 0.3 mm).",
    )(f)


def load_tolerances_or_fail(path):
    from seamtrack.recording import RecordingError, load_tolerances_or_raise

    try:
        return load_tolerances_or_raise(path)
    except RecordingError as exc:
        raise CliError(str(exc)) from None


def _open(path: Path | None, *, create: bool = False):
    from seamtrack.records.store import Store, StoreError

    try:
        return Store(results_db_path(path), create=create)
    except StoreError as exc:
        raise CliError(str(exc)) from None


# --- runs ----------------------------------------------------------------------------------------
def _verdict_of(store, run: dict, tol=None) -> str:
    from seamtrack.recording import verdict_of

    return verdict_of(store, run, tol)


@click.command("runs")
@db_option
@click.option("--json", "as_json", is_flag=True, help="One JSON object per run, one a line.")
def runs_command(db_path, as_json) -> None:
    """List the runs in the results database (newest first)."""
    store = _open(db_path)
    try:
        runs = store.runs()
        rows = []
        for r in runs:
            rows.append(
                {
                    "id": r["id"],
                    "started_utc": r["started_utc"],
                    "world": r["world"] or r["site"] or "",
                    "controller": r["controller"],
                    "images": r["n_images"],
                    "readings": r["n_readings"],
                    "state": r["state"],
                    "verdict": _verdict_of(store, r),
                }
            )
    except sqlite3.DatabaseError as exc:
        raise CliError(f"{store.path} is not a usable seamtrack database ({exc})") from None
    finally:
        store.close()
    if as_json:
        for row in rows:
            click.echo(json.dumps(row))
        return
    if not rows:
        click.echo(f"no runs in {store.path}")
        return
    click.echo(
        f"{'id':>4}  {'started (UTC)':<25}  {'world':<16} {'controller':<10} {'images':>6} "
        f"{'readings':>8}  {'ended':<11} verdict"
    )
    for r in rows:
        click.echo(
            f"{r['id']:>4}  {r['started_utc']:<25}  {r['world'][:16]:<16} {r['controller'][:10]:<10} "
            f"{r['images']:>6} {r['readings']:>8}  {r['state']:<11} {r['verdict'].upper()}"
        )


def _load_run(db_path, run_id: int):
    store = _open(db_path)
    try:
        from seamtrack.records.store import UnknownRun

        try:
            run = store.run(run_id)
        except UnknownRun as exc:
            raise CliError(str(exc)) from None
        return store, run, store.images(run_id), store.readings(run_id)
    except sqlite3.DatabaseError as exc:
        store.close()
        raise CliError(f"{store.path} is not a usable seamtrack database ({exc})") from None
    except CliError:
        store.close()
        raise


def _write_atomic(path: Path, text: str) -> None:
    """Write the whole file or nothing (a temporary file renamed over it)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise CliError(f"cannot write {path}: {exc.strerror}") from None


@click.command("report")
@click.argument("run_id", type=RUN_ID)
@db_option
@click.option(
    "--out",
    "out_path",
    default=None,
    type=click.Path(dir_okay=False, path_type=Path),
    help="The report file (default report-RUN_ID.html).",
)
@click.option(
    "--tolerances",
    "tolerances_path",
    default=None,
    type=click.Path(dir_okay=False),
    help="Judge against these tolerances instead of those the run was recorded with.",
)
def report_command(run_id, db_path, out_path, tolerances_path) -> None:
    """Write the inspection report of a run: one self-contained HTML file."""
    from seamtrack.records.report import build_report, judge
    from seamtrack.records.tolerances import Tolerances

    out_path = out_path or Path(f"report-{run_id}.html")
    tol = load_tolerances_or_fail(tolerances_path) if tolerances_path else None
    store, run, images, readings = _load_run(db_path, run_id)
    store.close()
    tol = tol or Tolerances.from_json(run["tolerances"])
    if not out_path.parent.is_dir() and str(out_path.parent):
        raise CliError(f"no folder {out_path.parent} for the report")
    text = build_report(run, images, readings, tol, db_path=str(store.path))
    _write_atomic(out_path, text)
    v = judge(run, readings, tol)
    click.echo(
        f"run {run_id}: {v['verdict'].upper()} ({v['out']} of {v['readings']} readings out of tolerance); "
        f"report written to {out_path}"
    )


_EXPORT_COLUMNS = (
    "run_id",
    "image_idx",
    "line",
    "stripe",
    "seam",
    "leg",
    "leg_source",
    "s_mm",
    "s_frame",
    "gap_mm",
    "flush_mm",
    "verdict",
    "quality",
    "width_along_mm",
    "x_mm",
    "y_mm",
    "z_mm",
    "odom_x_mm",
    "odom_y_mm",
    "world_x_mm",
    "world_y_mm",
    "true_gap_mm",
    "true_flush_mm",
    "gap_u_mm",
    "gap_U95_mm",
    "gap_k",
    "flush_u_mm",
    "flush_U95_mm",
    "flush_k",
)


@click.command("export")
@click.argument("run_id", type=RUN_ID)
@db_option
@click.option(
    "--csv",
    "csv_path",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="The CSV file to write (one row per reading).",
)
@tolerances_option
def export_command(run_id, db_path, csv_path, tolerances_path) -> None:
    """Export a run's gap and flush readings, with their verdicts, as CSV."""
    import io

    from seamtrack.records.report import judge
    from seamtrack.records.tolerances import Tolerances

    tol = load_tolerances_or_fail(tolerances_path) if tolerances_path else None
    store, run, _, readings = _load_run(db_path, run_id)
    store.close()
    tol = tol or Tolerances.from_json(run["tolerances"])
    judge(run, readings, tol)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=_EXPORT_COLUMNS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    w.writerows(readings)
    _write_atomic(csv_path, buf.getvalue())
    click.echo(f"{len(readings)} readings of run {run_id} written to {csv_path}")


@click.command("replay")
@click.argument("log_path", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--sensor",
    "sensor_path",
    default=None,
    type=click.Path(dir_okay=False),
    help="Measure with this calibration instead of the one in the log.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the comparison as one JSON object.")
@click.option("--limit", type=COUNT, default=None, help="Only the first N images.")
def replay_command(log_path, sensor_path, as_json, limit) -> None:
    """Measure a run's logged images again with the current vision and report what changed.

    Exit code 0: no differences; 1: differences found; 2: the log cannot be read.
    """
    from seamtrack.records.replay import ReplayError, replay
    from seamtrack.sensor.config import load_sensor_config
    from seamtrack.vision.measure import measure

    if not log_path.is_file():
        raise CliError(f"no log at {log_path}")

    def load_head(text: str):
        if sensor_path is not None:
            return load_sensor_config(sensor_path)
        import tempfile

        with tempfile.TemporaryDirectory() as d:
            p = Path(d) / "sensor.toml"
            p.write_text(text, encoding="utf-8")
            return load_sensor_config(p)

    t0 = time.perf_counter()
    try:
        res = replay(log_path, measure_fn=measure, load_head=load_head, limit=limit)
    except (ReplayError, ConfigError) as exc:
        raise CliError(str(exc)) from None
    except ValueError as exc:  # a setting in the log the vision refuses (an edge break callout, say)
        raise CliError(f"{log_path}: {exc}") from None
    res["wall_time_s"] = round(time.perf_counter() - t0, 3)
    if as_json:
        click.echo(json.dumps(res))
    else:
        click.echo(
            f"{res['images']} images re-measured from {log_path}: {res['identical']} identical, "
            f"{res['different']} different ({res['case_changes']} case changes)"
        )
        for k, v in res["max_abs_diff"].items():
            if v:
                click.echo(f"  max |Δ{k}| {v:g}")
        for d in res["first_differences"]:
            click.echo(f"  image {d['index']}: {', '.join(d['fields'][:6])}")
        if res.get("cut"):
            cut = res["cut"]
            click.echo(
                f"  note: {cut['describe']}"
                + (f"; {cut['unpaired']} image(s) without their logged result not compared" if cut["unpaired"] else "")
                + f" (seamtrack log recover {log_path} writes a complete copy)"
            )
    if res["different"]:
        raise SystemExit(1)


@click.command("db-check", hidden=True)
@db_option
def db_check_command(db_path) -> None:
    """Run SQLite's integrity check on the results database."""
    store = _open(db_path)
    try:
        res = store.integrity_check()
    except sqlite3.DatabaseError as exc:
        raise CliError(f"{store.path}: {exc}") from None
    finally:
        store.close()
    click.echo(res)
    if res != "ok":
        raise SystemExit(1)


def live_option(f):
    f = click.option(
        "--live-port", type=PORT, default=8765, show_default=True, help="Port of the live Foxglove WebSocket."
    )(f)
    f = click.option(
        "--live-host",
        default="127.0.0.1",
        show_default=True,
        help="Address the live server binds to (localhost unless told otherwise).",
    )(f)
    return click.option("--live", is_flag=True, help="Serve the run's channels live to the Foxglove app (WebSocket).")(
        f
    )


def recording_options(f):
    """The options `seamtrack run` takes for recording."""
    f = live_option(f)
    f = click.option(
        "--mcap",
        "mcap_path",
        default=None,
        type=click.Path(dir_okay=False, path_type=Path),
        help="The run's MCAP log (default OUT/run.mcap).",
    )(f)
    f = click.option(
        "--log-every",
        type=COUNT,
        default=None,
        help="Log the camera frame of every N-th image only (the rest of the log is kept for all). "
        "Default: every image of a stop-and-go run, every 5th (5 a second) of a continuous one, "
        "whose 25 frames a second would cost more to encode than to measure.",
    )(f)
    f = click.option(
        "--log/--no-log",
        "write_log",
        default=True,
        show_default=True,
        help="Write the MCAP log (images, stripes, transforms) for Foxglove.",
    )(f)
    f = click.option(
        "--record/--no-record", default=True, show_default=True, help="Record the run in the results database."
    )(f)
    f = tolerances_option(f)
    return db_option(f)
