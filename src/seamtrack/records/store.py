"""The results database: one SQLite file holding many runs (schema: docs/records.md).

Every image is committed as it is taken (WAL journal), so a run killed at any
moment keeps everything up to its last image and the file opens clean. The
file carries an application id and a schema version (``PRAGMA
application_id`` / ``user_version``): a file of another program, or of a newer
seamtrack, is refused with a message rather than misread; an older schema is
migrated forward in one transaction.

Only the standard library: the data in, plain rows out. Values are in the
project's units (mm, rad, s); angles in degrees appear only in the report.
"""

from __future__ import annotations

import json
import os
import socket
import sqlite3
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

__all__ = ["Store", "StoreError", "UnknownRun", "SCHEMA_VERSION", "APPLICATION_ID", "DEFAULT_DB", "default_db_path"]

#: 'STK1' — identifies a seamtrack results database among SQLite files.
APPLICATION_ID = 0x53544B31
SCHEMA_VERSION = 4
DEFAULT_DB = "seamtrack.db"


def default_db_path() -> Path:
    """``$SEAMTRACK_DB`` if set, else ``./seamtrack.db``."""
    return Path(os.environ.get("SEAMTRACK_DB", DEFAULT_DB))


class StoreError(RuntimeError):
    """The database cannot be used; the message (one line) says why."""


class UnknownRun(StoreError):
    """No run with that id."""


# --- schema ------------------------------------------------------------------
_V1 = """
CREATE TABLE runs (
    id              INTEGER PRIMARY KEY,
    started_utc     TEXT NOT NULL,
    ended_utc       TEXT,
    ended           TEXT,      -- finished | lost | fault | camera | interrupted | limit; NULL: running or killed
    reason          TEXT,
    world           TEXT,      -- world name (simulation) or site
    site            TEXT,
    robot           TEXT,
    robot_config    TEXT,      -- JSON
    sensor_name     TEXT,
    sensor_calibration TEXT,   -- the sensor TOML the vision used
    controller      TEXT NOT NULL,
    simulated       INTEGER NOT NULL,
    noise           TEXT,
    seed            INTEGER,
    software_version TEXT NOT NULL,
    host            TEXT,
    pid             INTEGER,
    b_mm            REAL,      -- image centre x of the head
    tolerances      TEXT NOT NULL,  -- JSON, as at run time
    seam_polylines  TEXT,      -- JSON [[[x_mm, y_mm], ...], ...] world frame (simulation) or NULL
    summary         TEXT,      -- JSON summary object at the end of the run
    mcap_path       TEXT,
    extra           TEXT       -- JSON, free
);
CREATE TABLE images (
    run_id          INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
    idx             INTEGER NOT NULL,
    t_s             REAL NOT NULL,
    odom_x_mm       REAL NOT NULL,
    odom_y_mm       REAL NOT NULL,
    odom_yaw_rad    REAL NOT NULL,
    odom_sigma_xy_mm REAL,
    path_mm         REAL NOT NULL, -- odometry distance travelled by O up to this image
    case_           TEXT NOT NULL, -- none | single | double
    reason          TEXT,
    n_seams         INTEGER NOT NULL,
    theta_rad       REAL,
    offset_mm       REAL,          -- l at the image centre x = b
    offset_at_o_mm  REAL,
    quality         REAL,          -- mean crossing quality of the first seam line, [0, 1]
    command         TEXT NOT NULL, -- JSON list of actions
    note            TEXT,
    search          INTEGER NOT NULL,
    finished        INTEGER NOT NULL,
    lost            INTEGER NOT NULL,
    vision_ms       REAL,
    control_ms      REAL,
    measurement     TEXT,          -- JSON (Measurement.to_json without timing)
    -- simulation truth, kept beside what was measured (NULL on hardware)
    true_x_mm       REAL,
    true_y_mm       REAL,
    true_yaw_rad    REAL,
    true_case       TEXT,
    true_theta_rad  REAL,
    true_offset_mm  REAL,
    true_offset_at_o_mm REAL,
    position_error_mm REAL,
    position_error_at_o_mm REAL,
    angle_error_rad REAL,
    straight        INTEGER,
    true_s_mm       REAL,
    true_leg        INTEGER,
    PRIMARY KEY (run_id, idx)
) WITHOUT ROWID;
CREATE TABLE readings (
    id              INTEGER PRIMARY KEY,
    run_id          INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
    image_idx       INTEGER NOT NULL,
    line            INTEGER NOT NULL, -- index of the seam line in the image
    stripe          TEXT NOT NULL,
    x_mm            REAL NOT NULL,    -- base frame
    y_mm            REAL NOT NULL,
    z_mm            REAL,
    odom_x_mm       REAL NOT NULL,
    odom_y_mm       REAL NOT NULL,
    world_x_mm      REAL,             -- simulation: through the true pose
    world_y_mm      REAL,
    s_mm            REAL NOT NULL,    -- position along the seam (frame in s_frame)
    s_frame         TEXT NOT NULL,    -- world: arc length on the true seam; odom: distance travelled
    seam            INTEGER,          -- index of the world's seam (simulation); NULL from odometry
    leg             INTEGER,          -- leg of that seam (world) or counted from the start (odom)
    leg_source      TEXT NOT NULL,    -- world (true leg) | odom (heading changes of the seam seen)
    gap_mm          REAL,             -- NULL where the vision withheld it (docs/readings.md: why)
    flush_mm        REAL,
    width_along_mm  REAL,
    quality         REAL,
    true_gap_mm     REAL,
    true_flush_mm   REAL
);
CREATE INDEX readings_run ON readings(run_id, s_mm);
"""

# One record vocabulary (docs/records.md): an image's index and case carry the
# names they have in images.csv and the log (``case`` is an SQL keyword: quoted).
_V2 = """
ALTER TABLE images RENAME COLUMN idx TO image_idx;
ALTER TABLE images RENAME COLUMN case_ TO "case";
"""


def _readings_uncertainty() -> str:
    """Every reading's standard and expanded uncertainty (docs/uncertainty.md): u, U and
    the coverage factor k of gap and flush, and the systematic (Type B: calibration, edge
    break) part of u, which the readings of one stretch share (it does not average down). U is
    ``*_U95_mm``: SQL's names ignore case, so ``gap_U_mm`` would be ``gap_u_mm``."""
    cols = (
        "gap_u_mm",
        "gap_U95_mm",
        "gap_k",
        "gap_u_sys_mm",
        "flush_u_mm",
        "flush_U95_mm",
        "flush_k",
        "flush_u_sys_mm",
    )
    return "\n".join(f"ALTER TABLE readings ADD COLUMN {c} REAL;" for c in cols)


def _runs_traceability() -> str:
    """Traceability of every run (docs/records.md): what was measured, with what, by whom.
    Runs recorded before these columns have them NULL (nothing was recorded then)."""
    columns = {
        "part_id": "TEXT",  # the part's identifier (serial number, tail/station number)
        "seam_id": "TEXT",  # the seam's identifier on that part
        "operator": "TEXT",  # who ran the inspection
        "robot_serial": "TEXT",  # the robot file's serial
        "sensor_serial": "TEXT",  # the head file's serial
        "calibration_sha256": "TEXT",  # SHA-256 of the head file's text the vision measured with
        "calibration_date": "TEXT",  # ISO date of that calibration
        "calibration_valid_until": "TEXT",  # ISO date it expires
        "calibration_expired": "INTEGER",  # 1: the run was made with an expired calibration; NULL: no expiry stated
    }
    return "\n".join(f"ALTER TABLE runs ADD COLUMN {k} {t};" for k, t in columns.items())


# version 3: both arrived in the same release, so one step
_V3 = _readings_uncertainty() + "\n" + _runs_traceability()
#: The traceability columns of the runs table, as RunInfo.trace carries them.
TRACE_COLUMNS = (
    "part_id",
    "seam_id",
    "operator",
    "robot_serial",
    "sensor_serial",
    "calibration_sha256",
    "calibration_date",
    "calibration_valid_until",
    "calibration_expired",
)

# version 4: which evidence read each reading's gap (Crossing.gap_source: ``stripe``,
# ``ambient``, ``stripe+ambient``, ``stripe, across the map's direction``, or why none)
_V4 = "ALTER TABLE readings ADD COLUMN gap_source TEXT;"

# version -> SQL that brings a database from version-1 to version. Never edit a
# released step: add the next one (and say what it changes in docs/records.md).
MIGRATIONS: dict[int, str] = {1: _V1, 2: _V2, 3: _V3, 4: _V4}


def _utc_now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _pid_alive(pid: int | None) -> bool:
    if not pid:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@dataclass(frozen=True)
class RunInfo:
    """What a run is: everything the runs table keeps at its start."""

    controller: str
    simulated: bool
    software_version: str
    tolerances_json: str
    world: str | None = None
    site: str | None = None
    robot: str | None = None
    robot_config: dict[str, Any] | None = None
    sensor_name: str | None = None
    sensor_calibration: str | None = None
    noise: str | None = None
    seed: int | None = None
    b_mm: float | None = None
    seam_polylines: list[Any] | None = None
    mcap_path: str | None = None
    extra: dict[str, Any] | None = None
    trace: dict[str, Any] | None = None  # traceability.Trace.to_dict(): the TRACE_COLUMNS ("part" as part_id)


_IMAGE_COLUMNS = (
    "image_idx",
    "t_s",
    "odom_x_mm",
    "odom_y_mm",
    "odom_yaw_rad",
    "odom_sigma_xy_mm",
    "path_mm",
    "case",
    "reason",
    "n_seams",
    "theta_rad",
    "offset_mm",
    "offset_at_o_mm",
    "quality",
    "command",
    "note",
    "search",
    "finished",
    "lost",
    "vision_ms",
    "control_ms",
    "measurement",
    "true_x_mm",
    "true_y_mm",
    "true_yaw_rad",
    "true_case",
    "true_theta_rad",
    "true_offset_mm",
    "true_offset_at_o_mm",
    "position_error_mm",
    "position_error_at_o_mm",
    "angle_error_rad",
    "straight",
    "true_s_mm",
    "true_leg",
)
_READING_COLUMNS = (
    "image_idx",
    "line",
    "stripe",
    "x_mm",
    "y_mm",
    "z_mm",
    "odom_x_mm",
    "odom_y_mm",
    "world_x_mm",
    "world_y_mm",
    "s_mm",
    "s_frame",
    "seam",
    "leg",
    "leg_source",
    "gap_mm",
    "gap_source",
    "flush_mm",
    "width_along_mm",
    "quality",
    "true_gap_mm",
    "true_flush_mm",
    "gap_u_mm",
    "gap_U95_mm",
    "gap_k",
    "gap_u_sys_mm",
    "flush_u_mm",
    "flush_U95_mm",
    "flush_k",
    "flush_u_sys_mm",
)
_QUOTED_IMAGE_COLUMNS = ", ".join(f'"{k}"' for k in _IMAGE_COLUMNS)  # "case" is an SQL keyword
_INSERT_IMAGE = (
    f"INSERT INTO images (run_id, {_QUOTED_IMAGE_COLUMNS}) VALUES ({', '.join('?' * (len(_IMAGE_COLUMNS) + 1))})"
)
_INSERT_READING = (
    f"INSERT INTO readings (run_id, {', '.join(_READING_COLUMNS)}) "
    f"VALUES ({', '.join('?' * (len(_READING_COLUMNS) + 1))})"
)


class Store:
    """A results database file.

    ``create=True`` makes the file if it does not exist (recording);
    ``create=False`` (reading: ``runs``, ``report``, ``export``) requires it.
    Raises :class:`StoreError` for a missing, foreign, newer or corrupt file.
    """

    def __init__(self, path: str | Path, *, create: bool = False) -> None:
        self.path = Path(path)
        if not create and not self.path.is_file():
            raise StoreError(f"no results database at {self.path}")
        if create and self.path.exists() and not self.path.is_file():
            raise StoreError(f"{self.path} is not a file")
        self._timeout_s = 10.0
        self.empty = False
        try:
            self.conn = sqlite3.connect(
                str(self.path), timeout=self._timeout_s, isolation_level=None, check_same_thread=False
            )
        except sqlite3.Error as exc:
            raise StoreError(f"cannot open the database {self.path}: {exc}") from None
        self.conn.row_factory = sqlite3.Row
        try:
            self._prepare(create)
        except sqlite3.DatabaseError as exc:
            self.conn.close()
            raise StoreError(f"{self.path} is not a usable seamtrack database ({exc})") from None
        except StoreError:
            self.conn.close()
            raise

    # --- opening, versions -------------------------------------------------
    def _state(self) -> tuple[int, int, int]:
        """(application id, schema version, number of schema objects), read in ONE statement so
        that the three are of the same moment (another process may be creating the file)."""
        row = self.conn.execute(
            "SELECT (SELECT application_id FROM pragma_application_id), "
            "(SELECT user_version FROM pragma_user_version), (SELECT count(*) FROM sqlite_master)"
        ).fetchone()
        return int(row[0]), int(row[1]), int(row[2])

    def _refuse(self, app: int, version: int, n_objects: int) -> None:
        """Raise if a file in this state is not ours to use (foreign, or newer)."""
        if app != APPLICATION_ID and n_objects:
            raise StoreError(f"{self.path} is not a seamtrack results database")
        if app == APPLICATION_ID and version > SCHEMA_VERSION:
            raise StoreError(
                f"{self.path} has schema version {version}, newer than this seamtrack reads "
                f"({SCHEMA_VERSION}): upgrade seamtrack"
            )

    def _prepare(self, create: bool) -> None:
        """Check the file, and (``create``) make or migrate it, safely against any number of
        processes doing the same at once.

        A file with no schema at all (a new file, or the 0-byte file a process killed while
        creating it leaves) is a new database: made when recording, read as empty otherwise.
        Making it: the journal is switched to WAL first, outside any transaction (SQLite cannot
        switch inside one; concurrent switches are retried while another process holds the
        lock), then the schema is made or migrated under ``BEGIN EXCLUSIVE``, the state read
        again inside that transaction: the one process that finds it new makes it, the others
        find it made. Each step is all-or-nothing, so a kill at any moment leaves either a new
        (empty) file or a whole one.
        """
        c = self.conn
        c.execute(f"PRAGMA busy_timeout = {int(self._timeout_s * 1000)}")
        app, version, n_objects = self._state()
        self._refuse(app, version, n_objects)
        self.empty = n_objects == 0
        # a file of an older schema is migrated whenever it is opened (reading it too: the
        # readers know today's columns only), under the same lock as a creation
        older = app == APPLICATION_ID and n_objects > 0 and version < SCHEMA_VERSION
        if not create and not older:
            if not self.empty:
                c.execute("PRAGMA foreign_keys = ON")
            return
        self._set_wal()
        c.execute("BEGIN EXCLUSIVE")
        committed = False
        try:
            app, version, n_objects = self._state()  # again: what the winner of the race left
            self._refuse(app, version, n_objects)
            if app != APPLICATION_ID:
                version = 0
            if version < SCHEMA_VERSION:
                # statement by statement: executescript() would COMMIT half-way
                for v in range(version + 1, SCHEMA_VERSION + 1):
                    for stmt in _statements(MIGRATIONS[v]):
                        c.execute(stmt)
                c.execute(f"PRAGMA application_id = {APPLICATION_ID}")
                c.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
            c.execute("COMMIT")
            committed = True
        finally:
            if not committed:  # whatever stopped it (the exception goes on): no half-made schema
                c.execute("ROLLBACK")
        self.empty = False
        c.execute("PRAGMA foreign_keys = ON")
        # WAL + NORMAL: a commit survives the process being killed (SIGKILL);
        # only a power cut can lose the last commits, never the file's integrity.
        c.execute("PRAGMA synchronous = NORMAL")

    def _set_wal(self) -> None:
        """Switch the journal to WAL (persistent in the file), retrying while another process
        holds the lock: the switch needs the file to itself and does not wait on busy_timeout."""
        c = self.conn
        deadline = time.monotonic() + self._timeout_s
        delay = 0.001
        while True:
            try:
                mode = c.execute("PRAGMA journal_mode").fetchone()[0].lower()
                if mode == "wal" or c.execute("PRAGMA journal_mode = WAL").fetchone()[0].lower() == "wal":
                    return
            except sqlite3.OperationalError as exc:
                if "locked" not in str(exc) and "busy" not in str(exc):
                    raise
            if time.monotonic() > deadline:
                raise StoreError(
                    f"{self.path}: could not switch the journal to WAL within "
                    f"{self._timeout_s:g} s (another process holds the database)"
                )
            time.sleep(delay)
            delay = min(2 * delay, 0.05)

    @property
    def schema_version(self) -> int:
        return int(self.conn.execute("PRAGMA user_version").fetchone()[0])

    def integrity_check(self) -> str:
        """``"ok"`` or what SQLite found wrong."""
        rows = self.conn.execute("PRAGMA integrity_check").fetchall()
        return "; ".join(r[0] for r in rows)

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- writing -----------------------------------------------------------
    def begin_run(self, info: RunInfo) -> int:
        """Add a run (committed at once, with its traceability) and return its id."""
        t = {**(info.trace or {}), "part_id": (info.trace or {}).get("part")}
        expired = t.get("calibration_expired")
        values = {
            "started_utc": _utc_now(),
            "world": info.world,
            "site": info.site,
            "robot": info.robot,
            "robot_config": _json(info.robot_config),
            "sensor_name": info.sensor_name,
            "sensor_calibration": info.sensor_calibration,
            "controller": info.controller,
            "simulated": int(info.simulated),
            "noise": info.noise,
            "seed": info.seed,
            "software_version": info.software_version,
            "host": socket.gethostname(),
            "pid": os.getpid(),
            "b_mm": info.b_mm,
            "tolerances": info.tolerances_json,
            "seam_polylines": _json(info.seam_polylines),
            "mcap_path": info.mcap_path,
            "extra": _json(info.extra),
            **{k: t.get(k) for k in TRACE_COLUMNS},
            "calibration_expired": None if expired is None else int(expired),
        }
        cur = self.conn.execute(
            f"INSERT INTO runs ({', '.join(values)}) VALUES ({', '.join('?' * len(values))})", tuple(values.values())
        )
        assert cur.lastrowid is not None  # an INSERT sets it
        return cur.lastrowid

    def add_image(self, run_id: int, image: dict[str, Any], readings: Iterable[dict[str, Any]] = ()) -> None:
        """One image and its readings, committed together (one transaction)."""
        c = self.conn
        c.execute("BEGIN")
        committed = False
        try:
            c.execute(_INSERT_IMAGE, (run_id, *(image.get(k) for k in _IMAGE_COLUMNS)))
            c.executemany(_INSERT_READING, [(run_id, *(r.get(k) for k in _READING_COLUMNS)) for r in readings])
            c.execute("COMMIT")
            committed = True
        finally:
            if not committed:  # whatever stopped it (the exception goes on): not half an image
                c.execute("ROLLBACK")

    def end_run(self, run_id: int, ended: str, reason: str, summary: dict[str, Any] | None = None) -> None:
        self.conn.execute(
            "UPDATE runs SET ended_utc = ?, ended = ?, reason = ?, summary = ? WHERE id = ?",
            (_utc_now(), ended, reason, _json(summary), run_id),
        )

    def set_mcap_path(self, run_id: int, path: str | None) -> None:
        self.conn.execute("UPDATE runs SET mcap_path = ? WHERE id = ?", (path, run_id))

    # --- reading -----------------------------------------------------------
    def runs(self) -> list[dict[str, Any]]:
        """Every run, newest first, with its image and reading counts and its state
        (``ended``, or ``running`` / ``killed`` for a run that never ended)."""
        if self.empty:
            return []
        rows = self.conn.execute(
            "SELECT r.*, (SELECT count(*) FROM images i WHERE i.run_id = r.id) AS n_images, "
            "(SELECT count(*) FROM readings g WHERE g.run_id = r.id) AS n_readings "
            "FROM runs r ORDER BY r.id DESC"
        ).fetchall()
        return [self._run_dict(r) for r in rows]

    def run(self, run_id: int) -> dict[str, Any]:
        if self.empty:
            raise UnknownRun(f"no run {run_id} in {self.path} (a new database: no runs yet)")
        r = self.conn.execute(
            "SELECT r.*, (SELECT count(*) FROM images i WHERE i.run_id = r.id) AS n_images, "
            "(SELECT count(*) FROM readings g WHERE g.run_id = r.id) AS n_readings "
            "FROM runs r WHERE r.id = ?",
            (run_id,),
        ).fetchone()
        if r is None:
            n = self.conn.execute("SELECT count(*) FROM runs").fetchone()[0]
            raise UnknownRun(
                f"no run {run_id} in {self.path} ({n} run{'s' if n != 1 else ''}; `seamtrack runs` lists them)"
            )
        return self._run_dict(r)

    def _run_dict(self, r: sqlite3.Row) -> dict[str, Any]:
        d = dict(r)
        for k in ("robot_config", "seam_polylines", "summary", "extra"):
            d[k] = json.loads(d[k]) if d[k] else None
        d["simulated"] = bool(d["simulated"])
        if d.get("calibration_expired") is not None:
            d["calibration_expired"] = bool(d["calibration_expired"])
        if d["ended"] is None:
            alive = d["host"] == socket.gethostname() and _pid_alive(d["pid"])
            d["state"] = "running" if alive else "killed"
        else:
            d["state"] = d["ended"]
        return d

    def images(self, run_id: int) -> list[dict[str, Any]]:
        if self.empty:
            return []
        rows = self.conn.execute("SELECT * FROM images WHERE run_id = ? ORDER BY image_idx", (run_id,)).fetchall()
        return [dict(r) for r in rows]

    def readings(self, run_id: int) -> list[dict[str, Any]]:
        if self.empty:
            return []
        rows = self.conn.execute(
            "SELECT * FROM readings WHERE run_id = ? ORDER BY image_idx, line, stripe", (run_id,)
        ).fetchall()
        return [dict(r) for r in rows]


def _json(v: object) -> str | None:
    return None if v is None else json.dumps(v, separators=(",", ":"))


def _statements(script: str) -> list[str]:
    """Split a schema script into statements (no semicolons inside our statements' strings)."""
    out, buf = [], []
    for line in script.splitlines():
        code = line.split("--", 1)[0]
        buf.append(code)
        if code.rstrip().endswith(";"):
            stmt = "\n".join(buf).strip()
            if stmt.strip(";").strip():
                out.append(stmt)
            buf = []
    if "".join(buf).strip():
        out.append("\n".join(buf))
    return out


def open_store(path: str | Path, *, create: bool = False, on_error: Callable[[str], Exception] | None = None) -> Store:
    """:class:`Store` with its :class:`StoreError` turned into ``on_error(message)`` (the CLI's error)."""
    try:
        return Store(path, create=create)
    except StoreError as exc:
        if on_error is None:
            raise
        raise on_error(str(exc)) from None
