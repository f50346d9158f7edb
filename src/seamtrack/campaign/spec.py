"""A campaign's spec: its TOML file, checked whole, and the runs it stands for.

The format is documented in docs/campaigns.md. Every dimension is a list
(``[1, 2]``), a range (``{from = -60, to = 60, step = 15}``, both ends
included) or — only with ``draws = N`` — a seeded random draw
(``{uniform = [-60, 60]}``). The runs are the product of the dimensions, or
``N`` draws from them (``draw_seed`` fixes the draws; draw ``i`` takes the
``i``-th seed, cycling through ``seeds``).

Each run is a flat mapping of its parameters (only those the spec sets; the
rest take the run's defaults) and is known by the hash of that mapping,
:func:`run_key`: the same parameters and seed are the same run, wherever and
whenever it is run.

A campaign may instead be the union of ``[[part]]`` products: each part
names itself and overrides any of the campaign's dimensions (and, if it
gives one, its ``success`` criteria); a run in two parts is run once.

The schema is pydantic's (unknown keys forbidden, types checked); any
problem is a :class:`SpecError` with one line naming the key.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError, field_validator

__all__ = [
    "DIMENSIONS",
    "CampaignSpec",
    "Part",
    "SpecError",
    "SuccessCriteria",
    "Uniform",
    "load_spec",
    "parse_spec",
    "run_key",
]

MAX_RUNS = 1_000_000  # a product beyond this is a typo, not a campaign


class SpecError(ValueError):
    """A campaign spec that cannot be run; the message names the key."""


@dataclass(frozen=True)
class Uniform:
    """A seeded random draw, uniform in [low, high] (only in a campaign of ``draws``)."""

    low: float
    high: float


# spec key -> (run parameter, kind); the order is the order of a run's parameters
DIMENSIONS: dict[str, tuple[str, str]] = {
    "worlds": ("world", "str"),
    "controllers": ("controller", "str"),
    "noise": ("noise", "str"),
    "seeds": ("seed", "int"),
    "start_offsets_mm": ("start_offset_mm", "float"),
    "start_yaws_deg": ("start_yaw_deg", "float"),
    "speeds_mm_s": ("max_speed_mm_s", "float"),
    "accels_mm_s2": ("max_accel_mm_s2", "float"),
    "yaw_accels_deg_s2": ("max_yaw_accel_deg_s2", "float"),
    "frame_rates_hz": ("frame_rate_hz", "float"),
    "latencies_ms": ("latency_ms", "float"),
    "frame_timing": ("frame_timing", "bool"),
    "clock_skews_ms": ("clock_skew_ms", "float"),
    "blur_limits_px": ("blur_limit_px", "float"),
    "edge_breaks": ("edge_break", "str"),
    "sensors": ("sensor", "str"),
    "ambient": ("ambient", "bool"),
}


def _values(v: Any, kind: str) -> tuple:
    """A dimension as written -> its values (a tuple, possibly holding one Uniform)."""
    if isinstance(v, dict):
        keys = set(v)
        if keys == {"uniform"}:
            if kind not in ("float",):
                raise ValueError("a uniform draw needs a numeric dimension")
            lo_hi = v["uniform"]
            if (
                not isinstance(lo_hi, list)
                or len(lo_hi) != 2
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in lo_hi)
            ):
                raise ValueError("uniform: expected [low, high]")
            lo, hi = float(lo_hi[0]), float(lo_hi[1])
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ValueError(f"uniform: need finite low <= high, got [{lo:g}, {hi:g}]")
            return (Uniform(lo, hi),)
        if not keys <= {"from", "to", "step"} or not {"from", "to"} <= keys:
            unknown = sorted(keys - {"from", "to", "step"})
            raise ValueError(
                f"unknown key {unknown[0]!r} in a range"
                if unknown
                else "a range needs from and to (and optionally step)"
            )
        if kind not in ("int", "float"):
            raise ValueError("a range needs a numeric dimension")
        given = [v.get("from"), v.get("to"), v.get("step", 1)]
        if not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in given):
            raise ValueError("a range's from, to and step must be numbers")
        nums = cast(list[float], given)  # numbers, checked above
        a, b, step = nums
        if kind == "int" and not all(float(x).is_integer() for x in nums):
            raise ValueError("a range of integers needs integer from, to and step")
        if step == 0:
            raise ValueError("a range's step must not be 0")
        n = math.floor((b - a) / step + 1e-9) + 1
        if n < 1:
            raise ValueError(f"the range from {a:g} to {b:g} step {step:g} has no values")
        if n > MAX_RUNS:
            raise ValueError(f"the range from {a:g} to {b:g} step {step:g} has {n} values")
        vals = [a + i * step for i in range(n)]
        return tuple(round(x) for x in vals) if kind == "int" else tuple(round(float(x), 9) for x in vals)
    items = v if isinstance(v, list) else [v]
    if not items:
        raise ValueError("empty: give at least one value")
    out: list[str | bool | int | float] = []
    for x in items:
        if kind == "str" and isinstance(x, str) and x or kind == "bool" and isinstance(x, bool):
            out.append(x)
        elif kind == "int" and isinstance(x, int) and not isinstance(x, bool):
            out.append(int(x))
        elif kind == "float" and isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x):
            out.append(float(x))
        else:
            want = {
                "str": "a non-empty string",
                "bool": "true or false",
                "int": "an integer",
                "float": "a finite number",
            }[kind]
            raise ValueError(f"expected {want} (or a list of them), got {x!r}")
    if len(set(out)) != len(out):
        raise ValueError(f"a value appears twice in {out!r}")
    return tuple(out)


def _dim(kind: str):
    def check(cls, v):
        return _values(v, kind)

    return check


class _Dims(BaseModel):
    """The dimensions, each optional (a part takes the campaign's where it says nothing)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    worlds: tuple | None = None
    controllers: tuple | None = None
    noise: tuple | None = None
    seeds: tuple | None = None
    start_offsets_mm: tuple | None = None
    start_yaws_deg: tuple | None = None
    speeds_mm_s: tuple | None = None
    accels_mm_s2: tuple | None = None
    yaw_accels_deg_s2: tuple | None = None
    frame_rates_hz: tuple | None = None
    latencies_ms: tuple | None = None
    frame_timing: tuple | None = None
    clock_skews_ms: tuple | None = None
    blur_limits_px: tuple | None = None
    edge_breaks: tuple | None = None
    sensors: tuple | None = None
    ambient: tuple | None = None

    _worlds = field_validator("worlds", mode="before")(_dim("str"))
    _controllers = field_validator("controllers", mode="before")(_dim("str"))
    _noise = field_validator("noise", mode="before")(_dim("str"))
    _seeds = field_validator("seeds", mode="before")(_dim("int"))
    _offsets = field_validator("start_offsets_mm", mode="before")(_dim("float"))
    _yaws = field_validator("start_yaws_deg", mode="before")(_dim("float"))
    _speeds = field_validator("speeds_mm_s", mode="before")(_dim("float"))
    _accels = field_validator("accels_mm_s2", mode="before")(_dim("float"))
    _yaw_accels = field_validator("yaw_accels_deg_s2", mode="before")(_dim("float"))
    _rates = field_validator("frame_rates_hz", mode="before")(_dim("float"))
    _latencies = field_validator("latencies_ms", mode="before")(_dim("float"))
    _timing = field_validator("frame_timing", mode="before")(_dim("bool"))
    _skews = field_validator("clock_skews_ms", mode="before")(_dim("float"))
    _blurs = field_validator("blur_limits_px", mode="before")(_dim("float"))
    _edges = field_validator("edge_breaks", mode="before")(_dim("str"))
    _sensors = field_validator("sensors", mode="before")(_dim("str"))
    _ambient = field_validator("ambient", mode="before")(_dim("bool"))


class _Campaign(_Dims):
    name: str = "campaign"
    description: str = ""
    worlds: tuple
    controllers: tuple
    noise: tuple = ("realistic",)
    seeds: tuple = (1,)
    max_time_s: float | dict | None = None
    max_images: int | None = None
    max_seam_mm: float | None = None
    draws: int | None = None
    draw_seed: int = 1

    @field_validator("max_time_s", "max_seam_mm", mode="before")
    @classmethod
    def _positive(cls, v):
        def check(x):
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not (math.isfinite(x) and x > 0):
                raise ValueError(f"must be a positive number, got {x!r}")
            return float(x)

        if isinstance(v, dict):  # max_time_s = {continuous = 10, stepwise = 30}: one per controller
            return {str(k): check(x) for k, x in v.items()}
        return None if v is None else check(v)

    @field_validator("max_images", "draws")
    @classmethod
    def _positive_count(cls, v):
        if v is not None and v < 1:
            raise ValueError(f"must be at least 1, got {v!r}")
        return v


class SuccessCriteria(BaseModel):
    """When a run counts as a success (the report's figure; the manifest keeps every run's figures).

    A run succeeds when it ended as it should (``finished``; ``limit`` too
    when the campaign sets a partial lap — with ``max_seam_mm``, only once
    that length of seam is done, not when the time ran out first) and, for
    each bound given here, is within it: the straight-run figures
    (``position_error_max_mm``, ``angle_error_max_deg``: over the straight-run
    images past the approach, as evaluate.following judges it; a run without
    any fails them), the coverage, every corner passed, and where the run
    left the robot (``final_*``: the last image's true error at the image
    centre and heading error), and ``acquire_within_mm``: O came onto the seam
    (within 5 mm, heading within 5°: the rule that ends the approach) before
    it had advanced this far along it — the start envelope's test.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    position_error_max_mm: float | None = None
    angle_error_max_deg: float | None = None
    coverage_min: float | None = None
    all_corners: bool = False
    final_position_error_max_mm: float | None = None
    final_angle_error_max_deg: float | None = None
    acquire_within_mm: float | None = None

    @field_validator(
        "position_error_max_mm",
        "angle_error_max_deg",
        "coverage_min",
        "final_position_error_max_mm",
        "final_angle_error_max_deg",
        "acquire_within_mm",
    )
    @classmethod
    def _positive(cls, v):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise ValueError(f"must be a positive number, got {v!r}")
        return v


class _Part(_Dims):
    name: str
    description: str = ""
    success: SuccessCriteria | None = None


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    campaign: _Campaign
    success: SuccessCriteria = SuccessCriteria()
    part: tuple[_Part, ...] = ()


@dataclass(frozen=True)
class Part:
    """One part of a campaign: its own product of dimensions (the campaign's, but for what it sets),
    and its own success criteria (the campaign's unless it gives them)."""

    name: str
    description: str
    dimensions: dict
    success: SuccessCriteria


def _key_path(loc: tuple) -> str:
    return ".".join(str(p) for p in loc if not (isinstance(p, str) and ("[" in p or p.startswith("function"))))


def _one_line(exc: ValidationError, data: dict, named: str = "part") -> str:
    """pydantic's first error as ``key: what`` (an entry of the array of tables ``named`` by its name)."""
    # a misspelt key is both unknown and missing: the unknown one is the news
    err = min(exc.errors(), key=lambda e: e["type"] != "extra_forbidden")
    loc = list(err["loc"])
    if len(loc) > 1 and loc[0] == named and isinstance(loc[1], int):  # an entry by its name, not its index
        found = data.get(named)
        parts: list = found if isinstance(found, list) else []
        name = parts[loc[1]].get("name") if loc[1] < len(parts) and isinstance(parts[loc[1]], dict) else None
        loc[1] = name if isinstance(name, str) else loc[1] + 1
    key = _key_path(tuple(loc))
    if err["type"] == "extra_forbidden":
        return f"{key}: unknown key"
    if err["type"] == "missing":
        return f"{key}: missing (required)"
    msg = str(err["msg"]).removeprefix("Value error, ")
    return f"{key}: {msg}"


@dataclass(frozen=True)
class CampaignSpec:
    """A checked campaign: its dimensions, its runs' limits and its success criteria."""

    name: str
    description: str
    dimensions: dict  # run parameter -> tuple of values (or one Uniform)
    run_settings: dict  # max_time_s / max_images: the same for every run
    draws: int | None
    draw_seed: int
    success: SuccessCriteria
    base_dir: Path  # relative world and sensor files are read from here
    text: str  # the spec as written (kept with the campaign's output)
    parts: tuple = ()  # of Part; none: the campaign is its own product

    def _product(self, dims: dict) -> list[dict]:
        names = list(dims)
        return [dict(zip(names, c, strict=False)) for c in itertools.product(*(dims[n] for n in names))]

    def part_runs(self, part: Part) -> list[dict]:
        """The runs of one part, with the campaign's run settings."""
        return [self._settled(p) for p in self._product(part.dimensions)]

    def _settled(self, p: dict) -> dict:
        return {**p, **{k: (v[p["controller"]] if isinstance(v, dict) else v) for k, v in self.run_settings.items()}}

    @property
    def partial(self) -> bool:
        """Runs end early on purpose (``ended == "limit"`` is how they should end)."""
        return bool(self.run_settings)

    def runs(self) -> list[dict]:
        """Every run's parameters, in a fixed order (the product, or the draws)."""
        dims = self.dimensions
        names = list(dims)
        if self.parts:
            runs = [p for part in self.parts for p in self._product(part.dimensions)]
        elif self.draws is None:
            runs = self._product(dims)
        else:
            rng = np.random.default_rng(self.draw_seed)
            seeds = dims["seed"]
            runs = []
            for i in range(self.draws):
                p = {}
                for n in names:
                    vals = dims[n]
                    if n == "seed":
                        p[n] = seeds[i % len(seeds)]
                    elif len(vals) == 1 and isinstance(vals[0], Uniform):
                        p[n] = round(float(rng.uniform(vals[0].low, vals[0].high)), 6)
                    else:
                        p[n] = vals[int(rng.integers(len(vals)))]
                runs.append(p)
        out, seen = [], set()
        for p in runs:
            p = self._settled(p)
            k = run_key(p)
            if k not in seen:  # two draws alike are one run
                seen.add(k)
                out.append(p)
        return out


def run_key(params: dict) -> str:
    """A run's identity: the hash of its parameters (canonical JSON, keys sorted)."""
    text = json.dumps(params, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def _check_values(spec: _Campaign, base_dir: Path) -> None:
    """What the schema cannot know: the worlds, controllers, profiles, heads and rates exist."""
    from seamtrack.assembly import CONTROLLERS, NOISE_PROFILES
    from seamtrack.configfile import ConfigError
    from seamtrack.mission import MissionParams
    from seamtrack.sensor.config import load_sensor_config
    from seamtrack.sim.world_file import builtin_worlds, load_world
    from seamtrack.vision.edge_break import EdgeBreak

    for w in spec.worlds:
        if w not in builtin_worlds() and not (base_dir / w).is_file():
            raise SpecError(
                f"campaign.worlds: unknown world {w!r} (built-in: {', '.join(builtin_worlds())}; "
                "or a world file relative to the spec)"
            )
        try:
            world = load_world(w if w in builtin_worlds() else base_dir / w)
        except ConfigError as exc:
            raise SpecError(f"campaign.worlds: {exc}") from None
        if world.start is None:
            raise SpecError(f"campaign.worlds: world {w!r} has no start pose")
    for c in spec.controllers:
        if c not in CONTROLLERS:
            raise SpecError(f"campaign.controllers: unknown controller {c!r} (expected {', '.join(CONTROLLERS)})")
    for n in spec.noise:
        if n not in NOISE_PROFILES:
            raise SpecError(f"campaign.noise: unknown noise profile {n!r} (expected {', '.join(NOISE_PROFILES)})")
    for e in spec.edge_breaks or ():
        if e != "world":
            try:
                EdgeBreak.parse(e)
            except ValueError as exc:
                raise SpecError(f'campaign.edge_breaks: {exc} (or "world": as the world file declares)') from None
    for s in spec.sensors or ():
        if s != "default":
            try:
                load_sensor_config(base_dir / s)
            except ConfigError as exc:
                raise SpecError(f"campaign.sensors: {exc}") from None
    for key in ("speeds_mm_s", "accels_mm_s2", "yaw_accels_deg_s2", "frame_rates_hz", "blur_limits_px"):
        for v in getattr(spec, key) or ():
            if isinstance(v, Uniform):
                if v.low <= 0:
                    raise SpecError(f"campaign.{key}: a draw must stay above 0, got low {v.low:g}")
            elif v <= 0:
                raise SpecError(f"campaign.{key}: must be positive, got {v:g}")
    for v in spec.latencies_ms or ():
        if (v.low if isinstance(v, Uniform) else v) < 0:
            raise SpecError(f"campaign.latencies_ms: must be >= 0, got {v!r}")
    default_latency = MissionParams().latency_s * 1000.0
    for f in spec.frame_rates_hz or (None,):
        hi = f.high if isinstance(f, Uniform) else f
        for lat in spec.latencies_ms or (None,):
            lat_ms = lat.high if isinstance(lat, Uniform) else lat
            if hi is None and lat_ms is None:
                continue
            period = 1.0 / hi if hi is not None else MissionParams().frame_period_s
            try:
                MissionParams(
                    frame_period_s=period,
                    image_time_s=period,
                    latency_s=(default_latency if lat_ms is None else lat_ms) / 1000.0,
                )
            except ValueError as exc:
                key, what = ("frame_rates_hz", f"{hi:g} Hz") if lat_ms is None else ("latencies_ms", f"{lat_ms:g} ms")
                raise SpecError(f"campaign.{key}: {what}: {exc}") from None
    _check_traction(spec)
    if isinstance(spec.max_time_s, dict):
        from seamtrack.assembly import CONTROLLERS as known

        missing = [c for c in spec.controllers if c not in spec.max_time_s]
        unknown = [c for c in spec.max_time_s if c not in known]
        if missing or unknown:
            raise SpecError(
                f"campaign.max_time_s: one per controller of the campaign "
                f"({'missing ' + ', '.join(missing) if missing else 'unknown ' + ', '.join(unknown)})"
            )
    if spec.draws is None:
        for key in DIMENSIONS:
            vals = getattr(spec, key)
            if vals and any(isinstance(v, Uniform) for v in vals):
                raise SpecError(f"campaign.{key}: a random draw needs campaign.draws (how many runs to draw)")


def _check_traction(spec: _Campaign) -> None:
    """Every acceleration the spec asks of the reference robot fits its wheels' traction."""
    from dataclasses import replace

    from seamtrack.robot.config import load_robot_config, traction_problem

    if not (spec.accels_mm_s2 or spec.yaw_accels_deg_s2):
        return
    robot = load_robot_config()
    if robot.traction is None:
        return

    def top(v) -> float:
        return v.high if isinstance(v, Uniform) else float(v)

    accels = [top(v) for v in spec.accels_mm_s2 or (robot.limits.max_accel_mm_s2,)]
    yaws = [math.radians(top(v)) for v in spec.yaw_accels_deg_s2 or (math.degrees(robot.limits.max_yaw_accel),)]
    for a in accels:
        for w in yaws:
            why = traction_problem(replace(robot.limits, max_accel_mm_s2=a, max_yaw_accel=w), robot.traction)
            if why:
                key = "accels_mm_s2" if spec.accels_mm_s2 else "yaw_accels_deg_s2"
                raise SpecError(f"campaign.{key}: {why}")


def parse_spec(text: str, *, label: str = "spec", base_dir: Path = Path(".")) -> CampaignSpec:
    """A campaign spec from its TOML text; SpecError (one line naming the key) on any problem."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{label}: not valid TOML ({exc})") from None
    try:
        model = _Spec.model_validate(data)
    except ValidationError as exc:
        raise SpecError(f"{label}: {_one_line(exc, data)}") from None
    c = model.campaign

    def dims_of(m) -> dict:
        return {param: getattr(m, key) for key, (param, _) in DIMENSIONS.items() if getattr(m, key) is not None}

    parts = []
    names = [p.name for p in model.part]
    for i, p in enumerate(model.part):
        if names.index(p.name) != i:
            raise SpecError(f"{label}: part.{p.name}: a second part of that name")
        merged = c.model_copy(update={k: v for k, v in p if k in DIMENSIONS and v is not None})
        try:
            _check_values(merged, base_dir)
        except SpecError as exc:
            raise SpecError(f"{label}: part.{p.name}: {str(exc).removeprefix('campaign.')}") from None
        parts.append(Part(p.name, p.description, dims_of(merged), p.success or model.success))
    try:
        _check_values(c, base_dir)
    except SpecError as exc:
        raise SpecError(f"{label}: {exc}") from None
    if parts and c.draws is not None:
        raise SpecError(f"{label}: campaign.draws: a campaign of parts is their products, not draws")
    dims = dims_of(c)
    if parts:  # every value any part takes, in order of appearance
        dims = {}
        for part in parts:
            for k, vals in part.dimensions.items():
                dims[k] = tuple(dict.fromkeys(dims.get(k, ()) + vals))
    settings = {k: getattr(c, k) for k in ("max_time_s", "max_images", "max_seam_mm") if getattr(c, k) is not None}
    if parts:
        n = sum(math.prod(len(v) for v in part.dimensions.values()) for part in parts)
    else:
        n = math.prod(len(v) for v in dims.values()) if c.draws is None else c.draws
    if n > MAX_RUNS:
        raise SpecError(f"{label}: campaign: {n} runs is more than {MAX_RUNS} (a typo in a range?)")
    return CampaignSpec(
        c.name, c.description, dims, settings, c.draws, c.draw_seed, model.success, base_dir, text, tuple(parts)
    )


def load_spec(path: str | Path) -> CampaignSpec:
    """Read and check a campaign spec file."""
    from seamtrack.configfile import ConfigError, read_text

    p = Path(path)
    try:
        text = read_text(p)
    except ConfigError as exc:
        raise SpecError(str(exc)) from None
    return parse_spec(text, label=p.name, base_dir=p.resolve().parent)
