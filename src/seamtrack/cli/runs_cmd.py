"""`seamtrack runs | report | export | replay`, and the recording of `seamtrack run`.

Reading commands never write: a missing, foreign or corrupt database, or an
unknown run id, is a one-line error with exit code 2, and no output file is
touched.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import sqlite3
import time
from pathlib import Path

import click

from seamtrack import __version__
from seamtrack.cli import COUNT, PORT, RUN_ID, CliError, main
from seamtrack.configfile import ConfigError

__all__ = ["Recording", "start_recording", "db_option", "tolerances_option"]


def db_option(f):
    return click.option("--db", "db_path", default=None, type=click.Path(dir_okay=False, path_type=Path),
                        help="Results database (default ./seamtrack.db, or $SEAMTRACK_DB).")(f)


def tolerances_option(f):
    return click.option("--tolerances", "tolerances_path", default=None, type=click.Path(dir_okay=False),
                        help="Tolerances file (TOML; default gap 0.5–1.5 mm, |flush| ≤ 0.3 mm).")(f)


def _db(path: Path | None) -> Path:
    from seamtrack.records.store import default_db_path

    return path if path is not None else default_db_path()


def load_tolerances_or_fail(path):
    from seamtrack.records.tolerances import load_tolerances

    try:
        return load_tolerances(path)
    except ConfigError as exc:
        raise CliError(str(exc)) from None


def _open(path: Path | None, *, create: bool = False):
    from seamtrack.records.store import Store, StoreError

    try:
        return Store(_db(path), create=create)
    except StoreError as exc:
        raise CliError(str(exc)) from None


# --- recording a run ---------------------------------------------------------------------
class Recording:
    """What `seamtrack run` records: the database rows and the MCAP log of one run."""

    def __init__(self, store, run_id: int, recorder, log, db_path: Path) -> None:
        self.store, self.run_id, self.recorder, self.log, self.db_path = store, run_id, recorder, log, db_path
        self.verdict: str | None = None  # the inspection's verdict, once finish() judged it

    def on_image(self, rec) -> None:
        if self.recorder is None:
            return
        try:
            self.recorder(rec)
        except sqlite3.Error as exc:
            raise CliError(f"recording into {self.db_path} failed at image {rec.index}: {exc}") from None

    def on_frame(self, rec, frame) -> None:
        if self.log is not None:
            self.log.on_frame(rec, frame)

    def abort(self) -> None:
        """The mission raised: keep what was recorded, mark the run as ended in error."""
        if self.log is not None:
            try:
                self.log.close()
            except Exception:  # noqa: BLE001 - the original error is the one to show
                pass
            self.log = None
        if self.store is not None:
            try:
                self.store.end_run(self.run_id, "error", "the run stopped on an error")
                self.store.close()
            except sqlite3.Error:
                pass
            self.store = None

    def describe(self) -> dict:
        return {"run_id": self.run_id, "db": str(self.db_path) if self.run_id is not None else None,
                "log": str(self.log.path) if self.log is not None and self.log.path is not None else None}

    def describe_line(self) -> str:
        parts = []
        if self.run_id is not None:
            parts.append(f"  run {self.run_id} recorded in {self.db_path} (seamtrack report {self.run_id}"
                         + (f" --db {self.db_path}" if str(self.db_path) != "seamtrack.db" else "") + ")")
        if self.log is not None and self.log.path is not None:
            parts.append(f"  log: {self.log.path} (Foxglove; seamtrack replay {self.log.path})")
        return "\n".join(parts) if parts else "  not recorded (--no-record --no-log)"

    def finish(self, result, summary: dict | None) -> str | None:
        """Close the log and end the run's row; returns a warning line, if any."""
        warning = None
        if self.log is not None:
            try:
                self.log.close()
            except RuntimeError as exc:
                warning = str(exc)
        if self.store is not None:
            self.store.end_run(self.run_id, result.ended, result.reason, summary)
            try:
                self.verdict = _verdict_of(self.store, self.store.run(self.run_id))
            finally:
                self.store.close()
        return warning


def sensor_text_of(sensor_path) -> str:
    """The sensor TOML the run measures with (kept with the run, for replay)."""
    from seamtrack.sensor.config import default_sensor_text

    if sensor_path is None:
        return default_sensor_text()
    try:
        return Path(sensor_path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise CliError(f"cannot read {sensor_path}: {exc}") from None


def _locate_fn(world):
    import numpy as np

    def locate(p):
        p = np.asarray(p, dtype=np.float32)
        lo, hi = p.min(axis=0), p.max(axis=0)
        f = world.seam_field(p[:, 0], p[:, 1], near=(lo[0], lo[1], hi[0], hi[1]))
        out = []
        for k, s, d in zip(f.seam, f.s, f.distance):
            k = int(k)
            if k < 0 or abs(float(d)) > 5.0:
                out.append(None)
            else:
                out.append((float(s), k, int(world.seams[k].leg_index(float(s)))))
        return out

    return locate


def _evaluate_fn(world, b_mm: float):
    from seamtrack.evaluate import evaluate_pose

    def evaluate(pose):
        e = evaluate_pose(world, pose, b_mm)
        if e.seam < 0:
            return None
        return {"position_error_mm": e.position_error_mm, "position_error_at_o_mm": e.position_error_at_o_mm,
                "angle_error_rad": e.angle_error, "straight": int(e.straight), "true_s_mm": e.s_mm,
                "true_leg": e.leg}

    return evaluate


def _seam_polylines(world, step_mm: float = 5.0):
    import numpy as np

    out = []
    for seam in world.seams:
        s = np.append(np.arange(0.0, seam.length, step_mm), seam.length)
        out.append([[round(float(v), 2) for v in seam.point_at(float(x))] for x in s])
    return out


def _jsonable(obj):
    try:
        return json.loads(json.dumps(dataclasses.asdict(obj), default=lambda v: getattr(v, "tolist", lambda: str(v))()))
    except TypeError:
        return None


def default_log_every(continuous: bool) -> int:
    """Frames logged by default: every one of a stop-and-go run; every 5th (5 a second) of a
    continuous one, whose 25 frames a second would cost more to log than to measure."""
    return 5 if continuous else 1


def start_recording(*, db_path: Path | None, record: bool, tolerances_path, mcap_path: Path | None,
                    live: tuple[str, int] | None, world, head, sensor_text: str, robot, controller: str,
                    noise, seed, simulated: bool, log_every: int = 1, edge_break: str = "sharp") -> Recording:
    """Open the database and the log for a run about to start (CliError on any problem)."""
    from seamtrack.records.recorder import Recorder
    from seamtrack.records.store import RunInfo

    tol = load_tolerances_or_fail(tolerances_path)
    store = recorder = None
    run_id = None
    db = _db(db_path)
    if mcap_path is not None:
        _check_writable(mcap_path)  # before the run row: a bad --mcap leaves no row behind
    polylines = _seam_polylines(world) if world is not None else None
    if record:
        store = _open(db_path, create=True)
        info = RunInfo(controller=controller, simulated=simulated, software_version=__version__,
                       tolerances_json=tol.to_json(), world=world.name if world is not None else None,
                       robot=robot.name, robot_config=_jsonable(robot), sensor_name=head.name,
                       sensor_calibration=sensor_text, noise=noise if simulated else None,
                       seed=seed if simulated else None, b_mm=head.image_centre_x_mm, seam_polylines=polylines,
                       mcap_path=str(mcap_path.resolve()) if mcap_path is not None else None)
        run_id = store.begin_run(info)
        recorder = Recorder(store, run_id, locate=_locate_fn(world) if world is not None else None,
                            evaluate=_evaluate_fn(world, head.image_centre_x_mm) if world is not None else None)
    log = None
    if mcap_path is not None or live is not None:
        from seamtrack.records.mcap_log import RunLog

        meta = {"run_id": run_id, "db": str(db.resolve()) if record else None, "controller": controller,
                "world": world.name if world is not None else None, "noise": noise if simulated else None,
                "seed": seed if simulated else None, "robot": robot.name, "sensor": head.name,
                "software_version": __version__, "edge_break": edge_break}
        try:
            log = RunLog(mcap_path, head=head, sensor_toml=sensor_text, meta=meta, tolerances=tol, live=live,
                         world_seams=polylines, image_every=log_every)
        except (ImportError, OSError, RuntimeError) as exc:
            text = str(exc) if isinstance(exc, ImportError) else f"cannot open the log: {exc}"
            if store is not None:  # what the check above could not foresee (a live port in use): say so in the row
                store.end_run(run_id, "error", text)
                store.close()
            raise CliError(text) from None
        if live is not None:
            click.echo(f"serving the run live on ws://{live[0]}:{log.port} (open it in Foxglove)", err=True)
    return Recording(store, run_id, recorder, log, db)


def _check_writable(path: Path) -> None:
    """CliError unless the log file can be created (its folder made, the file opened for writing)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        existed = path.exists()
        with open(path, "ab"):
            pass
        if not existed:
            path.unlink()
    except OSError as exc:
        raise CliError(f"cannot open the log: {path}: {exc.strerror or exc}") from None


# --- runs ----------------------------------------------------------------------------------------
def _verdict_of(store, run: dict, tol=None) -> str:
    from seamtrack.records.report import judge
    from seamtrack.records.tolerances import Tolerances

    tol = tol or Tolerances.from_json(run["tolerances"])
    return judge(run, store.readings(run["id"]), tol)["verdict"]


@main.command("runs")
@db_option
@click.option("--json", "as_json", is_flag=True, help="One JSON object per run, one a line.")
def runs_command(db_path, as_json) -> None:
    """List the runs in the results database (newest first)."""
    store = _open(db_path)
    try:
        runs = store.runs()
        rows = []
        for r in runs:
            rows.append({"id": r["id"], "started_utc": r["started_utc"], "world": r["world"] or r["site"] or "",
                         "controller": r["controller"], "images": r["n_images"], "readings": r["n_readings"],
                         "state": r["state"], "verdict": _verdict_of(store, r)})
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
    click.echo(f"{'id':>4}  {'started (UTC)':<25}  {'world':<16} {'controller':<10} {'images':>6} "
               f"{'readings':>8}  {'ended':<11} verdict")
    for r in rows:
        click.echo(f"{r['id']:>4}  {r['started_utc']:<25}  {r['world'][:16]:<16} {r['controller'][:10]:<10} "
                   f"{r['images']:>6} {r['readings']:>8}  {r['state']:<11} {r['verdict'].upper()}")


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


@main.command("report")
@click.argument("run_id", type=RUN_ID)
@db_option
@click.option("--out", "out_path", default=None, type=click.Path(dir_okay=False, path_type=Path),
              help="The report file (default report-RUN_ID.html).")
@click.option("--tolerances", "tolerances_path", default=None, type=click.Path(dir_okay=False),
              help="Judge against these tolerances instead of those the run was recorded with.")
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
    click.echo(f"run {run_id}: {v['verdict'].upper()} ({v['out']} of {v['readings']} readings out of tolerance); "
               f"report written to {out_path}")


_EXPORT_COLUMNS = ("run_id", "image_idx", "line", "stripe", "seam", "leg", "leg_source", "s_mm", "s_frame",
                   "gap_mm", "flush_mm", "verdict", "quality", "width_along_mm", "x_mm", "y_mm", "z_mm",
                   "odom_x_mm", "odom_y_mm", "world_x_mm", "world_y_mm", "true_gap_mm", "true_flush_mm")


@main.command("export")
@click.argument("run_id", type=RUN_ID)
@db_option
@click.option("--csv", "csv_path", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="The CSV file to write (one row per reading).")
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


@main.command("replay")
@click.argument("log_path", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--sensor", "sensor_path", default=None, type=click.Path(dir_okay=False),
              help="Measure with this calibration instead of the one in the log.")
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
        click.echo(f"{res['images']} images re-measured from {log_path}: {res['identical']} identical, "
                   f"{res['different']} different ({res['case_changes']} case changes)")
        for k, v in res["max_abs_diff"].items():
            if v:
                click.echo(f"  max |Δ{k}| {v:g}")
        for d in res["first_differences"]:
            click.echo(f"  image {d['index']}: {', '.join(d['fields'][:6])}")
        if res.get("cut"):
            cut = res["cut"]
            click.echo(f"  note: {cut['describe']}" + (f"; {cut['unpaired']} image(s) without their logged result "
                                                       "not compared" if cut["unpaired"] else "")
                       + f" (seamtrack log recover {log_path} writes a complete copy)")
    if res["different"]:
        raise SystemExit(1)


@main.command("db-check", hidden=True)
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
    f = click.option("--live-port", type=PORT, default=8765, show_default=True,
                     help="Port of the live Foxglove WebSocket.")(f)
    f = click.option("--live-host", default="127.0.0.1", show_default=True,
                     help="Address the live server binds to (localhost unless told otherwise).")(f)
    return click.option("--live", is_flag=True,
                        help="Serve the run's channels live to the Foxglove app (WebSocket).")(f)


def recording_options(f):
    """The options `seamtrack run` takes for recording."""
    f = live_option(f)
    f = click.option("--mcap", "mcap_path", default=None, type=click.Path(dir_okay=False, path_type=Path),
                     help="The run's MCAP log (default OUT/run.mcap).")(f)
    f = click.option("--log-every", type=COUNT, default=None,
                     help="Log the camera frame of every N-th image only (the rest of the log is kept for all). "
                          "Default: every image of a stop-and-go run, every 5th (5 a second) of a continuous one, "
                          "whose 25 frames a second would cost more to encode than to measure.")(f)
    f = click.option("--log/--no-log", "write_log", default=True, show_default=True,
                     help="Write the MCAP log (images, stripes, transforms) for Foxglove.")(f)
    f = click.option("--record/--no-record", default=True, show_default=True,
                     help="Record the run in the results database.")(f)
    f = tolerances_option(f)
    return db_option(f)
