"""What a run records: its rows in the results database and its MCAP log.

Opened before the mission starts (:func:`start_recording`), fed every image
and frame as it comes, and closed with the run's summary at the end. The
simulation's truth (where each reading lies on the seam, the true pose
error) is recorded beside what was measured when there is a world.

Errors the user can fix (a database that cannot be opened, a tolerances file
that does not parse, a log that cannot be created) raise
:class:`RecordingError` with a one-line message.
"""

from __future__ import annotations

import dataclasses
import json
import sqlite3
from pathlib import Path

from seamtrack import __version__
from seamtrack.configfile import ConfigError

__all__ = [
    "Recording",
    "RecordingError",
    "default_log_every",
    "load_tolerances_or_raise",
    "results_db_path",
    "sensor_text_of",
    "start_recording",
]


class RecordingError(Exception):
    """The run cannot be recorded as asked (one line, for the user)."""


def results_db_path(path: Path | None) -> Path:
    """The results database a run records into: ``path``, or the default (./seamtrack.db, $SEAMTRACK_DB)."""
    from seamtrack.records.store import default_db_path

    return path if path is not None else default_db_path()


def load_tolerances_or_raise(path):
    from seamtrack.records.tolerances import load_tolerances

    try:
        return load_tolerances(path)
    except ConfigError as exc:
        raise RecordingError(str(exc)) from None


class Recording:
    """What `seamtrack run` records: the database rows and the MCAP log of one run."""

    def __init__(self, store, run_id: int | None, recorder, log, db_path: Path) -> None:
        self.store, self.run_id, self.recorder, self.log, self.db_path = store, run_id, recorder, log, db_path
        self.verdict: str | None = None  # the inspection's verdict, once finish() judged it

    def on_image(self, rec) -> None:
        if self.recorder is None:
            return
        try:
            self.recorder(rec)
        except sqlite3.Error as exc:
            raise RecordingError(f"recording into {self.db_path} failed at image {rec.index}: {exc}") from None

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
        return {
            "run_id": self.run_id,
            "db": str(self.db_path) if self.run_id is not None else None,
            "log": str(self.log.path) if self.log is not None and self.log.path is not None else None,
        }

    def describe_line(self) -> str:
        parts = []
        if self.run_id is not None:
            parts.append(
                f"  run {self.run_id} recorded in {self.db_path} (seamtrack report {self.run_id}"
                + (f" --db {self.db_path}" if str(self.db_path) != "seamtrack.db" else "")
                + ")"
            )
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
                self.verdict = verdict_of(self.store, self.store.run(self.run_id))
            finally:
                self.store.close()
        return warning


def verdict_of(store, run: dict, tol=None) -> str:
    """A recorded run's inspection verdict (records.report.judge) under its own tolerances or ``tol``."""
    from seamtrack.records.report import judge
    from seamtrack.records.tolerances import Tolerances

    tol = tol or Tolerances.from_json(run["tolerances"])
    return judge(run, store.readings(run["id"]), tol)["verdict"]


def _check_writable(path: Path) -> None:
    """RecordingError unless the log file can be created (its folder made, the file opened for writing)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        existed = path.exists()
        with open(path, "ab"):
            pass
        if not existed:
            path.unlink()
    except OSError as exc:
        raise RecordingError(f"cannot open the log: {path}: {exc.strerror or exc}") from None


def sensor_text_of(sensor_path) -> str:
    """The sensor TOML the run measures with (kept with the run, for replay)."""
    from seamtrack.sensor.config import default_sensor_text

    if sensor_path is None:
        return default_sensor_text()
    try:
        return Path(sensor_path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RecordingError(f"cannot read {sensor_path}: {exc}") from None


def _locate_fn(world):
    import numpy as np

    def locate(p):
        p = np.asarray(p, dtype=np.float32)
        lo, hi = p.min(axis=0), p.max(axis=0)
        f = world.seam_field(p[:, 0], p[:, 1], near=(lo[0], lo[1], hi[0], hi[1]))
        out = []
        for k, s, d in zip(f.seam, f.s, f.distance, strict=True):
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
        return {
            "position_error_mm": e.position_error_mm,
            "position_error_at_o_mm": e.position_error_at_o_mm,
            "angle_error_rad": e.angle_error,
            "straight": int(e.straight),
            "true_s_mm": e.s_mm,
            "true_leg": e.leg,
        }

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


def start_recording(
    *,
    db_path: Path | None,
    record: bool,
    tolerances_path,
    mcap_path: Path | None,
    live: tuple[str, int] | None,
    world,
    head,
    sensor_text: str,
    robot,
    controller: str,
    noise,
    seed,
    simulated: bool,
    log_every: int = 1,
    edge_break: str = "sharp",
    on_live=None,
    trace: dict | None = None,
) -> Recording:
    """Open the database and the log for a run about to start (RecordingError on any problem).

    ``on_live(url)`` is told where the live server listens, when there is one; ``trace`` (a
    traceability.Trace as a dict) goes into the runs row and the log's metadata.
    """
    from seamtrack.records.recorder import Recorder
    from seamtrack.records.store import RunInfo, Store, StoreError

    tol = load_tolerances_or_raise(tolerances_path)
    store = recorder = None
    run_id = None
    db = results_db_path(db_path)
    if mcap_path is not None:
        _check_writable(mcap_path)  # before the run row: a bad --mcap leaves no row behind
    polylines = _seam_polylines(world) if world is not None else None
    if record:
        try:
            store = Store(db, create=True)
        except StoreError as exc:
            raise RecordingError(str(exc)) from None
        info = RunInfo(
            controller=controller,
            simulated=simulated,
            software_version=__version__,
            tolerances_json=tol.to_json(),
            world=world.name if world is not None else None,
            robot=robot.name,
            robot_config=_jsonable(robot),
            sensor_name=head.name,
            sensor_calibration=sensor_text,
            noise=noise if simulated else None,
            seed=seed if simulated else None,
            b_mm=head.image_centre_x_mm,
            seam_polylines=polylines,
            mcap_path=str(mcap_path.resolve()) if mcap_path is not None else None,
            trace=trace,
        )
        run_id = store.begin_run(info)
        recorder = Recorder(
            store,
            run_id,
            locate=_locate_fn(world) if world is not None else None,
            leg_of=(lambda s, k: int(world.seams[k].leg_index(s))) if world is not None else None,
            evaluate=_evaluate_fn(world, head.image_centre_x_mm) if world is not None else None,
        )
    log = None
    if mcap_path is not None or live is not None:
        from seamtrack.records.mcap_log import RunLog

        meta = {
            "run_id": run_id,
            "db": str(db.resolve()) if record else None,
            "controller": controller,
            "world": world.name if world is not None else None,
            "noise": noise if simulated else None,
            "seed": seed if simulated else None,
            "robot": robot.name,
            "sensor": head.name,
            "software_version": __version__,
            "edge_break": edge_break,
            **{f"trace.{k}": v for k, v in (trace or {}).items()},
        }
        try:
            log = RunLog(
                mcap_path,
                head=head,
                sensor_toml=sensor_text,
                meta=meta,
                tolerances=tol,
                live=live,
                world_seams=polylines,
                image_every=log_every,
            )
        except (ImportError, OSError, RuntimeError) as exc:
            text = str(exc) if isinstance(exc, ImportError) else f"cannot open the log: {exc}"
            if store is not None and run_id is not None:  # what the check above could not foresee (a live port
                # in use): say so in the row (run_id is the row begun with the store)
                store.end_run(run_id, "error", text)
                store.close()
            raise RecordingError(text) from None
        if live is not None and on_live is not None:
            on_live(f"ws://{live[0]}:{log.port}")
    return Recording(store, run_id, recorder, log, db)
