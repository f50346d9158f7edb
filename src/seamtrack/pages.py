"""The project's HTML pages from Jinja2 templates: one environment per package's
``templates`` folder, autoescaped, strict about undefined names, with the ``num``
filter (a number to ``nd`` decimals, an en dash where there is none)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

__all__ = ["num", "page_environment"]


def num(v: Any, nd: int = 2) -> str:
    """A number to ``nd`` decimals, or an en dash where there is none (None, NaN, inf)."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return f"{v:.{nd}f}"


def page_environment(package: str, *, decimals: int = 2, filters: dict[str, Callable[..., str]] | None = None) -> Any:
    """A Jinja2 environment of ``package``'s templates; ``num`` rounds to ``decimals`` unless told."""
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.PackageLoader(package, "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )

    def num_filter(v: Any, nd: int = decimals) -> str:
        return num(v, nd)

    env.filters["num"] = num_filter
    env.filters.update(filters or {})
    return env
