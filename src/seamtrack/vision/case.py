"""The case a frame is put in, and the order its seam lines are read in (DESIGN.md section 3).

The case is decided by the stripes alone: ``double`` where some stripe
crosses two or more seam lines, ``single`` where some stripe crosses exactly
one and none more, ``none`` where no stripe crosses a seam. In the double case
the seams are read as the reference method reads them: the more deviated
line (the next leg) first; otherwise the seam nearest the centre line first.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from seamtrack.messages.measurement import Case, SeamLine

__all__ = ["case_of", "case_order_key", "in_case_order"]


def case_of(lines: Sequence[SeamLine]) -> Case:
    """The case by what the stripes cross."""
    per_stripe: dict[str, int] = {}
    for line in lines:
        for c in line.crossings:
            per_stripe[c.stripe] = per_stripe.get(c.stripe, 0) + 1
    n = max(per_stripe.values(), default=0)
    return "double" if n >= 2 else ("single" if n == 1 else "none")


def case_order_key(line: SeamLine, case: Case) -> float:
    """Sort key of a crossed line: the double case's more deviated line first, else the nearest."""
    if case == "double":
        return -abs(line.theta - math.pi / 2) if line.theta is not None else 0.0
    return abs(line.offset_mm) if line.offset_mm is not None else math.inf


def in_case_order(lines: Sequence[SeamLine], case: Case) -> list[SeamLine]:
    """The lines in the order the case reads them (a stable sort: ties keep their order)."""
    return sorted(lines, key=lambda s: case_order_key(s, case))
