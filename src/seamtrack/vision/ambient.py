"""Old import path of the ambient-image search.

The names moved to :mod:`seamtrack.vision.ambient_trace` (following the dark
line through a known point) and :mod:`seamtrack.vision.ambient_detect`
(finding the lines no stripe crosses); this module re-exports them so that
code written against it keeps working. New code imports from those modules.
"""

from seamtrack.vision.ambient_detect import MIN_AMBIENT_ONLY_MM, dark_mask, find_dark_lines
from seamtrack.vision.ambient_trace import (
    STEP_PX,
    AmbientLine,
    ambient_level,
    ambient_usable,
    fan_direction,
    trace_dark_line,
)

__all__ = [
    "AmbientLine",
    "ambient_level",
    "ambient_usable",
    "trace_dark_line",
    "fan_direction",
    "find_dark_lines",
    "dark_mask",
    "STEP_PX",
    "MIN_AMBIENT_ONLY_MM",
]
