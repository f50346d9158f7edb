"""Crossings where the seam turns or stops at the stripe: their break holds no one gap.

A stripe reads a gap as the width of its break: the groove of one straight leg
across it, from wall to wall. Where a corner's vertex (or the seam's end) lies
on the stripe's rows, the break holds the incoming leg's groove, the outgoing
leg's and the wedge of paint between them near the vertex, and its width is
none of the seam's gaps: on the reference piece under ``harsh`` such crossings
read 0.1-0.4 mm off, a few per cent of a run's gap readings, with the U of a
clean crossing. The flush stays: the panels either side of the break are still
the seam's two panels (the stripe is fitted beyond the break).

Three things tell such a crossing, each without the truth:

- another seam line of the frame reaches the crossing's break
  (:func:`meets_another_line`): the two legs of a corner both seen, their
  lines meeting at the stripe;
- the seam's own dark line does not run on beyond the stripe's rows on one
  side, in the ambient image (:func:`stops_at_the_stripe`): the next leg is not
  traced (it leaves the vertex under the stripe, or beside it), but the
  incoming leg is seen to go no further. Only for a line whose dark line was
  traced (its contrast known): a line the ambient image does not show cannot be
  seen to stop either;
- on a line the stripes alone made, its two gaps disagree beyond their edges'
  uncertainties (:func:`breaks_disagree`): one break holds more than one groove,
  or a dropout's break was paired with a groove's. Both gaps are withheld
  (:data:`DISAGREE`): the line's direction rests on both.

The gap of such a crossing is withheld (``gap_mm`` None, ``gap_source``
:data:`AT_A_TURN`); its flush and the line's angle and offsets are kept. The
dark line's width, where it read the gap alone (a shallow crossing, or a break
that disagreed with it), is withheld too: the vertex's wedge widens the dark run
at the stations beside it. The rule runs
after the gate, so that a line it refuses is no other leg.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from seamtrack.geometry import point_segment_distance
from seamtrack.messages.measurement import Crossing, SeamLine
from seamtrack.sensor.model import SensorHead
from seamtrack.vision.ambient_trace import STRIPE_CLEAR_PX, AmbientLine, clear_of_stripes, sample
from seamtrack.vision.numeric import median

__all__ = [
    "AT_A_TURN",
    "DISAGREE",
    "without_gaps_at_turns",
    "meets_another_line",
    "stops_at_the_stripe",
    "breaks_disagree",
    "withheld_gap",
    "GAP_CHANGE_MM",
]

#: ``Crossing.gap_source`` of a crossing whose gap is withheld: the seam turns or
#: stops within the stripe's break.
AT_A_TURN = "none: the seam turns or stops at the stripe"
#: ... and of the two crossings of a line the stripes alone made whose gaps disagree
#: (:func:`breaks_disagree`).
DISAGREE = "none: the two stripes' gaps disagree (a turn, or a mispaired break)"

# Another line reaching this close (mm) to a crossing's break (the stretch of stripe
# between its edges) lies in it: the stripe's light and flanks reach ~1 mm beside
# its row, and a line's course over a few mm past its seen end scatters a few
# tenths by its angle's error (lines._MEETS_CROSSING_MM).
_IN_BREAK_MM = 1.5
# Another line within this angle (deg) of a line's direction is the same seam seen
# twice (a false break's line tracing the seam's own dark line): no turn. A corner
# of a few degrees does not widen a break (the legs part by 0.1 mm over 1 mm).
_SAME_SEAM_DEG = 5.0
# An other line is taken on this far (mm) past the ends of its seen stretch: the
# ambient search skips the stripes' rows and the line's half width there (~1.2 mm
# and up to ~1 mm more on the skin: lines._REACH_MM).
_PAST_END_MM = 3.0
# The dark line is looked for this many rows beyond the stripe's cleared rows
# (:data:`~seamtrack.vision.ambient_trace.STRIPE_CLEAR_PX`): ~1.5 mm on the
# reference head. A vertex further from the stripe's row than the cleared rows and
# this leaves the break one leg's groove (the other leg is then over ~2 mm away
# from the stripe's light).
_LOOK_ROWS = 10.0
# ... at most this far along the line (px): a line at a shallow angle to the stripe
# reaches those rows only far along it, where what it does tells nothing of the
# crossing.
_LOOK_MAX_PX = 60.0
# Two gaps of one line the stripes alone made disagree beyond this many combined
# standard uncertainties of their edges, plus the seam's own change over the
# stripes' 5 mm (by design a few thousandths of a mm per mm: `straight` 0.005).
_AGREE_SIGMAS = 3.0
#: the seam's own change of gap over the stripes' 5 mm spacing (mm)
GAP_CHANGE_MM = 0.025
# Fewest samples a side for a verdict; fewer (the image's edge, the other stripe's
# rows) and the side is not judged.
_MIN_SAMPLES = 6
# The dark line is seen to stop where the median sample along its course is
# within this share of the line's contrast of the paint beside it (along / beside
# >= 1 - share * contrast): a stretch of plain paint, not a groove however lit.
_PAINT_SHARE = 0.25
# A sample brighter than the paint beside it by this ratio is laser light on the
# groove's floor (the sheet falls into the groove and its light lands rows away
# from the stripe's, along the groove): the groove runs on there.
_FLOOR_LIGHT_RATIO = 1.2
# Only a dark line at least this contrasty (1 - floor / paint) can be seen to stop:
# under dim or flat ambient light a sample's ratio scatters by tens of per cent.
_MIN_CONTRAST = 0.3


def without_gaps_at_turns(
    image32: np.ndarray | None, head: SensorHead, stripe_rows: Sequence[float], seams: Sequence[SeamLine]
) -> list[SeamLine]:
    """The frame's lines (after the gate: a line it refused is no other leg), each
    crossing at a turn (:func:`meets_another_line`, or :func:`stops_at_the_stripe`
    where ``image32``, the ambient image, is given) with its gap withheld, whichever
    evidence read it. ``stripe_rows``: the lit stripes' image rows."""
    out = []
    for k, line in enumerate(seams):
        others = [s for j, s in enumerate(seams) if j != k]
        cs = tuple(
            withheld_gap(c)
            if c.gap_mm is not None
            and (
                meets_another_line(c, line, others)
                or (image32 is not None and stops_at_the_stripe(image32, head, stripe_rows, line, c))
            )
            else c
            for c in line.crossings
        )
        if breaks_disagree(line):
            cs = tuple(withheld_gap(c, DISAGREE) if c.gap_mm is not None else c for c in cs)
        out.append(line if cs == line.crossings else replace(line, crossings=cs))
    return out


def breaks_disagree(line: SeamLine) -> bool:
    """Whether a line the stripes alone made (its direction through its two
    crossings, no dark line traced) holds two gaps further apart than their edges'
    uncertainties and the seam's own change over the stripes' spacing allow
    (:data:`_AGREE_SIGMAS`, :data:`GAP_CHANGE_MM`): one break holds more than one
    groove (a corner's vertex in it, on the stripes alone, where neither sign of
    :func:`meets_another_line` or :func:`stops_at_the_stripe` is there to see), or a
    dropout's break was paired with a groove's. The direction rests on both
    crossings, so both gaps are withheld."""
    cs = [c for c in line.crossings if c.gap_mm is not None]
    if line.theta_source != "stripes" or len(cs) != 2 or line.theta is None:
        return False
    s = abs(math.sin(line.theta))
    u = [math.hypot(*c.quality.edge_u_mm) * s for c in cs]
    if not all(math.isfinite(x) for x in u):
        return False
    g1, g2 = (float(c.gap_mm) for c in cs if c.gap_mm is not None)
    return abs(g1 - g2) > _AGREE_SIGMAS * math.hypot(*u) + GAP_CHANGE_MM


def withheld_gap(c: Crossing, why: str = AT_A_TURN) -> Crossing:
    """The crossing with its gap withheld (``why``: its ``gap_source``): no gap, no
    gap uncertainty."""
    q = replace(c.quality, gap_u_mm=math.nan, gap_phase_u_mm=math.nan)
    return replace(c, gap_mm=None, gap_source=why, quality=q)


def meets_another_line(c: Crossing, line: SeamLine, others: Sequence[SeamLine]) -> bool:
    """Whether one of ``others`` (the frame's other lines) comes within
    :data:`_IN_BREAK_MM` of the break of crossing ``c`` on ``line`` (the stretch of
    stripe between its edges), over the stretch of that line seen and
    :data:`_PAST_END_MM` on. A line within :data:`_SAME_SEAM_DEG` of ``line``'s
    direction is the same seam, not another leg."""
    half = 0.5 * c.width_along_mm
    b0, b1 = np.array([c.x_mm, c.y_mm - half]), np.array([c.x_mm, c.y_mm + half])
    own = line.direction
    for s in others:
        d, ext = s.direction, s.extent
        if d is None:
            continue
        if own is not None and abs(float(own @ d)) >= math.cos(math.radians(_SAME_SEAM_DEG)):
            continue
        a = np.array(ext[0] if ext is not None else s.point, float)
        b = np.array(ext[1] if ext is not None else s.point, float)
        if float((b - a) @ d) < 0:
            a, b = b, a
        if _segment_distance(b0, b1, a - _PAST_END_MM * d, b + _PAST_END_MM * d) <= _IN_BREAK_MM:
            return True
    return False


def _segment_distance(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> float:
    """The least distance between the segments p0-p1 and q0-q1 (2-D)."""

    def cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    d1, d2 = cross(q0, q1, p0), cross(q0, q1, p1)
    d3, d4 = cross(p0, p1, q0), cross(p0, p1, q1)
    if d1 * d2 < 0 and d3 * d4 < 0:
        return 0.0

    d_p, _ = point_segment_distance(np.stack([p0, p1]), q0, q1)
    d_q, _ = point_segment_distance(np.stack([q0, q1]), p0, p1)
    return float(min(d_p.min(), d_q.min()))


def stops_at_the_stripe(
    image32: np.ndarray, head: SensorHead, stripe_rows: Sequence[float], line: SeamLine, c: Crossing
) -> bool:
    """Whether the dark line of ``line`` (traced in the ambient image ``image32``)
    is seen not to run on beyond the stripe's rows on either side of crossing ``c``:
    along its course, over the :data:`_LOOK_ROWS` rows past the stripe's cleared
    ones, the median sample is as bright as the paint beside it, within
    :data:`_PAINT_SHARE` of the line's own contrast (samples lit above the paint are
    laser light on the groove's floor, and count as groove). A side that cannot be
    read (the image's edge, a line along the stripe), or a line too faint to tell
    paint from groove (:data:`_MIN_CONTRAST`), tells nothing."""
    amb, d = line.ambient, line.direction
    if not isinstance(amb, AmbientLine) or d is None:
        return False
    ends = head.project_base(np.array([[c.x_mm, c.y_mm, c.z_mm], [c.x_mm + d[0], c.y_mm + d[1], c.z_mm]]))
    step = ends[1] - ends[0]
    norm = float(np.hypot(*step))
    if not norm > 0:
        return False
    du = step / norm
    dv = abs(float(du[1]))
    if dv < 1e-3:
        return False
    mm_per_px = 1.0 / norm
    half_px = max(0.5 * amb.width_mm / mm_per_px, 2.0)
    side_px = half_px + 4.0
    if not amb.contrast >= _MIN_CONTRAST:
        return False
    paint = 1.0 - _PAINT_SHARE * amb.contrast
    start = np.asarray(c.pixel, float)
    r = np.arange(STRIPE_CLEAR_PX / dv, min((STRIPE_CLEAR_PX + _LOOK_ROWS) / dv, _LOOK_MAX_PX), 1.0)
    if len(r) < _MIN_SAMPLES:
        return False  # a line this near the stripe's direction clears its rows only far along it
    nrm = np.array([-du[1], du[0]])
    # both sides (forward, back) x (on the course, beside it either way) x r, in one sampling
    sides = np.array([1.0, -1.0])[:, None, None]
    offs = np.array([0.0, -side_px, side_px])[None, :, None]
    u = start[0] + sides * r * du[0] + offs * nrm[0]
    v = start[1] + sides * r * du[1] + offs * nrm[1]
    vals = sample(image32, u, v)
    for k in range(2):
        on, beside = vals[k, 0], 0.5 * (vals[k, 1] + vals[k, 2])
        ok = clear_of_stripes(start[1] + sides[k, 0, 0] * r * du[1], stripe_rows)
        ok &= np.isfinite(on) & np.isfinite(beside) & (beside > 0)
        if int(ok.sum()) < _MIN_SAMPLES:
            continue
        q = on[ok] / beside[ok]
        q[q > _FLOOR_LIGHT_RATIO] = 0.0
        if median(q) >= paint:
            return True
    return False
