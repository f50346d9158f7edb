"""World files (TOML) and the built-in worlds.

The format is documented in ``docs/worlds.md`` (every setting: docs/settings.md);
the built-in worlds in ``seamtrack/data/worlds/`` are written in it. The
settings are declared once in :mod:`seamtrack.sim.world_schema`;
:class:`WorldFile` is the whole file: its tables, then the world they make,
checked as a whole by :func:`seamtrack.sim.world_checks.check_world` (called
unchanged from the model's validator). Every error is one line naming the
file and the field (``w.toml: skin.albedo: must be at most 0.95, got 1.5``).
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import numpy as np
from pydantic import PrivateAttr, field_validator, model_validator

from seamtrack.configfile import ConfigError, Settings, load_settings, one_or_many, problem, schema_problems, setting
from seamtrack.geometry import Pose2
from seamtrack.sim.world import EdgeProfile, RivetRow, Seam, Skin, Variation, World
from seamtrack.sim.world_checks import check_world
from seamtrack.sim.world_schema import RivetsTable, SeamTable, SkinTable, StartTable, VariationTable

__all__ = ["WorldFile", "builtin_worlds", "load_world", "parse_world", "ConfigError"]


def builtin_worlds() -> list[str]:
    """Names of the built-in worlds."""
    folder = resources.files("seamtrack").joinpath("data/worlds")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_world(name_or_path: str | Path) -> World:
    """A built-in world by name, or a world file by path."""
    text = str(name_or_path)
    if text in builtin_worlds():
        src = resources.files("seamtrack").joinpath(f"data/worlds/{text}.toml").read_text(encoding="utf-8")
        return load_settings(WorldFile, f"{text}.toml", text=src).world
    path = Path(text)
    if not path.exists():
        raise ConfigError(
            f"unknown world {text!r}: not a built-in world ({', '.join(builtin_worlds())}) and no such file"
        )
    return load_settings(WorldFile, path).world


def parse_world(text: str, label: str = "world.toml") -> World:
    """A World from a world file's text (``label`` names it in errors)."""
    return load_settings(WorldFile, label, text=text).world


def _skin(t: SkinTable) -> Skin:
    x0, y0, x1, y1 = t.extent_mm
    return Skin(
        kind=t.kind,
        radius_mm=t.radius_mm if t.kind == "cylinder" and t.radius_mm else math.inf,
        axis_point=(t.axis_point_mm[0], t.axis_point_mm[1]),
        axis_deg=t.axis_deg,
        extent=(x0, y0, x1, y1),
        albedo=t.albedo,
        texture=t.texture,
        texture_seed=t.texture_seed,
    )


def _variation(t: VariationTable) -> Variation:
    return Variation(t.mean, tuple((a, lam, math.radians(ph)) for a, lam, ph in t.variation))


def _seam(t: SeamTable, i: int) -> Seam:
    try:
        return Seam(
            t.name or f"seam{i + 1}",
            np.array(t.points_mm),
            closed=t.closed,
            gap=_variation(t.gap_mm),
            flush=_variation(t.flush_mm),
            edge=EdgeProfile(t.edge, t.edge_mm),
            fillets=tuple(t.fillet_mm),
        )
    except ValueError as exc:  # the path's own geometry: vertices and fillets
        raise problem(f"seam[{i}].{'fillet_mm' if 'fillet' in str(exc) else 'points_mm'}", str(exc)) from None


class WorldFile(Settings):
    """A world file: a skin with seams and rivet rows, and where a run starts. Lengths in mm in
    the world frame (x, y in the skin's plane), angles in degrees. The world as a whole must be
    one a run can use (`seamtrack.sim.world_checks`: on the skin, simple paths, limits)."""

    name: str = setting(doc="the world's name", min_length=1)
    description: str = setting("", doc="free text")
    skin: SkinTable = setting(doc="the skin surface")
    seam: list[SeamTable] = setting([], doc="the seams")
    rivets: list[RivetsTable] = setting([], doc="the rivet rows")
    start: StartTable | None = setting(None, doc="where a run starts")

    _world: World = PrivateAttr()

    _one_or_many = field_validator("seam", "rivets", mode="before")(lambda cls, v: one_or_many(v))

    @model_validator(mode="after")
    def _whole_world(self) -> WorldFile:
        names = [s.name or f"seam{i + 1}" for i, s in enumerate(self.seam)]
        for i, name in enumerate(names):
            if names.index(name) != i:
                raise problem(f"seam[{i}].name", f"seam names must be unique: {name!r} is given twice")
        seams = tuple(_seam(t, i) for i, t in enumerate(self.seam))
        rivets = tuple(
            RivetRow((r.start_mm[0], r.start_mm[1]), (r.end_mm[0], r.end_mm[1]), r.pitch_mm, r.head_diameter_mm)
            for r in self.rivets
        )
        st = self.start
        start = None if st is None else Pose2(st.x_mm, st.y_mm, math.radians(st.yaw_deg))
        world = World(
            name=self.name, skin=_skin(self.skin), seams=seams, rivets=rivets, start=start, description=self.description
        )
        schema_problems(check_world(world))  # the world as a whole (sim/world_checks.py)
        self._world = world
        return self

    @property
    def world(self) -> World:
        """The runtime world the file describes."""
        return self._world
