"""Reading TOML configuration with errors that name the file and the field.

A bad file must give the user one clear line (``sensor.toml: camera.fx:
must be greater than 0, got -3``), never a traceback.

The settings files (sensor head, world, robot, tolerances) are declared as
pydantic models built on :class:`Settings`: each setting once, with its type,
default, bounds, unit and description (:func:`setting`). The loader
(:func:`load_settings`), the runtime types' defaults (:func:`default_of`),
the reference page (:func:`settings_reference`, docs/settings.md) and the
error messages (:func:`one_line`) all come from that declaration. Errors name
the field by its TOML path (``seam[0].gap_mm.variation[1]``); unknown keys
are refused; numbers are never coerced from strings or booleans and must be
finite.

:class:`Section` is the older hand-written reader, still used by the
calibration's own files (board and data-set manifests): it wraps one table of
a parsed file and hands out typed values, remembering which keys were read so
that a misspelt key is reported too.
"""

from __future__ import annotations

import datetime as _dt
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar, get_args, get_origin

import annotated_types
from pydantic import BaseModel, ConfigDict, Field, ValidationError
from pydantic_core import PydanticCustomError, PydanticUndefined

__all__ = [
    "ConfigError",
    "Problem",
    "Section",
    "Settings",
    "default_of",
    "load_settings",
    "load_toml",
    "one_line",
    "one_or_many",
    "parse_settings",
    "problem",
    "raise_problems",
    "read_text",
    "schema_problems",
    "setting",
    "settings_reference",
]


class ConfigError(ValueError):
    """A configuration or world file that cannot be used; the message says why."""


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a loaded object, by the file's own field name
    (``seam[0].points_mm``, ``camera.cx``) and what is wrong with it.

    The whole-object checks (``check_head``, ``check_world``) return these, so
    that a loader, a schema or a CLI can report them as it likes.
    """

    field: str
    message: str

    def __str__(self) -> str:
        return f"{self.field}: {self.message}"


def _more(n: int) -> str:
    return f" (and {n} more problem{'s' if n > 1 else ''})" if n else ""


def raise_problems(label: str, problems) -> None:
    """Raise a :class:`ConfigError` for the first problem (``label: field: message``),
    saying how many more there are; do nothing when there are none."""
    problems = list(problems)
    if problems:
        raise ConfigError(f"{label}: {problems[0]}{_more(len(problems) - 1)}")


def schema_problems(problems) -> None:
    """In a schema's model validator: raise the first of a whole-object check's problems
    (``check_head``, ``check_world``) as a validation error at the field it names, saying how
    many more there are; do nothing when there are none."""
    problems = list(problems)
    if problems:
        raise problem(problems[0].field, f"{problems[0].message}{_more(len(problems) - 1)}")


# --- settings declared once (pydantic) -----------------------------------------------------------


class Settings(BaseModel):
    """A table of a settings file: unknown keys refused, no coercion (a string is no number, a
    boolean no number), numbers finite, values frozen once read."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


def setting(default: Any = ..., *, doc: str, unit: str = "", **bounds: Any) -> Any:
    """One setting's declaration: its default (``...``: required), what it is (``doc``), its unit
    and its bounds (pydantic's ``gt``, ``ge``, ``lt``, ``le``, ``min_length``, ``max_length``)."""
    return Field(default, description=doc, json_schema_extra={"unit": unit}, **bounds)


def default_of(model: type[BaseModel], name: str) -> Any:
    """The declared default of a setting (what a runtime type's own default is taken from)."""
    value = model.model_fields[name].default
    if value is PydanticUndefined:
        raise KeyError(f"{model.__name__}.{name} has no default (it is required)")
    return value


def one_or_many(value: Any) -> Any:
    """For a ``mode="before"`` validator: an array of tables may be written as a single table
    (``[laser]`` for ``[[laser]]``); read it as a list of one."""
    return [value] if isinstance(value, dict) else value


def problem(field: str, message: str) -> PydanticCustomError:
    """A validation error raised by a schema's own check, naming the field (relative to the
    table that raises it) that is wrong."""
    return PydanticCustomError("problem", "{message}", {"field": field, "message": message})


_TypeModel = TypeVar("_TypeModel", bound=BaseModel)


def parse_settings(model: type[_TypeModel], data: Any, label: str) -> _TypeModel:
    """Validate parsed TOML against a settings model; ConfigError (one line, ``label: field:
    what is wrong``) on any problem."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(f"{label}: {one_line(exc)}") from None


def load_settings(model: type[_TypeModel], path: str | Path, *, text: str | None = None) -> _TypeModel:
    """Read a settings file (or ``text``, named ``path`` in errors) into its model."""
    data, label = _parse_toml(path, text)
    return parse_settings(model, data, label)


def _parse_toml(path: str | Path, text: str | None) -> tuple[dict[str, Any], str]:
    """A TOML file's (or ``text``'s) tables and the file's name for errors."""
    label = Path(path).name
    if text is None:
        text = read_text(path)
    try:
        return tomllib.loads(text), label
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{label}: not valid TOML ({exc})") from None


def _path(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def _got(value: Any) -> str:
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    return repr(value)


def _bound(x: Any) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def _message(err: Any) -> str:
    kind, ctx, value = err["type"], err.get("ctx") or {}, err.get("input")
    got = f", got {_got(value)}"
    simple = {
        "float_type": "expected a number",
        "finite_number": "expected a finite number",
        "int_type": "expected a whole number",
        "int_from_float": "expected a whole number",
        "string_type": "expected a string",
        "bool_type": "expected true or false",
        "list_type": "expected a list",
        "model_type": "expected a table",
        "dict_type": "expected a table",
    }
    if kind in simple:
        return simple[kind] + got
    if kind == "extra_forbidden":
        return "unknown field"
    if kind == "missing":
        return "missing (required)"
    if kind == "greater_than" and ctx["gt"] == 0:
        return f"expected a positive number{got}"
    if kind == "greater_than":
        return f"must be greater than {_bound(ctx['gt'])}{got}"
    if kind == "greater_than_equal":
        return f"must be at least {_bound(ctx['ge'])}{got}"
    if kind == "less_than":
        return f"must be below {_bound(ctx['lt'])}{got}"
    if kind == "less_than_equal":
        return f"must be at most {_bound(ctx['le'])}{got}"
    if kind == "literal_error":
        return f"expected one of {ctx['expected'].replace(chr(39), '')}{got}"
    if kind in ("too_short", "too_long"):
        n = ctx.get("min_length") if kind == "too_short" else ctx.get("max_length")
        word = "at least" if kind == "too_short" else "at most"
        return f"expected {word} {n} values, got {ctx.get('actual_length')}"
    if kind == "problem":
        return str(ctx["message"])
    return str(err["msg"]).removeprefix("Value error, ")


def one_line(exc: ValidationError) -> str:
    """The first problem of a validation error as ``field: what is wrong`` (the field by its TOML
    path), saying how many more there are. A misspelt key is both unknown and missing: the unknown
    one is reported."""
    errors = exc.errors()
    err = min(errors, key=lambda e: e["type"] != "extra_forbidden")
    path = _path(tuple(err["loc"]))
    field = (err.get("ctx") or {}).get("field") if err["type"] == "problem" else None
    if field:  # a schema's own check names its field relative to the table that raised it
        path = f"{path}.{field}" if path and not field.startswith("[") else f"{path}{field}"
    return f"{path + ': ' if path else ''}{_message(err)}{_more(len(errors) - 1)}"


# --- the reference page ----------------------------------------------------------------------------


def _type_name(annotation: Any) -> str:
    origin = get_origin(annotation)
    if origin is Annotated:  # a list's items with their own bounds: [x, y] pairs, radii >= 0
        inner, *given = get_args(annotation)
        meta = [b for m in given for b in getattr(m, "metadata", [m])]  # Field(...) holds its bounds in .metadata
        sizes = {getattr(m, "min_length", None) for m in meta} | {getattr(m, "max_length", None) for m in meta}
        sizes.discard(None)
        if get_origin(inner) is list and len(sizes) == 1:
            return f"[{sizes.pop()} numbers]"
        bounds = _bounds_text(type("info", (), {"metadata": meta})())
        return f"{_type_name(inner)} ({bounds})" if bounds else _type_name(inner)
    if origin is Literal:
        return "one of " + ", ".join(f"`{a}`" for a in get_args(annotation))
    if origin in (list, tuple):
        (inner, *_rest) = get_args(annotation) or (Any,)
        return f"list of: {_type_name(inner)}" if get_origin(inner) is not None else f"list of {_type_name(inner)}s"
    args = [a for a in get_args(annotation) if a is not type(None)]
    if args and origin is not None:  # a union: X | None, or number | list
        return " or ".join(_type_name(a) for a in args)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return "table"
    names = {float: "number", int: "whole number", str: "string", bool: "true/false", _dt.date: "date"}
    return names.get(annotation, str(annotation))


# each bound pydantic keeps in a field's metadata: its attribute and how the page writes it
_BOUND_WORDS = (
    (annotated_types.Gt, "gt", "> {}"),
    (annotated_types.Ge, "ge", "≥ {}"),
    (annotated_types.Lt, "lt", "< {}"),
    (annotated_types.Le, "le", "≤ {}"),
    (annotated_types.MinLen, "min_length", "at least {} values"),
    (annotated_types.MaxLen, "max_length", "at most {} values"),
)


def _bounds_text(info: Any) -> str:
    words = [
        form.format(_bound(getattr(m, attr)))
        for m in info.metadata
        for kind, attr, form in _BOUND_WORDS
        if isinstance(m, kind)
    ]
    if (
        len(words) >= 2
        and words[-2].startswith("at least")
        and words[-1].startswith("at most")
        and words[-2].split()[2] == words[-1].split()[2]
    ):
        words[-2:] = [f"exactly {words[-1].split()[2]} values"]
    return ", ".join(words).replace("at least 1 values", "not empty")


def _default_text(info: Any) -> str:
    if info.is_required():
        return "required"
    value = info.get_default(call_default_factory=True)
    if value is None:
        return "none"
    if isinstance(value, BaseModel):
        given = value.model_dump(exclude_defaults=True)
        return (
            (
                "`{"
                + ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in given.items())
                + "}`"
            )
            if given
            else "its own defaults"
        )
    if isinstance(value, list) and not value:
        return "`[]`" if not _table_models(info.annotation) else "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'`"{value}"`' if value else '`""`'
    if isinstance(value, float):
        return f"`{value:g}`"
    return f"`{value}`".replace("'", '"')


def _table_models(annotation: Any) -> list[type[BaseModel]]:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for a in get_args(annotation) for m in _table_models(a)]


def settings_reference(model: type[BaseModel], *, prefix: str = "", level: int = 3) -> str:
    """A Markdown reference of a settings model: one table of its settings (key, type, default,
    bounds, unit, description), then one section per sub-table, from the declaration itself."""
    rows, subs = [], []
    for name, info in model.model_fields.items():
        tables = _table_models(info.annotation)
        if tables and info.annotation is not None and get_origin(info.annotation) is list:
            subs.append((f"{prefix}{name}", tables[0], f"[[{prefix}{name}]]", info))
            continue
        if tables:
            subs.append((f"{prefix}{name}", tables[0], f"[{prefix}{name}]", info))
            continue
        extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
        doc = (info.description or "").replace("|", "\\|").replace("\n", " ")
        rows.append(
            f"| `{name}` | {_type_name(info.annotation)} | {_default_text(info)} | "
            f"{_bounds_text(info)} | {extra.get('unit', '')} | {doc} |"
        )
    out = []
    if model.__doc__:
        out.append(" ".join(model.__doc__.split()))
        out.append("")
    if rows:
        out += ["| key | type | default | bounds | unit | description |", "|---|---|---|---|---|---|", *rows, ""]
    for path, sub, title, info in subs:
        need = "required" if info.is_required() else "optional"
        out += [f"{'#' * level} `{title}` ({need})", ""]
        out.append(settings_reference(sub, prefix=f"{path}.", level=level + 1).rstrip("\n"))
        out.append("")
    return "\n".join(out).rstrip("\n") + "\n"


def load_toml(path: str | Path, *, text: str | None = None) -> Section:
    """Parse a TOML file (or ``text``, named ``path`` in errors) into a :class:`Section`."""
    data, label = _parse_toml(path, text)
    return Section(data, label, "")


def read_text(path: str | Path) -> str:
    """A configuration file's text (UTF-8); ConfigError naming the file when it cannot be read."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: cannot be read ({exc.__class__.__name__}: {exc})") from None


class Section:
    """One table of a TOML document, with typed accessors."""

    def __init__(self, data: dict, label: str, prefix: str) -> None:
        self._data = data
        self._label = label
        self._prefix = prefix
        self._read: set[str] = set()

    def _name(self, key: str) -> str:
        return f"{self._prefix}{key}"

    def error(self, key: str, message: str) -> ConfigError:
        return ConfigError(f"{self._label}: {self._name(key)}: {message}")

    def has(self, key: str) -> bool:
        return key in self._data

    def _get(self, key: str, default: Any, required: bool) -> Any:
        self._read.add(key)
        if key not in self._data:
            if required:
                raise ConfigError(f"{self._label}: {self._name(key)}: missing")
            return default
        return self._data[key]

    def number(
        self,
        key: str,
        default: float | None = None,
        *,
        min: float | None = None,
        max: float | None = None,
        positive: bool = False,
        required: bool = False,
    ) -> float:
        value = self._get(key, default, required or default is None)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.error(key, f"expected a number, got {value!r}")
        if positive and not value > 0:
            raise self.error(key, f"expected a positive number, got {value!r}")
        if min is not None and value < min:
            raise self.error(key, f"must be at least {min}, got {value!r}")
        if max is not None and value > max:
            raise self.error(key, f"must be at most {max}, got {value!r}")
        return float(value)

    def integer(self, key: str, default: int | None = None, *, min: int | None = None, max: int | None = None) -> int:
        value = self._get(key, default, default is None)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"expected a whole number, got {value!r}")
        if min is not None and value < min:
            raise self.error(key, f"must be at least {min}, got {value!r}")
        if max is not None and value > max:
            raise self.error(key, f"must be at most {max}, got {value!r}")
        return value

    def string(self, key: str, default: str | None = None, *, choices: tuple[str, ...] | None = None) -> str:
        value = self._get(key, default, default is None)
        if not isinstance(value, str):
            raise self.error(key, f"expected a string, got {value!r}")
        if choices is not None and value not in choices:
            raise self.error(key, f"expected one of {', '.join(choices)}, got {value!r}")
        return value

    def boolean(self, key: str, default: bool | None = None) -> bool:
        value = self._get(key, default, default is None)
        if not isinstance(value, bool):
            raise self.error(key, f"expected true or false, got {value!r}")
        return value

    def numbers(self, key: str, default: list[float] | None = None, *, length: int | None = None) -> list[float]:
        value = self._get(key, default, default is None)
        if not isinstance(value, list) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value
        ):
            raise self.error(key, f"expected a list of numbers, got {value!r}")
        if length is not None and len(value) != length:
            raise self.error(key, f"expected {length} numbers, got {len(value)}")
        return [float(v) for v in value]

    def keys(self) -> list[str]:
        """The table's keys, in file order."""
        return list(self._data)

    def strings(self, key: str) -> list[str]:
        value = self._get(key, None, True)
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self.error(key, f"expected a list of strings, got {value!r}")
        return list(value)

    def matrix(self, key: str) -> list[list[float]]:
        """A list of equally long lists of finite numbers."""
        value = self._get(key, None, True)
        ok = isinstance(value, list) and all(
            isinstance(r, list)
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in r)
            for r in value
        )
        if not ok or len({len(r) for r in value}) > 1:
            raise self.error(key, "expected rows of numbers, all of one length")
        return [[float(v) for v in r] for r in value]

    def points(self, key: str, *, min_count: int = 2) -> list[tuple[float, float]]:
        value = self._get(key, None, True)
        ok = isinstance(value, list) and all(
            isinstance(p, list)
            and len(p) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in p)
            for p in value
        )
        if not ok:
            raise self.error(key, "expected a list of [x, y] pairs of numbers")
        if len(value) < min_count:
            raise self.error(key, f"expected at least {min_count} points, got {len(value)}")
        return [(float(p[0]), float(p[1])) for p in value]

    def table(self, key: str, *, required: bool = False) -> Section:
        value = self._get(key, {}, required)
        if not isinstance(value, dict):
            raise self.error(key, "expected a table")
        return Section(value, self._label, f"{self._name(key)}.")

    def tables(self, key: str, *, required: bool = False) -> list[Section]:
        value = self._get(key, [], required)
        if isinstance(value, dict):
            value = [value]
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.error(key, "expected an array of tables ([[...]])")
        return [Section(v, self._label, f"{self._name(key)}[{i}].") for i, v in enumerate(value)]

    def finish(self) -> None:
        """Raise if the table holds keys that nothing read (a misspelt field)."""
        unknown = sorted(set(self._data) - self._read)
        if unknown:
            raise ConfigError(
                f"{self._label}: unknown field {self._prefix}{unknown[0]}"
                + (f" (and {len(unknown) - 1} more)" if len(unknown) > 1 else "")
            )
