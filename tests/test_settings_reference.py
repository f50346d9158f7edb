"""docs/settings.md is generated from the settings' declarations and kept up to date; the shipped
files state the declared defaults where they give an optional setting."""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

import pytest
from pydantic import BaseModel

from seamtrack.settings_reference import FILES, reference_page

DOCS = Path(__file__).resolve().parents[1] / "docs" / "settings.md"


def test_the_reference_page_is_up_to_date():
    assert DOCS.read_text(encoding="utf-8") == reference_page(), (
        "docs/settings.md is out of date: python -m seamtrack.settings_reference > docs/settings.md"
    )


def test_the_reference_page_names_every_declared_setting():
    page = reference_page()
    for _, _, _, model in FILES:
        stack: list[type[BaseModel]] = [model]
        while stack:
            m = stack.pop()
            for key, info in m.model_fields.items():
                assert f"`{key}`" in page or f"{key}]" in page, f"{m.__name__}.{key} is missing from the page"
                stack += [
                    a
                    for a in getattr(info.annotation, "__args__", (info.annotation,))
                    if isinstance(a, type) and issubclass(a, BaseModel)
                ]


def _optional_values(model: type[BaseModel], data: dict, path: str = ""):
    """(path, value in the file, declared default) of every optional scalar setting the file gives."""
    for key, value in data.items():
        info = model.model_fields[key]
        sub = [
            a
            for a in getattr(info.annotation, "__args__", (info.annotation,))
            if isinstance(a, type) and issubclass(a, BaseModel)
        ]
        if sub and isinstance(value, dict):
            yield from _optional_values(sub[0], value, f"{path}{key}.")
        elif sub and isinstance(value, list):
            for i, v in enumerate(value):
                yield from _optional_values(sub[0], v, f"{path}{key}[{i}].")
        elif not info.is_required() and key != "name":
            yield f"{path}{key}", value, info.get_default()


@pytest.mark.parametrize(
    "shipped,schema", [("sensor.toml", FILES[0][3]), ("robot.toml", FILES[2][3]), ("tolerances.toml", FILES[3][3])]
)
def test_a_shipped_file_gives_each_optional_setting_its_declared_default(shipped, schema):
    # the shipped files are the reference ones: an optional value written in them is the default,
    # so that the file, the declaration and a runtime type built in code cannot tell different stories
    data = tomllib.loads(resources.files("seamtrack").joinpath(f"data/{shipped}").read_text(encoding="utf-8"))
    # the reference lens's own distortion is a measurement of it, not a default (none: no distortion)
    seen = [s for s in _optional_values(schema, data) if s[0] != "camera.dist"]
    assert seen, "nothing optional in the shipped file"
    for path, value, default in seen:
        assert value == default, f"{shipped}: {path} = {value!r}, but its declared default is {default!r}"
