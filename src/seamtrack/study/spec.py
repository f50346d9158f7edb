"""A gauge study's spec: its TOML file, checked whole before anything runs (docs/study.md).

A crossed gage R&R study measures every *station* (the study's parts) with
every *operator* (what the user varies) in several *trials* (repeated runs).
Each run goes once along the seam and reads every station.

Stations are defined from features the robot finds again on any part — the
k-th corner it passes (``corner = k``; 0 is where it was placed, a marked
start) and a distance past it along the seam (``after_mm``) — not by
odometry arc length from the start alone, which drifts 1–2 % over metres.
In simulation a station may instead be an arc length on the world's seam
(``s_mm``), found by the truth: no re-finding error at all (a reference for
what the feature-defined stations cost).

Operators (``[operators] vary``):

- ``calibration``: one calibration of the head per entry of ``draws`` (a
  seed). The head file is the physical head that renders; each operator's
  vision measures with that head as one careful calibration would leave it:
  off by the noise profile's calibration residuals (``sim.noise.perturb_head``,
  of the order of 0.05 mm and 0.03°) drawn with the seed. Drawn from the
  stated uncertainty, not by calibrating simulated plate sets (which costs
  minutes of rendering per draw).
- ``start``: one start pose per entry of ``starts`` (``[offset_mm, yaw_deg]``
  from the seam); one calibration for all.
- ``robot``: one robot file per entry of ``robots``; one calibration for all.

The schema is pydantic's (unknown keys forbidden, types checked); every
problem is a :class:`StudySpecError` with one line naming the key.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

__all__ = ["Station", "StudySpec", "StudySpecError", "load_study_spec", "parse_study_spec", "MIN_CORNER_CLEARANCE_MM"]

#: A station nearer than this to a corner is refused: there a stripe (70 mm to each side of the
#: centre line, ahead of O) crosses both legs, and a reading may belong to either.
MIN_CORNER_CLEARANCE_MM = 30.0


class StudySpecError(ValueError):
    """A study spec that cannot be run; the message names the key."""


class _Station(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(min_length=1)
    corner: int | None = Field(default=None, ge=0)
    after_mm: float | None = Field(default=None, ge=0)
    s_mm: float | None = Field(default=None, ge=0)

    @model_validator(mode="after")
    def _one_way(self):
        feature = self.corner is not None or self.after_mm is not None
        if feature and self.s_mm is not None:
            raise ValueError("give corner and after_mm (a feature the robot finds) or s_mm (simulation), not both")
        if not feature and self.s_mm is None:
            raise ValueError("needs corner and after_mm (or, in simulation, s_mm)")
        if feature and (self.corner is None or self.after_mm is None):
            raise ValueError("corner and after_mm go together")
        return self


class _Operators(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    vary: Literal["calibration", "start", "robot"]
    draws: list[int] | None = None
    starts: list[tuple[float, float]] | None = None
    robots: list[str] | None = None

    @model_validator(mode="after")
    def _the_list(self):
        key = {"calibration": "draws", "start": "starts", "robot": "robots"}[self.vary]
        for other in ("draws", "starts", "robots"):
            if other != key and getattr(self, other) is not None:
                raise ValueError(f"{other} is not used when vary = {self.vary!r} (give {key})")
        values = getattr(self, key)
        if values is None:
            raise ValueError(f"vary = {self.vary!r} needs {key}: one entry per operator")
        if len(values) < 2:
            raise ValueError(f"{key}: a study needs at least 2 operators, got {len(values)}")
        if len(set(map(str, values))) != len(values):
            raise ValueError(f"{key}: an operator appears twice")
        return self


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = "study"
    description: str = ""
    world: str
    controller: Literal["stepwise", "continuous"] = "continuous"
    noise: Literal["ideal", "realistic", "harsh"] = "realistic"
    sensor: str = "default"
    tolerances: str
    seed: int = Field(default=1, ge=0)
    trials: int
    window_mm: float = 5.0
    max_time_s: float = 300.0
    max_seam_mm: float | None = None
    operators: _Operators
    station: list[_Station] = Field(min_length=2)

    @field_validator("trials")
    @classmethod
    def _trials(cls, v):
        if v < 2:
            raise ValueError(f"a study needs at least 2 trials (repeatability is their spread), got {v}")
        if v > 10:
            raise ValueError(f"at most 10 trials (the control-chart constants are tabulated to 10), got {v}")
        return v

    @field_validator("window_mm", "max_time_s", "max_seam_mm")
    @classmethod
    def _positive(cls, v):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise ValueError(f"must be a positive number, got {v!r}")
        return v


@dataclass(frozen=True)
class Station:
    """One station: ``corner``/``after_mm`` (found by the robot) or ``s_mm`` (simulation, by the truth).

    ``true_s_mm`` is its arc length on the world's seam (simulation; None on a real part);
    ``leg_mm`` the length of its leg (the corner to the next one).
    """

    name: str
    corner: int | None
    after_mm: float | None
    s_mm: float | None
    true_s_mm: float | None = None

    @property
    def label(self) -> str:
        if self.s_mm is not None:
            return f"{self.name} (s = {self.s_mm:g} mm)"
        where = "the start" if self.corner == 0 else f"corner {self.corner}"
        return f"{self.name} ({self.after_mm:g} mm past {where})"


@dataclass(frozen=True)
class StudySpec:
    """A checked study spec (paths resolved against the spec's folder)."""

    name: str
    description: str
    world: str
    controller: str
    noise: str
    sensor_path: str | None
    tolerances_path: str | None
    seed: int
    trials: int
    window_mm: float
    max_time_s: float
    max_seam_mm: float | None  # a partial lap: each run ends once O has followed this much seam
    vary: str
    operators: tuple  # draws (int), starts ((offset_mm, yaw_deg)) or robot paths (str)
    operator_names: tuple[str, ...]
    stations: tuple[Station, ...]
    text: str
    base_dir: Path

    def run_seed(self, operator: int, trial: int) -> int:
        """The seed of operator ``operator``'s trial ``trial``: its own image noise and wheel slip."""
        return self.seed + operator * self.trials + trial


def _start_s(world) -> tuple[int, float]:
    """(seam index, arc length) of the seam point nearest the world's start (the first seam's start without one)."""
    import numpy as np

    if world.start is None:
        return 0, 0.0
    f = world.seam_field(np.array([world.start.x], np.float32), np.array([world.start.y], np.float32))
    return max(int(f.seam[0]), 0), float(f.s[0])


def corners_ahead(world) -> tuple[int, float, list[float]]:
    """(seam, start arc length, arc lengths of the corners in the order a run from the start meets
    them — unwrapped past the start on a closed seam, so increasing)."""
    k, s0 = _start_s(world)
    seam = world.seams[k]
    cs = [c[0] for c in seam.corners]
    if seam.closed:
        ahead = sorted((c if c > s0 else c + seam.length) for c in cs)
    else:
        ahead = [c for c in cs if c > s0]
    return k, s0, ahead


def _place(stations: list[_Station], world, label: str, max_seam_mm: float | None = None) -> tuple[Station, ...]:
    """Each station's arc length on the world's seam; StudySpecError for one off the seam, at a
    corner, or (``max_seam_mm``: a partial lap) beyond the lap's end."""
    k, s0, ahead = corners_ahead(world)
    seam = world.seams[k]
    length = seam.length
    bounds = [s0, *ahead] + ([s0 + length] if seam.closed else [length])
    all_corners = [c[0] for c in seam.corners]
    out = []
    for st in stations:
        key = f"{label}: station.{st.name}"
        if st.s_mm is not None:
            if st.s_mm >= length and not (st.s_mm == length and not seam.closed):
                raise StudySpecError(f"{key}.s_mm: {st.s_mm:g} mm is off the seam (its length is {length:.1f} mm)")
            true_s = st.s_mm
        else:
            assert st.corner is not None and st.after_mm is not None
            if st.corner > len(ahead):
                raise StudySpecError(f"{key}.corner: a run meets {len(ahead)} corners, not {st.corner}")
            lo, hi = bounds[st.corner], bounds[st.corner + 1]
            if st.after_mm >= hi - lo:
                raise StudySpecError(
                    f"{key}.after_mm: {st.after_mm:g} mm is past the end of its leg "
                    f"({hi - lo:.1f} mm long): off the seam or on the next leg"
                )
            true_s = (lo + st.after_mm) % length if seam.closed else lo + st.after_mm
        near = min(
            (min(abs(true_s - c), length - abs(true_s - c)) if seam.closed else abs(true_s - c) for c in all_corners),
            default=math.inf,
        )
        if near < MIN_CORNER_CLEARANCE_MM:
            raise StudySpecError(
                f"{key}: {near:.0f} mm from a corner; keep stations at least "
                f"{MIN_CORNER_CLEARANCE_MM:g} mm from corners (a stripe there crosses both legs)"
            )
        if max_seam_mm is not None:
            along = (true_s - s0) % length if seam.closed else true_s - s0
            if along > max_seam_mm:
                raise StudySpecError(
                    f"{key}: {along:.0f} mm along the seam from the start, beyond the partial lap's "
                    f"max_seam_mm = {max_seam_mm:g}"
                )
        out.append(Station(st.name, st.corner, st.after_mm, st.s_mm, true_s))
    return tuple(out)


def _one_line(exc: ValidationError, data: dict) -> str:
    from seamtrack.campaign.spec import _one_line as campaign_one_line

    err = min(exc.errors(), key=lambda e: e["type"] != "extra_forbidden")
    if tuple(err["loc"]) == ("station",) and err["type"] in ("missing", "too_short"):
        return "station: a study needs at least 2 stations (its parts): give [[station]] tables"
    return campaign_one_line(exc, data, named="station")


def parse_study_spec(text: str, *, label: str = "study", base_dir: Path = Path(".")) -> StudySpec:
    """A study spec from its TOML text; StudySpecError (one line naming the key) on any problem."""
    from seamtrack.configfile import ConfigError
    from seamtrack.records.tolerances import load_tolerances
    from seamtrack.robot.config import load_robot_config
    from seamtrack.sensor.config import load_sensor_config
    from seamtrack.sim.world_file import builtin_worlds, load_world

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudySpecError(f"{label}: not valid TOML ({exc})") from None
    try:
        m = _Spec.model_validate(data)
    except ValidationError as exc:
        raise StudySpecError(f"{label}: {_one_line(exc, data)}") from None
    names = [s.name for s in m.station]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise StudySpecError(f"{label}: station.{n}: a second station of that name")

    def path(p: str) -> str:
        return str((base_dir / p).resolve())

    world_ref = m.world if m.world in builtin_worlds() else path(m.world)
    sensor = None if m.sensor == "default" else path(m.sensor)
    tol = None if m.tolerances == "default" else path(m.tolerances)
    try:
        world = load_world(world_ref)
    except ConfigError as exc:
        raise StudySpecError(f"{label}: world: {exc}") from None
    if not world.seams:
        raise StudySpecError(f"{label}: world: {m.world!r} has no seam to put stations on")
    for key, fn, p in (("sensor", load_sensor_config, sensor), ("tolerances", load_tolerances, tol)):
        try:
            fn(p)
        except ConfigError as exc:
            raise StudySpecError(f"{label}: {key}: {exc}") from None
    ops = m.operators
    if ops.vary == "calibration":
        assert ops.draws is not None
        operators: tuple = tuple(ops.draws)
        op_names = tuple(f"calibration {d}" for d in ops.draws)
    elif ops.vary == "start":
        assert ops.starts is not None
        operators = tuple(ops.starts)
        op_names = tuple(f"start {o:g} mm, {y:g}°" for o, y in ops.starts)
        for o, y in ops.starts:
            if not (math.isfinite(o) and math.isfinite(y) and abs(o) <= 70 and abs(y) <= 60):
                raise StudySpecError(
                    f"{label}: operators.starts: [{o:g}, {y:g}] is outside ±70 mm, ±60° "
                    "(the stripes' reach and the trackers' start envelope)"
                )
    else:
        assert ops.robots is not None
        operators = tuple(path(r) for r in ops.robots)
        op_names = tuple(Path(r).stem for r in ops.robots)
        for r in operators:
            try:
                load_robot_config(r)
            except ConfigError as exc:
                raise StudySpecError(f"{label}: operators.robots: {exc}") from None
    stations = _place(list(m.station), world, label, m.max_seam_mm)
    return StudySpec(
        m.name,
        m.description,
        world_ref,
        m.controller,
        m.noise,
        sensor,
        tol,
        m.seed,
        m.trials,
        m.window_mm,
        m.max_time_s,
        m.max_seam_mm,
        ops.vary,
        operators,
        op_names,
        stations,
        text,
        base_dir,
    )


def load_study_spec(path: str | Path) -> StudySpec:
    """Read and check a study spec file."""
    from seamtrack.configfile import ConfigError, read_text

    p = Path(path)
    try:
        text = read_text(p)
    except ConfigError as exc:
        raise StudySpecError(str(exc)) from None
    return parse_study_spec(text, label=p.name, base_dir=p.resolve().parent)
