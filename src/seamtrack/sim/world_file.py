"""World files (TOML) and the built-in worlds.

The format is documented in ``docs/worlds.md``; the built-in worlds in
``seamtrack/data/worlds/`` are written in it. Every error names the file and
the field.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import numpy as np

from seamtrack.configfile import ConfigError, Section, load_toml, raise_problems
from seamtrack.geometry import Pose2
from seamtrack.sim.world import EdgeProfile, RivetRow, Seam, Skin, Variation, World
from seamtrack.sim.world_checks import MAX_VERTICES, MIN_WAVELENGTH_MM, check_world

__all__ = ["builtin_worlds", "load_world", "parse_world", "ConfigError"]


def builtin_worlds() -> list[str]:
    """Names of the built-in worlds."""
    folder = resources.files("seamtrack").joinpath("data/worlds")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_world(name_or_path: str | Path) -> World:
    """A built-in world by name, or a world file by path."""
    text = str(name_or_path)
    if text in builtin_worlds():
        src = resources.files("seamtrack").joinpath(f"data/worlds/{text}.toml").read_text(encoding="utf-8")
        return parse_world(load_toml(f"{text}.toml", text=src))
    path = Path(text)
    if not path.exists():
        raise ConfigError(f"unknown world {text!r}: not a built-in world ({', '.join(builtin_worlds())}) "
                          "and no such file")
    return parse_world(load_toml(path))


def _variation(sec: Section, key: str, default_mean: float) -> Variation:
    if not sec.has(key):
        return Variation(default_mean)
    v = sec.table(key)
    mean = v.number("mean")
    terms = []
    raw = v._get("variation", [], False)
    if not isinstance(raw, list):
        raise v.error("variation", "expected a list of [amplitude_mm, wavelength_mm, phase_deg]")
    for i, t in enumerate(raw):
        if (not isinstance(t, list) or len(t) != 3
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in t)):
            raise v.error(f"variation[{i}]", "expected [amplitude_mm, wavelength_mm, phase_deg]")
        if not all(math.isfinite(x) for x in t):
            raise v.error(f"variation[{i}]", f"expected finite numbers, got {t!r}")
        if not t[1] >= MIN_WAVELENGTH_MM:
            raise v.error(f"variation[{i}]", f"wavelength_mm must be at least {MIN_WAVELENGTH_MM:g} mm "
                                             f"(gap and flush vary slowly along a seam), got {t[1]!r}")
        terms.append((float(t[0]), float(t[1]), math.radians(float(t[2]))))
    v.finish()
    return Variation(mean, tuple(terms))


def parse_world(doc: Section) -> World:
    """Build a World from a parsed world file."""
    name = doc.string("name")
    description = doc.string("description", "")
    sk = doc.table("skin", required=True)
    kind = sk.string("kind", "flat", choices=("flat", "cylinder"))
    extent = sk.numbers("extent_mm", length=4)
    try:
        skin = Skin(
            kind=kind,
            radius_mm=sk.number("radius_mm", positive=True) if kind == "cylinder" else math.inf,
            axis_point=tuple(sk.numbers("axis_point_mm", [0.0, 0.0], length=2)),
            axis_deg=sk.number("axis_deg", 0.0),
            extent=tuple(extent),
            albedo=sk.number("albedo", 0.55),
            texture=sk.number("texture", 0.04, min=0.0, max=0.3),
            texture_seed=sk.integer("texture_seed", 7, min=0),
        )
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise sk.error("kind", str(exc)) from None
    sk.finish()
    seams = []
    for sec in doc.tables("seam"):
        sname = sec.string("name", f"seam{len(seams) + 1}")
        points = sec.points("points_mm", min_count=2)
        if len(points) > MAX_VERTICES:
            raise sec.error("points_mm", f"at most {MAX_VERTICES} vertices, got {len(points)}")
        closed = sec.boolean("closed", False)
        raw_fillet = sec._get("fillet_mm", 0.0, False)
        if isinstance(raw_fillet, list):
            fillets = tuple(sec.numbers("fillet_mm"))
        else:
            fillets = (sec.number("fillet_mm", 0.0, min=0.0),)
        edge = EdgeProfile(sec.string("edge", "round", choices=("round", "chamfer", "sharp")),
                           sec.number("edge_mm", 0.1, min=0.0, max=2.0))
        gap = _variation(sec, "gap_mm", 1.0)
        flush = _variation(sec, "flush_mm", 0.0)
        try:
            seams.append(Seam(sname, np.array(points), closed=closed, gap=gap, flush=flush, edge=edge,
                              fillets=fillets))
        except ValueError as exc:
            raise sec.error("points_mm", str(exc)) from None
        sec.finish()
    rivets = []
    for sec in doc.tables("rivets"):
        try:
            rivets.append(RivetRow(tuple(sec.numbers("start_mm", length=2)), tuple(sec.numbers("end_mm", length=2)),
                                   sec.number("pitch_mm", 25.0, positive=True),
                                   sec.number("head_diameter_mm", 5.0, positive=True)))
        except ValueError as exc:
            if isinstance(exc, ConfigError):
                raise
            raise sec.error("pitch_mm", str(exc)) from None
        sec.finish()
    start = None
    if doc.has("start"):
        st = doc.table("start")
        start = Pose2(st.number("x_mm"), st.number("y_mm"), math.radians(st.number("yaw_deg", 0.0)))
        st.finish()
    doc.finish()
    try:
        world = World(name=name, skin=skin, seams=tuple(seams), rivets=tuple(rivets), start=start,
                      description=description)
    except ValueError as exc:
        raise ConfigError(f"{doc._label}: {exc}") from None
    raise_problems(doc._label, check_world(world))
    return world
