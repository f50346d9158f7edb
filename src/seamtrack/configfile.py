"""Reading TOML configuration with errors that name the file and the field.

A bad file must give the user one clear line (``sensor.toml: camera.fx:
expected a positive number, got -3``), never a traceback. :class:`Section`
wraps one table of a parsed file and hands out typed values; it remembers
which keys were read so that a misspelt key is reported too.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["ConfigError", "Problem", "Section", "load_toml", "raise_problems"]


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


def raise_problems(label: str, problems) -> None:
    """Raise a :class:`ConfigError` for the first problem (``label: field: message``),
    saying how many more there are; do nothing when there are none."""
    problems = list(problems)
    if problems:
        more = f" (and {len(problems) - 1} more problem{'s' if len(problems) > 2 else ''})" if len(problems) > 1 else ""
        raise ConfigError(f"{label}: {problems[0]}{more}")


def load_toml(path: str | Path, *, text: str | None = None) -> "Section":
    """Parse a TOML file (or ``text``, named ``path`` in errors) into a :class:`Section`."""
    p = Path(path)
    label = p.name
    if text is None:
        try:
            text = p.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise ConfigError(f"{p}: no such file") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError(f"{p}: cannot be read ({exc.__class__.__name__}: {exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{label}: not valid TOML ({exc})") from None
    return Section(data, label, "")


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

    def number(self, key: str, default: float | None = None, *, min: float | None = None,
               max: float | None = None, positive: bool = False, required: bool = False) -> float:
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

    def integer(self, key: str, default: int | None = None, *, min: int | None = None,
                max: int | None = None) -> int:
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
            isinstance(r, list) and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                                        for v in r) for r in value)
        if not ok or len({len(r) for r in value}) > 1:
            raise self.error(key, "expected rows of numbers, all of one length")
        return [[float(v) for v in r] for r in value]

    def points(self, key: str, *, min_count: int = 2) -> list[tuple[float, float]]:
        value = self._get(key, None, True)
        ok = isinstance(value, list) and all(
            isinstance(p, list) and len(p) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in p)
            for p in value
        )
        if not ok:
            raise self.error(key, "expected a list of [x, y] pairs of numbers")
        if len(value) < min_count:
            raise self.error(key, f"expected at least {min_count} points, got {len(value)}")
        return [(float(p[0]), float(p[1])) for p in value]

    def table(self, key: str, *, required: bool = False) -> "Section":
        value = self._get(key, {}, required)
        if not isinstance(value, dict):
            raise self.error(key, "expected a table")
        return Section(value, self._label, f"{self._name(key)}.")

    def tables(self, key: str, *, required: bool = False) -> list["Section"]:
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
            raise ConfigError(f"{self._label}: unknown field {self._prefix}{unknown[0]}"
                              + (f" (and {len(unknown) - 1} more)" if len(unknown) > 1 else ""))
