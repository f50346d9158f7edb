"""The reference page of every settings file (docs/settings.md), generated from the declarations.

Each setting of the sensor head, world, robot and tolerances files is declared
once (``sensor/head_schema.py``, ``sim/world_schema.py``, ``robot/robot_schema.py``,
``records/tolerances.py``); this page is made from those declarations, so it
cannot drift from what the loaders accept. A test holds docs/settings.md equal
to :func:`reference_page`; regenerate it with::

    python -m seamtrack.settings_reference > docs/settings.md
"""

from __future__ import annotations

from seamtrack.configfile import settings_reference
from seamtrack.records.tolerances import ToleranceFile
from seamtrack.robot.config import RobotFile
from seamtrack.sensor.config import HeadFile
from seamtrack.sim.world_file import WorldFile

__all__ = ["FILES", "reference_page"]

#: (title, option, shipped example, schema) of each settings file
FILES = (
    ("Sensor head file", "--sensor", "src/seamtrack/data/sensor.toml (`seamtrack sensor` prints it)", HeadFile),
    ("World file", "--world", "src/seamtrack/data/worlds/*.toml (docs/worlds.md)", WorldFile),
    ("Robot file", "--robot", "src/seamtrack/data/robot.toml", RobotFile),
    ("Tolerances file", "--tolerances", "src/seamtrack/data/tolerances.toml", ToleranceFile),
)


def reference_page() -> str:
    """docs/settings.md: every setting of every settings file (key, type, default, bounds, unit, what)."""
    out = [
        "# Settings files: the reference",
        "",
        "<!-- Generated from the declarations by `python -m seamtrack.settings_reference > docs/settings.md`;",
        "     do not edit by hand (a test checks that it is up to date). -->",
        "",
        "Every setting of the four settings files, from its one declaration (pydantic models:",
        "`sensor/head_schema.py`, `sim/world_schema.py`, `robot/robot_schema.py`, `records/tolerances.py`).",
        "The loaders read files by these declarations: a value of the wrong type (a string or `true` for a",
        "number), out of its bounds, or a key not listed here is refused with one line naming the file and",
        "the field by its TOML path (`w.toml: seam[0].gap_mm.variation[1]: ...`); the commands exit with",
        "code 2. Numbers must be finite. Lengths are in millimetres and angles in degrees unless the unit",
        "column says otherwise.",
        "",
        "Values that follow from the sensor head — the baseline b (the front stripe's x), each stripe's",
        "x, millimetres per pixel — are not settings: they are computed from the loaded head.",
        "",
    ]
    for title, option, example, model in FILES:
        out += [f"## {title} (`{option}`)", "", f"Example: {example}.", ""]
        out.append(settings_reference(model, level=3).rstrip("\n"))
        out.append("")
    return "\n".join(out).rstrip("\n") + "\n"


if __name__ == "__main__":
    print(reference_page(), end="")
