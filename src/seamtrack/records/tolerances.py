"""Tolerances of a seam inspection and the verdicts they give.

A reading (one stripe crossing one seam, that passed the vision's crossing
gate: what the gate refuses is no reading, see ``seamtrack.vision.gate``) is
judged on its gap and on its flush; a seam leg on all of its readings; a run on all of its legs. Verdicts
are computed from the stored measurements and the tolerances, never stored
apart from them, so a run can be judged again against other tolerances.

Verdicts: ``"ok"`` / ``"out"`` for a reading (``"unknown"`` for a gap whose
direction, and so whose perpendicular width, could not be measured);
``"pass"`` / ``"fail"`` / ``"not measured"`` for a leg and a run.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import model_validator

from seamtrack.configfile import Settings, default_of, load_settings, problem, setting

__all__ = ["Tolerances", "ToleranceFile", "load_tolerances", "reading_verdict", "leg_verdicts", "run_verdict"]


class GapTable(Settings):
    """`[gap]`: the window a gap reading must fall in (perpendicular to the seam)."""

    min_mm: float = setting(doc="smallest gap in tolerance", unit="mm", ge=0)
    max_mm: float = setting(doc="largest gap in tolerance (above min_mm)", unit="mm", gt=0)

    @model_validator(mode="after")
    def _window(self) -> GapTable:
        if not self.min_mm < self.max_mm:
            raise problem("min_mm", f"({self.min_mm:g}) must be below gap.max_mm ({self.max_mm:g})")
        return self


class FlushTable(Settings):
    """`[flush]`: the largest step either way."""

    max_abs_mm: float = setting(doc="largest |flush| in tolerance", unit="mm", gt=0)


class LegTable(Settings):
    """`[leg]`: when a leg counts as measured."""

    min_readings: int = setting(3, doc='a leg with fewer gap-and-flush readings is "not measured", not passed', ge=1)


class ToleranceFile(Settings):
    """A tolerances file (`--tolerances`): what a reading must show to pass. The gap window and
    the flush limit must be given (no inspection runs against tolerances nobody wrote down)."""

    name: str = setting("custom", doc="the tolerances' name (kept with every run)")
    gap: GapTable = setting(doc="the gap window")
    flush: FlushTable = setting(doc="the flush limit")
    leg: LegTable = setting(LegTable(), doc="when a leg is measured")

    def tolerances(self) -> Tolerances:
        return Tolerances(self.gap.min_mm, self.gap.max_mm, self.flush.max_abs_mm, self.leg.min_readings, self.name)


@dataclass(frozen=True)
class Tolerances:
    """Gap window and flush limit (mm); legs need ``min_readings`` readings to pass.

    The defaults are the shipped tolerances (``seamtrack/data/tolerances.toml``; a test holds the
    two equal): a file must give its gap and flush, so they have no declared default.
    """

    gap_min_mm: float = 0.5
    gap_max_mm: float = 1.5
    flush_max_abs_mm: float = 0.3
    min_readings: int = default_of(LegTable, "min_readings")
    name: str = "wing-skin default"

    def __post_init__(self) -> None:
        if not (0 <= self.gap_min_mm < self.gap_max_mm):
            raise ValueError("need 0 <= gap min < gap max")
        if not self.flush_max_abs_mm > 0:
            raise ValueError("the flush limit must be positive")
        if self.min_readings < 1:
            raise ValueError("min_readings must be at least 1")

    def gap_ok(self, gap_mm: float | None) -> bool | None:
        if gap_mm is None:
            return None
        return self.gap_min_mm <= gap_mm <= self.gap_max_mm

    def flush_ok(self, flush_mm: float | None) -> bool | None:
        if flush_mm is None:
            return None
        return abs(flush_mm) <= self.flush_max_abs_mm

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str | None) -> Tolerances:
        return cls(**json.loads(text)) if text else cls()

    def describe(self) -> str:
        return f"gap {self.gap_min_mm:g}–{self.gap_max_mm:g} mm, |flush| ≤ {self.flush_max_abs_mm:g} mm ({self.name})"


def _default_text() -> str:
    return resources.files("seamtrack").joinpath("data/tolerances.toml").read_text(encoding="utf-8")


def load_tolerances(path: str | Path | None = None) -> Tolerances:
    """Tolerances from a TOML file; ``None`` gives the defaults shipped with seamtrack.

    Raises :class:`ConfigError` naming the file and field of a bad value.
    """
    if path is None:
        return load_settings(ToleranceFile, "tolerances.toml", text=_default_text()).tolerances()
    return load_settings(ToleranceFile, path).tolerances()


def reading_verdict(tol: Tolerances, gap_mm: float | None, flush_mm: float | None) -> str:
    """``"out"`` if the gap or the flush is out of tolerance, ``"ok"`` if both are in,
    ``"unknown"`` if nothing out was found but the gap could not be measured."""
    g, f = tol.gap_ok(gap_mm), tol.flush_ok(flush_mm)
    if g is False or f is False:
        return "out"
    if g is None or f is None:
        return "unknown"
    return "ok"


def leg_verdicts(
    tol: Tolerances, readings: Iterable[Mapping[str, Any]]
) -> dict[tuple[int | None, int], dict[str, Any]]:
    """Per leg (seam, leg): {"verdict", "readings", "out", "unknown"}.

    ``readings`` are mappings with ``seam`` (may be None), ``leg``, ``gap_mm``
    and ``flush_mm``. A leg
    fails on any reading out of tolerance (an inspection reports every spot
    found out), passes when at least ``min_readings`` readings were judged and
    all were in, and is ``"not measured"`` otherwise.
    """
    legs: dict[tuple[int | None, int], dict[str, Any]] = {}
    for r in readings:
        d = legs.setdefault((r.get("seam"), r["leg"]), {"readings": 0, "out": 0, "unknown": 0})
        v = reading_verdict(tol, r["gap_mm"], r["flush_mm"])
        d["readings"] += 1
        d["out"] += v == "out"
        d["unknown"] += v == "unknown"
    for d in legs.values():
        judged = d["readings"] - d["unknown"]
        d["verdict"] = "fail" if d["out"] else ("pass" if judged >= tol.min_readings else "not measured")

    def order(key: tuple[int | None, int]) -> tuple[int, int]:
        return (-1 if key[0] is None else key[0], key[1])

    return dict(sorted(legs.items(), key=lambda kv: order(kv[0])))


def run_verdict(legs: Mapping[Any, Mapping[str, Any]], *, completed: bool) -> str:
    """``"fail"`` if any leg failed; ``"pass"`` if the run went once round and every
    leg passed; ``"incomplete"`` otherwise (legs not measured, or the run did not finish)."""
    if any(d["verdict"] == "fail" for d in legs.values()):
        return "fail"
    if completed and legs and all(d["verdict"] == "pass" for d in legs.values()):
        return "pass"
    return "incomplete"
