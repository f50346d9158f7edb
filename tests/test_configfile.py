"""The settings declarations' machinery: one-line errors by TOML path, no coercion, defaults."""

from __future__ import annotations

import pytest
from pydantic import model_validator

from seamtrack.configfile import ConfigError, Settings, default_of, load_settings, problem, setting


class _Row(Settings):
    """`[[row]]`"""

    pitch_mm: float = setting(25.0, doc="pitch", unit="mm", gt=0)
    head_mm: float = setting(5.0, doc="head", unit="mm", ge=1, le=15)

    @model_validator(mode="after")
    def _fits(self) -> _Row:
        if not self.pitch_mm > self.head_mm:
            raise problem("pitch_mm", "must exceed head_mm")
        return self


class _File(Settings):
    name: str = setting(doc="name")
    row: list[_Row] = setting([], doc="rows")


@pytest.mark.parametrize(
    "text,message",
    [
        ('name = "a"\n[[row]]\n[[row]]\npitch_mm = -1', "f.toml: row[1].pitch_mm: expected a positive number, got -1"),
        ('name = "a"\n[[row]]\nhead_mm = 20', "f.toml: row[0].head_mm: must be at most 15, got 20"),
        ('name = "a"\n[[row]]\npitch_mm = "25"', "f.toml: row[0].pitch_mm: expected a number, got '25'"),
        ('name = "a"\n[[row]]\npitch_mm = true', "f.toml: row[0].pitch_mm: expected a number, got True"),
        ('name = "a"\n[[row]]\npitch_mm = nan', "f.toml: row[0].pitch_mm: expected a finite number, got nan"),
        ('name = "a"\n[[row]]\npitch_mm = 3.0', "f.toml: row[0].pitch_mm: must exceed head_mm"),
        ('name = "a"\n[[row]]\npich_mm = 3.0', "f.toml: row[0].pich_mm: unknown field"),
        ("[[row]]", "f.toml: name: missing (required)"),
        ("name = [[[", "f.toml: not valid TOML"),
    ],
)
def test_a_bad_value_is_one_line_naming_its_toml_path(text, message):
    with pytest.raises(ConfigError) as info:
        load_settings(_File, "f.toml", text=text)
    assert str(info.value).startswith(message) and "\n" not in str(info.value)


def test_a_declared_default_is_read_back_and_a_required_setting_has_none():
    assert default_of(_Row, "pitch_mm") == 25.0
    with pytest.raises(KeyError, match="required"):
        default_of(_File, "name")
