"""Measurements made by hand, as the vision would make them of straight seams.

For controller tests and :func:`seamtrack.checks.check_controller`: a real
:class:`Measurement` of real :class:`SeamLine` s, with their crossings where
each stripe meets the line, so that a controller sees exactly the types and
fields the vision gives it. No image lies behind them (a crossing's
``pixel`` is NaN).

Base frame, mm and radians (DESIGN.md section 2): θ from the stripes' +y
direction to the seam's forward direction, offsets positive left.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from seamtrack.messages.measurement import (
    Case,
    Corner,
    Crossing,
    CrossingQuality,
    Measurement,
    SeamLine,
)

__all__ = ["REFERENCE_STRIPES", "seam_line", "straight_line", "measurement"]

#: The reference head's stripes: name and x ahead of O (mm).
REFERENCE_STRIPES: tuple[tuple[str, float], ...] = (("a", 65.0), ("b", 70.0))


def _crossing(stripe: str, x: float, y: float, theta: float | None, gap_mm: float, quality: float) -> Crossing:
    sin_t = abs(math.sin(theta)) if theta is not None else 1.0
    return Crossing(
        stripe=stripe,
        x_mm=float(x),
        y_mm=float(y),
        z_mm=0.0,
        gap_mm=gap_mm if theta is not None else None,
        flush_mm=0.0,
        width_along_mm=gap_mm / max(sin_t, 1e-6),
        quality=CrossingQuality(contrast=0.9, n_left=40, n_right=40, fit_rms_mm=0.01, score=quality),
        pixel=(math.nan, math.nan),
    )


def seam_line(
    points: Sequence[tuple[str, float, float]],
    *,
    theta: float | None = None,
    b_mm: float = 70.0,
    quality: float = 1.0,
    gap_mm: float = 1.0,
    theta_u: float = math.nan,
) -> SeamLine:
    """A seam line through crossings ``(stripe, x_mm, y_mm)`` (stripe order).

    ``theta`` given: the direction as the ambient image would give it
    (``theta_source="ambient"``); else the line through the first and last
    crossing (``"stripes"``), or no direction for a single crossing.
    ``quality`` is every crossing's quality score, in [0, 1]; ``theta_u`` the
    direction's standard uncertainty (rad) as the vision would state it.
    """
    if not points:
        raise ValueError("a seam line the stripes cross needs at least one crossing")
    if not 0.0 <= quality <= 1.0:
        raise ValueError(f"quality must lie in [0, 1], got {quality}")
    source = "ambient"
    if theta is None and len(points) >= 2:
        dx, dy = points[-1][1] - points[0][1], points[-1][2] - points[0][2]
        if dx < 0:
            dx, dy = -dx, -dy
        theta = math.atan2(dx, dy)
        source = "stripes"
    elif theta is None:
        source = "none"
    cx = sum(p[1] for p in points) / len(points)
    cy = sum(p[2] for p in points) / len(points)
    crossings = tuple(_crossing(s, x, y, theta, gap_mm, quality) for s, x, y in points)
    if theta is None:
        on_b = [c for c in crossings if abs(c.x_mm - b_mm) < 1e-9]
        off_b = on_b[0].y_mm if on_b else None
        point = (on_b[0].x_mm, on_b[0].y_mm) if on_b else (cx, cy)
        return SeamLine(None, off_b, None, point, crossings, "none", "stripe" if on_b else "none", b_mm)
    s, c = math.sin(theta), math.cos(theta)
    off_b = cy + (b_mm - cx) * c / s if abs(s) > 1e-6 else None
    off_o = cy - cx * c / s if abs(s) > 1e-6 else None
    return SeamLine(
        theta,
        off_b,
        off_o,
        (cx, cy),
        crossings,
        source,
        "stripes" if off_b is not None else "none",
        b_mm,
        theta_u=theta_u,
    )


def straight_line(
    theta: float,
    offset_at_o_mm: float,
    *,
    stripes: Sequence[tuple[str, float]] = REFERENCE_STRIPES,
    b_mm: float = 70.0,
    quality: float = 1.0,
    ambient_direction: bool = False,
) -> SeamLine:
    """The straight seam at angle ``theta`` through (0, ``offset_at_o_mm``), crossed by every stripe.

    ``ambient_direction``: the direction is the ambient image's (else the stripes' crossings').
    """
    s = math.sin(theta)
    if abs(s) < math.sin(math.radians(5.0)):
        raise ValueError("a line within 5 degrees of the stripes crosses them too far out to be seen")
    pts = [(name, x, offset_at_o_mm + x * math.cos(theta) / s) for name, x in stripes]
    return seam_line(pts, theta=theta if ambient_direction else None, b_mm=b_mm, quality=quality)


def measurement(*seams: SeamLine, corners: Sequence[Corner] = (), reason: str = "") -> Measurement:
    """The Measurement of these lines, its case decided as the vision decides it: by
    what the stripes cross (``double`` where some stripe crosses two lines or more)."""
    per_stripe: dict[str, int] = {}
    for line in seams:
        for c in line.crossings:
            per_stripe[c.stripe] = per_stripe.get(c.stripe, 0) + 1
    most = max(per_stripe.values(), default=0)
    case: Case = "double" if most >= 2 else ("single" if most == 1 else "none")
    if case == "none" and not reason:
        reason = "no stripe crosses a seam"
    return Measurement(case, tuple(seams), reason, corners=tuple(corners))
