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
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

from seamtrack.configfile import ConfigError, load_toml

__all__ = ["Tolerances", "load_tolerances", "reading_verdict", "leg_verdicts", "run_verdict"]


@dataclass(frozen=True)
class Tolerances:
    """Gap window and flush limit (mm); legs need ``min_readings`` readings to pass."""

    gap_min_mm: float = 0.5
    gap_max_mm: float = 1.5
    flush_max_abs_mm: float = 0.3
    min_readings: int = 3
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
    def from_json(cls, text: str | None) -> "Tolerances":
        return cls(**json.loads(text)) if text else cls()

    def describe(self) -> str:
        return (f"gap {self.gap_min_mm:g}–{self.gap_max_mm:g} mm, |flush| ≤ {self.flush_max_abs_mm:g} mm "
                f"({self.name})")


def _default_text() -> str:
    return resources.files("seamtrack").joinpath("data/tolerances.toml").read_text(encoding="utf-8")


def load_tolerances(path: str | Path | None = None) -> Tolerances:
    """Tolerances from a TOML file; ``None`` gives the defaults shipped with seamtrack.

    Raises :class:`ConfigError` naming the file and field of a bad value.
    """
    doc = load_toml("tolerances.toml", text=_default_text()) if path is None else load_toml(path)
    name = doc.string("name", "custom")
    gap = doc.table("gap", required=True)
    gmin = gap.number("min_mm", min=0.0)
    gmax = gap.number("max_mm", positive=True)
    gap.finish()
    flush = doc.table("flush", required=True)
    fmax = flush.number("max_abs_mm", positive=True)
    flush.finish()
    leg = doc.table("leg")
    min_readings = leg.integer("min_readings", 3, min=1)
    leg.finish()
    doc.finish()
    if not gmin < gmax:
        raise ConfigError(f"{Path(path).name if path else 'tolerances.toml'}: gap.min_mm ({gmin:g}) must be "
                          f"below gap.max_mm ({gmax:g})")
    return Tolerances(gmin, gmax, fmax, min_readings, name)


def reading_verdict(tol: Tolerances, gap_mm: float | None, flush_mm: float | None) -> str:
    """``"out"`` if the gap or the flush is out of tolerance, ``"ok"`` if both are in,
    ``"unknown"`` if nothing out was found but the gap could not be measured."""
    g, f = tol.gap_ok(gap_mm), tol.flush_ok(flush_mm)
    if g is False or f is False:
        return "out"
    if g is None or f is None:
        return "unknown"
    return "ok"


def leg_verdicts(tol: Tolerances, readings) -> dict:
    """Per leg (seam, leg): {"verdict", "readings", "out", "unknown"}.

    ``readings`` are mappings with ``seam`` (may be None), ``leg``, ``gap_mm``
    and ``flush_mm``. A leg
    fails on any reading out of tolerance (an inspection reports every spot
    found out), passes when at least ``min_readings`` readings were judged and
    all were in, and is ``"not measured"`` otherwise.
    """
    legs: dict = {}
    for r in readings:
        d = legs.setdefault((r.get("seam"), r["leg"]), {"readings": 0, "out": 0, "unknown": 0})
        v = reading_verdict(tol, r["gap_mm"], r["flush_mm"])
        d["readings"] += 1
        d["out"] += v == "out"
        d["unknown"] += v == "unknown"
    for d in legs.values():
        judged = d["readings"] - d["unknown"]
        d["verdict"] = "fail" if d["out"] else ("pass" if judged >= tol.min_readings else "not measured")
    def order(key):
        return tuple(-1 if v is None else v for v in key)

    return dict(sorted(legs.items(), key=lambda kv: order(kv[0])))


def run_verdict(legs: dict, *, completed: bool) -> str:
    """``"fail"`` if any leg failed; ``"pass"`` if the run went once round and every
    leg passed; ``"incomplete"`` otherwise (legs not measured, or the run did not finish)."""
    if any(d["verdict"] == "fail" for d in legs.values()):
        return "fail"
    if completed and legs and all(d["verdict"] == "pass" for d in legs.values()):
        return "pass"
    return "incomplete"
