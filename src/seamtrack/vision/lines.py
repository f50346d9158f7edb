"""Seam lines: the stripes' crossings joined into lines, their directions from the
ambient image, and the lines only the ambient image shows.

Crossings on neighbouring stripes are paired into one line when the line
between them is plausible (no flatter than :data:`_MIN_PAIR_THETA` against the
stripes, and at a shallow angle borne out by the breaks' lengths) and, where
there is ambient light, when the dark line traced from one passes through the
other; where no dark line confirms a pair, its two breaks must be one groove
crossed at the pair's angle (:func:`_breaks_match`). A crossing left alone
gets its own dark line by a fan search, and picks up the crossings of other
stripes that lie on it. A line's direction comes
from its traced dark line where that covers enough of the seam
(:data:`_MIN_AMBIENT_LENGTH_MM`), else from its crossings; its offsets, gaps
(from the direction and the declared edge break) and crossings' quality
follow.

Gap and flush use the whole support the image gives:

- **gap**: the stripe reads the gap from its two edges, each located on the
  stripe's few rows of speckled laser light; where the ambient image shows the
  seam, the dark line's width across itself at the stations near the crossing
  (ambient light is incoherent: no speckle) is a second reading of the same
  gap. The two are combined with weights from their uncertainties (the
  stripe's from its edges' localisation, the ambient's from its stations'
  scatter and from the edge-break model, see :func:`_combined_gap`);
- **flush**: a seam line crossed by both stripes gets one flush, the two
  stripes' panel fits combined with weights from their residuals (flush
  changes along a seam over tens of mm; the stripes are 5 mm apart).

After the lines the stripes cross come the lines only the ambient image shows
(:func:`ambient_only_lines`; ``crossings == ()``, ``theta_source ==
"ambient"``): a leg ahead of the stripes, or behind them past a corner.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from seamtrack.messages.measurement import Crossing, SeamHint, SeamLine
from seamtrack.sensor.model import SensorHead
from seamtrack.vision.ambient_detect import find_dark_lines
from seamtrack.vision.ambient_trace import (
    MIN_LEVEL_DN,
    STRIPE_CLEAR_PX,
    AmbientLine,
    fan_direction,
    ray_darkness,
    trace_dark_line,
)
from seamtrack.vision.break_light import lights_the_floor
from seamtrack.vision.crossings import CrossingQuality, StripeCrossing, gap_across
from seamtrack.vision.edge_break import SHARP, EdgeBreak
from seamtrack.vision.numeric import median
from seamtrack.vision.profile import Profile
from seamtrack.vision.seam_turns import DISAGREE, GAP_CHANGE_MM, withheld_gap

__all__ = [
    "seam_lines",
    "ambient_only_lines",
    "is_fragment",
    "stripe_rows",
    "LineCrossings",
    "unconfirmed",
    "stops_at_both_ends",
    "shows_a_groove",
    "ends_at_a_line",
    "stops_at_an_unbroken_stripe",
]

# Crossings of two stripes are taken for one seam line only if the line
# between them is no flatter than this against the stripes: just past a 100°
# corner the stripes cross the next leg at about 10°, 28 mm apart along them.
_MIN_PAIR_THETA = math.radians(6.0)
# Flatter than this, a pair must also be borne out by the breaks' lengths: a
# gap of g crosses a stripe over g / sin(theta) (g from 0.2 to 3 mm, generously).
_SHALLOW_PAIR_THETA = math.radians(15.0)
_PAIR_GAP_MM = (0.2, 3.0)
# Where no dark line confirms a pair (the stripes alone), its two breaks must also be
# one groove crossed at the pair's angle (:func:`_breaks_match`): each break's width
# along its stripe times sin(theta) is a gap no narrower than _PAIR_GAP_MM's least, and
# the two widths agree within this many combined standard uncertainties of their edges
# plus the gap's own change between the two crossings (5 mm / sin(theta) of seam apart),
# spread along the stripe by 1 / sin(theta) again. A gross-error bound, not a 95 % one:
# the edges' stated uncertainties under speckle run a little short (true pairs on
# randomized stripes-alone frames: the widths' z p99 2.9, max 3.6 over 707 pairs), a
# speckle dropout's break against a groove's lies far beyond (z up to 8 and more).
# Flatter than _SHALLOW_PAIR_THETA the pair is judged by its breaks' lengths as before
# (_PAIR_GAP_MM) and not by their agreement: the crossings lie 19 mm and more apart along
# the seam, and just before a corner whose next leg runs along the stripes one of them is
# the vertex's break, square across the leg come by, the other the next leg's, long: the
# line through them is the next leg's (the vertex lies on it), and the tracker needs it
# (without it, on the stripes alone, a search at each 80-degree corner).
_WIDTHS_AGREE_SIGMAS = 4.0
# An ambient line belongs to a crossing if it passes this close to it (mm):
# a few times the scatter of gap centres, well under any gap's width.
_ON_LINE_MM = 0.35
# Smallest stretch of seam the ambient line must cover to be trusted for a
# direction (mm): well beyond the stripes' 5 mm.
_MIN_AMBIENT_LENGTH_MM = 8.0
# A lone break (no angle, no partner) counts as a crossing only this dark
# (1 - floor / panels): the groove takes the stripe's light wholly (its floor's
# light lands rows away), a speckle dropout or an ink mark leaves a tenth or more.
_LONE_CONTRAST = 0.9
# Where nothing confirms a pair, a break dimmer than a groove makes it (a speckle
# dropout as often as a groove) costs the pair this much more (mm of the pair score's
# offset along the stripes): a dropout level with a groove's break on the other stripe
# does not take it from the groove's own partner a few mm along (randomized frames 158
# and 346 of bench_vision), while two legs' breaks still pair by their places.
_DIM_BREAK_MM = 2.0
# An ambient-only line seen this far (mm) on both sides of a stripe runs
# through it: a gap there would break the stripe (the sheet falls into the
# groove), so a dark line that crosses an unbroken stripe is a mark on the
# paint (marker ink, a scratch), not a seam.
_THROUGH_MM = 1.5
# An ambient-only line whose seen stretch stops this close (mm, along the
# robot's x, across the stripe) to a stripe, its course meeting it, runs into
# it: the ambient search skips the stripe's rows and the line's half width
# there (~1.2 mm and up to ~1 mm more on the skin).
_REACH_MM = 3.0
# A crossing this close (mm) along the stripe to where the line meets it is the
# line's own: a gap's centre scatters a few tenths of a mm, the line's
# course over a few mm past its end by its angle's error.
_MEETS_CROSSING_MM = 1.5
# A line only the ambient image shows that stops this close (mm) to a seam the
# stripes cross, where that seam runs on this far (mm) either way, meets it
# mid-run: no corner (each run there would stop at the corner, see
# seamtrack.vision.corners).
_MEETS_MIDRUN_MM = 5.0
# Two legs' traces stop short of the corner they meet at where it lies under or just
# past a stripe: the ambient search skips the stripe's rows and its clear band (~1 mm
# either side) and an end needs ~2 mm of stations beyond it, so a leg meeting the
# stripes at 30 deg stops up to ~7 mm short along itself, ~5 mm off the other leg at
# 50 deg between them: an end this close to another line is a corner's.
_CORNER_HIDDEN_MM = 10.0
# A dark line leaves a line's end where a ray from it is this dark against the
# paint beside it (line / beside; the fan search's test for a crossing's own
# line), and has at least this fraction of the line's own contrast (the next
# leg is a groove as the line is; the contrast is measured with the same
# noise, and a ray's mean over ~30 samples scatters a few per cent).
_LEAVING_RATIO = 0.8
_LEAVING_CONTRAST = 0.5
# Below this angle to the stripes a crossing's flush is spread along the
# stripe (the rounded edges and the darkened flanks cover ~1/sin(theta) times
# their width): its quality score is scaled down by sin(theta) / sin(this).
_FULL_QUALITY_THETA = math.radians(30.0)
# The ambient gap near a crossing is read from the dark line's stations this far
# (mm) either way along the line: gap and flush change along a seam over tens
# of mm (a 10 mm stretch is one reading, docs/readings.md), so 6 mm either side
# is one gap, and it holds ~40 stations.
_AMBIENT_GAP_HALF_MM = 6.0
# At most this far (mm) where a shallow crossing hides the line near the stripe
# (:func:`_combined_gap`): the gap's trend along the seam is fitted as a line,
# read at the crossing with the fit's standard error at that point.
_AMBIENT_GAP_MAX_HALF_MM = 30.0
# ... and at least this far (mm) wherever no station lies within 6 mm (the stripe's
# light hiding them at a slant, or a mark touching the groove): the trend fitted
# along 30 mm of seam, where gap and flush change over tens of mm
# (docs/readings.md), read at the crossing.
_AMBIENT_GAP_WIDE_HALF_MM = 15.0
# The two readings of one gap disagreeing by more than this many combined
# standard uncertainties: the stripe's edges were misled (a bright speckle on a
# lit groove floor read as a panel, a dark one beside the edge read as the
# gap), and the ambient reading, a median over tens of stations, is kept alone.
_GAP_AGREE_SIGMAS = 3.0

#: ``Crossing.gap_source`` of a crossing whose gap is withheld: the seam crosses the
#: stripe at a shallow angle and no dark line's stations reach it (:func:`_combined_gap`).
SHALLOW_NO_GAP = "none: a shallow crossing with no dark line near it"
#: ... and of one on a line whose direction is not known (one stripe crosses it and the
#: ambient image does not show it): the gap across the seam needs the direction.
NO_DIRECTION_NO_GAP = "none: the seam's direction is not known"
#: ``Crossing.gap_source`` of a lone crossing whose gap the stripe's edges read across the
#: seam's direction as the robot's map expects it (:class:`~seamtrack.messages.SeamHint`).
MAP_DIRECTION_GAP = "stripe, across the map's direction"
# A lone crossing is the expected seam's if it lies this close (mm) to the line the map
# expects, across it: the map's line near the stripes is fitted to the crossings of
# the last few tens of mm (their centres scatter a few tenths of a mm) and placed by
# odometry over one frame (far under a millimetre); a speckle dropout or a mark further
# off is another break, and no gap is read for it.
_HINT_MM = 1.5

#: A seam line and the stripe crossings it was made of.
LineCrossings = tuple[SeamLine, list[StripeCrossing]]
_Key = tuple[str, int]  # (stripe, index of the crossing on it)
_Group = tuple[list[_Key], AmbientLine | None]
_Candidate = tuple[float, _Key, _Key]  # (pair score, key on one stripe, key on its neighbour)


def stripe_rows(profiles: Sequence[Profile]) -> list[float]:
    """Median image row of each lit stripe (the rows the ambient search skips)."""
    return [median(p.stripe.v[p.lit]) for p in profiles if p.n_lit]


def is_fragment(sl: SeamLine, cs: Sequence[StripeCrossing]) -> bool:
    """Breaks that no dark line of their own in the ambient image confirms (a lone
    break, or a pair the stripes alone join) and that show no groove
    (:func:`shows_a_groove`): no crossing. With a few dropouts on each stripe of a
    frame under contrasty speckle, two of them on neighbouring stripes always make
    some line the pairing accepts: the pair itself is no evidence of a seam."""
    return sl.theta_source != "ambient" and not shows_a_groove(cs)


def _groove_like(c: StripeCrossing) -> bool:
    """Whether one break alone is as dark as only a groove makes it (:data:`_LONE_CONTRAST`)."""
    return c.quality.contrast >= _LONE_CONTRAST


def shows_a_groove(cs: Sequence[StripeCrossing]) -> bool:
    """Whether a line's breaks show a groove. A groove takes the stripe's light off
    the panels' rows: wholly where its floor is deep (one break as dark as
    :data:`_LONE_CONTRAST`), or onto rows below them where a sealant floor a few
    tenths of a mm down is lit (the light of every break lying below the panels'
    line, :func:`~seamtrack.vision.break_light.lights_the_floor`; one break's depth
    alone scatters too much under speckle to tell). A speckle dropout or a mark dims
    the stripe and leaves it where it was."""
    if any(c.quality.contrast >= _LONE_CONTRAST for c in cs):
        return True
    return len(cs) >= 2 and all(c.light is not None and lights_the_floor(c.light) for c in cs)


@dataclass(frozen=True)
class _Tracer:
    """Dark lines traced from crossings in one frame's ambient image."""

    image32: np.ndarray
    head: SensorHead
    stripe_rows: list[float]
    level: float
    mm_per_px: float

    def along(self, c: StripeCrossing, direction_px: np.ndarray) -> AmbientLine | None:
        """The dark line through the crossing, roughly along ``direction_px`` (image)."""
        # the dark run's half width across the line: the break along the stripe
        # (the image rows) foreshortened by the line's angle to them
        d = np.asarray(direction_px, float)
        hw = 0.5 * c.width_along_mm / self.mm_per_px * abs(d[1]) / max(float(np.hypot(*d)), 1e-9)
        return trace_dark_line(
            self.image32,
            self.head,
            c.pixel,
            direction_px,
            z_mm=c.z_mm,
            stripe_rows=self.stripe_rows,
            half_width_px=max(hw, 2.0),
            level=self.level,
            coarse_first=True,
        )

    def own_line(self, c: StripeCrossing) -> AmbientLine | None:
        """The crossing's own dark line, its direction from a fan search; None where
        no line through it is clearly darker than the skin beside it."""
        d_px, ratio = fan_direction(
            self.image32, c.pixel, self.stripe_rows, half_width_px=max(0.5 * c.width_along_mm / self.mm_per_px, 2.0)
        )
        if d_px is not None and ratio < 0.8:
            return self.along(c, d_px)
        return None


def seam_lines(
    image32: np.ndarray | None,
    head: SensorHead,
    profiles: Sequence[Profile],
    crossings: dict[str, list[StripeCrossing]],
    level: float,
    mm_per_px: float,
    edge_break: EdgeBreak = SHARP,
    seam_hint: SeamHint | None = None,
) -> list[LineCrossings]:
    """Join crossings of the stripes into seam lines, with directions from the ambient
    image (``image32``, float32; None: the stripes alone). Returns each line with the
    crossings it was made of. ``seam_hint``: where the robot's map expects the seam
    (a lone crossing on it has its gap read across the map's direction)."""
    order = sorted(crossings, key=lambda n: head.laser(n).x_mm)
    tracer = (
        _Tracer(image32, head, stripe_rows(profiles), level, mm_per_px)
        if image32 is not None and level >= MIN_LEVEL_DN
        else None
    )
    groups, deferred = _paired(crossings, order, tracer)
    used = {k for members, _ in groups for k in members}
    groups += _lone(crossings, order, used, tracer)
    groups = _pair_untraced(groups, deferred)
    b_x = head.image_centre_x_mm
    b_name = max(order, key=lambda n: head.laser(n).x_mm)
    out = []
    for members, line in groups:
        cs = [crossings[n][i] for n, i in sorted(members, key=lambda k: head.laser(k[0]).x_mm)]
        out.append((_line_of(cs, line, b_x, b_name, edge_break, seam_hint), cs))
    return _hinted_breaks_agree(out) if seam_hint is not None else out


def _hinted_breaks_agree(made: list[LineCrossings]) -> list[LineCrossings]:
    """Lone crossings of two stripes that both read their gaps across the map's direction
    are the one seam seen by each stripe. Where their two breaks cannot be one groove
    crossed at that angle (:func:`_breaks_match`: the pairing refused them) one of them
    holds more than the seam's groove (a corner's vertex on its stripe, with both legs'
    grooves and the wedge between them; the seam's end) or is a dropout's, and both gaps
    are withheld (:data:`~seamtrack.vision.seam_turns.DISAGREE`), as on a line the stripes
    alone made."""
    hinted = [k for k, (sl, cs) in enumerate(made) if sl.gap_theta is not None and len(cs) == 1]
    bad: set[int] = set()
    for i, j in itertools.combinations(hinted, 2):
        ci, cj = made[i][1][0], made[j][1][0]
        if ci.stripe != cj.stripe and not _breaks_match(ci, cj):
            bad.update((i, j))
    out = list(made)
    for k in bad:
        sl, cs = out[k]
        withheld = tuple(withheld_gap(c, DISAGREE) if c.gap_mm is not None else c for c in sl.crossings)
        out[k] = (replace(sl, crossings=withheld, gap_theta=None, gap_theta_u=math.nan), cs)
    return out


def _pair_score(c1: StripeCrossing, c2: StripeCrossing) -> float | None:
    """How well two crossings on neighbouring stripes make one line (lower is
    better: their offset along the stripes and their breaks' mismatch), or None
    where they cannot."""
    dx = c2.x_mm - c1.x_mm
    dy = c2.y_mm - c1.y_mm
    if not abs(dy) <= abs(dx) / math.tan(_MIN_PAIR_THETA):
        return None
    sin_pair = abs(dx) / math.hypot(dx, dy)
    if sin_pair < math.sin(_SHALLOW_PAIR_THETA) and not all(
        _PAIR_GAP_MM[0] <= c.width_along_mm * sin_pair <= _PAIR_GAP_MM[1] for c in (c1, c2)
    ):
        return None
    wdiff = abs(c1.width_along_mm - c2.width_along_mm) / max(c1.width_along_mm, c2.width_along_mm)
    return abs(dy) + 5.0 * wdiff


def _breaks_match(c1: StripeCrossing, c2: StripeCrossing) -> bool:
    """Whether two breaks on neighbouring stripes can be one groove crossed at the
    angle of the line between them, where no dark line confirms it (the stripes alone):
    a groove of gap g crosses a stripe at theta over g / sin(theta), the same on both
    stripes 5 mm apart (:data:`_WIDTHS_AGREE_SIGMAS`). A speckle dropout paired with a
    groove's break, or with another dropout, seldom is: its break is a few tenths of a
    mm long whatever the angle, and the pair's angle is where the two happen to lie."""
    dx, dy = c2.x_mm - c1.x_mm, c2.y_mm - c1.y_mm
    sin_pair = abs(dx) / math.hypot(dx, dy)
    if sin_pair < math.sin(_SHALLOW_PAIR_THETA):
        return True  # a shallow pair: its breaks' lengths were judged by _pair_score
    w1, w2 = c1.width_along_mm, c2.width_along_mm
    if min(w1, w2) * sin_pair < _PAIR_GAP_MM[0]:
        return False
    u = math.hypot(math.hypot(*c1.quality.edge_u_mm), math.hypot(*c2.quality.edge_u_mm))
    if not math.isfinite(u):
        return True  # the edges' scatter not known: the widths cannot be weighed
    # GAP_CHANGE_MM is the gap's change over 5 mm of seam; the two crossings lie
    # 5 / sin(theta) apart along it, and a gap's change shows along the stripe / sin(theta)
    return abs(w1 - w2) <= _WIDTHS_AGREE_SIGMAS * u + GAP_CHANGE_MM / sin_pair**2


def _paired(
    crossings: dict[str, list[StripeCrossing]], order: list[str], tracer: _Tracer | None
) -> tuple[list[_Group], list[_Candidate]]:
    """Pairs of crossings on neighbouring stripes, nearest first, each confirmed by
    the dark line traced from one through the other where there is ambient light;
    where there is none, cheapest first by the pair's cost (:func:`_cheapest_first`).
    Returns the pairs as groups, and the candidate pairs no dark line confirmed
    (deferred)."""
    cands: list[tuple[float, _Candidate]] = []  # (the pair's score, the candidate unconfirmed)
    for s1, s2 in itertools.pairwise(order):
        for i, c1 in enumerate(crossings[s1]):
            for j, c2 in enumerate(crossings[s2]):
                score = _pair_score(c1, c2)
                if score is not None and (tracer is not None or _breaks_match(c1, c2)):
                    dim = _DIM_BREAK_MM * sum(not _groove_like(c) for c in (c1, c2))
                    cands.append((score, (score + dim, (s1, i), (s2, j))))
    if tracer is None:
        return [([k1, k2], None) for k1, k2 in _cheapest_first([u for _, u in cands])], []
    cands.sort(key=lambda t: t[0])
    used: set[_Key] = set()
    groups: list[_Group] = []
    deferred = []
    for _, cand in cands:
        _, k1, k2 = cand
        if k1 in used or k2 in used:
            continue
        c1, c2 = crossings[k1[0]][k1[1]], crossings[k2[0]][k2[1]]
        line = tracer.along(c1, c2.pixel - c1.pixel)
        if line is None or not (_on_line(line, c1) and _on_line(line, c2)):
            if _breaks_match(c1, c2):
                deferred.append(cand)  # the stripes alone may pair it, if nothing else takes them
            continue  # not confirmed: left to the per-crossing search
        used.update((k1, k2))
        groups.append(([k1, k2], line))
    return groups, deferred


def _cheapest_first(cands: Sequence[_Candidate]) -> list[tuple[_Key, _Key]]:
    """The candidate pairs (cost, key on one stripe, key on its neighbour: the pair's
    score and :data:`_DIM_BREAK_MM` for each break dimmer than a groove makes it)
    taken cheapest first, each crossing in one pair.

    Where no dark line confirms a pair, the stripes' breaks alone say which go
    together. By the pair score alone a speckle dropout lying level with a groove's
    break on the other stripe takes it, and the seam becomes two wrong lines
    (single read as double); a break as dark as a groove makes it is the likelier
    partner by a couple of mm of offset. (Pairing for the least total cost instead
    takes as many pairs as it can, a dropout's with a groove's among them:
    bench_vision's stripes-alone flush p95 0.044 -> 0.062 mm.)"""
    out: list[tuple[_Key, _Key]] = []
    used: set[_Key] = set()
    for _, k1, k2 in sorted(cands, key=lambda t: t[0]):
        if k1 not in used and k2 not in used:
            out.append((k1, k2))
            used.update((k1, k2))
    return out


def _lone(
    crossings: dict[str, list[StripeCrossing]], order: list[str], used: set[_Key], tracer: _Tracer | None
) -> list[_Group]:
    """The crossings not yet in a line (``used``, updated): each its own dark line by a
    fan search, picking up the other stripes' crossings that lie on it."""
    all_c = [(n, i) for n in order for i in range(len(crossings[n]))]
    groups: list[_Group] = []
    for key in all_c:
        if key in used:
            continue
        line = tracer.own_line(crossings[key[0]][key[1]]) if tracer is not None else None
        members = [key]
        used.add(key)
        if line is not None:
            for other in all_c:
                if other in used or other[0] == key[0]:
                    continue
                if _on_line(line, crossings[other[0]][other[1]]):
                    members.append(other)
                    used.add(other)
        groups.append((members, line))
    return groups


def _pair_untraced(groups: list[_Group], deferred: list[_Candidate]) -> list[_Group]:
    """Crossings no dark line was traced from (the ambient light too faint or too
    uneven there) paired up as the stripes alone would pair them (:func:`_cheapest_first`)."""
    groups = list(groups)
    alone = {g[0][0]: i for i, g in enumerate(groups) if g[1] is None and len(g[0]) == 1}
    drop = set()
    for k1, k2 in _cheapest_first([d for d in deferred if d[1] in alone and d[2] in alone]):
        groups[alone[k1]] = ([k1, k2], None)
        drop.add(alone[k2])
    return [g for i, g in enumerate(groups) if i not in drop]


def _offsets(point: np.ndarray, direction: np.ndarray, b_x: float) -> tuple[float | None, float | None]:
    """The lateral offsets at x = b_x and at O of the line through ``point`` along
    ``direction`` (None for a line parallel to the stripes)."""
    s = direction[0]
    if not abs(s) > 1e-6:
        return None, None
    return (
        float(point[1] + (b_x - point[0]) * direction[1] / s),
        float(point[1] + (0.0 - point[0]) * direction[1] / s),
    )


def _line_of(
    cs: list[StripeCrossing],
    line: AmbientLine | None,
    b_x: float,
    b_name: str,
    edge_break: EdgeBreak = SHARP,
    seam_hint: SeamHint | None = None,
) -> SeamLine:
    """One SeamLine from its crossings (in stripe order) and its traced dark line, if any.
    A lone crossing with no direction of its own that lies on the line ``seam_hint``
    expects has its gap read across the hint's direction (:func:`_hinted`)."""
    pts = np.array([c.point[:2] for c in cs])
    direction = None
    theta_src = "none"
    if line is not None and line.length_mm >= _MIN_AMBIENT_LENGTH_MM:
        # the seam's direction where it crosses the image-centre stripe (or the nearest)
        ref = min(cs, key=lambda c: abs(c.x_mm - b_x))
        direction = line.tangent_at(ref.point[:2])
        theta_src = "ambient"
    elif len(cs) >= 2:
        d = pts[-1] - pts[0]
        direction = d / np.linalg.norm(d)
        if direction[0] < 0:
            direction = -direction
        theta_src = "stripes"
    theta_u = (
        _stripes_theta_u(cs[0], cs[-1], direction) if theta_src == "stripes" and direction is not None else math.nan
    )
    centre = pts.mean(axis=0)
    theta: float | None
    if direction is not None:
        theta = math.atan2(direction[0], direction[1])
        off_b, off_o = _offsets(centre, direction, b_x)
        off_src = "stripes" if off_b is not None else "none"
    else:
        theta, off_o = None, None
        on_b = [c for c in cs if c.stripe == b_name]
        off_b = on_b[0].y_mm if on_b else None
        off_src = "stripe" if on_b else "none"
        if on_b:
            centre = on_b[0].point[:2]
    flushes, flush_u, flush_tu = _line_flushes(cs)
    hint = _hinted(cs, seam_hint) if direction is None else None
    gaps = [
        _combined_gap(c, direction, line if theta_src == "ambient" else None, edge_break)
        if direction is not None
        else _map_direction_gap(c, hint, edge_break)
        if hint is not None
        else (None, math.nan, math.nan, NO_DIRECTION_NO_GAP)
        for c in cs
    ]
    # the hint where a gap was read across it, and the direction a stripe-only gap was read
    # across (the line's own, or the map's)
    read_on = hint if hint is not None and any(src == MAP_DIRECTION_GAP for *_, src in gaps) else None
    across = direction if direction is not None else (read_on.direction if read_on is not None else None)
    crossing_out = tuple(
        Crossing(
            stripe=c.stripe,
            x_mm=c.x_mm,
            y_mm=c.y_mm,
            z_mm=c.z_mm,
            gap_mm=g,
            flush_mm=f,
            width_along_mm=c.width_along_mm,
            quality=replace(
                _shallow_quality(c.quality, direction),
                gap_u_mm=gu,
                gap_phase_u_mm=gp,
                gap_per_rad_mm=_gap_per_rad(c, across) if g is not None and src in _STRIPE_ONLY else math.nan,
                flush_u_mm=c.quality.flush_u_mm if math.isnan(flush_u) else flush_u,
                flush_texture_u_mm=c.quality.flush_texture_u_mm if math.isnan(flush_u) else flush_tu,
            ),
            pixel=(float(c.pixel[0]), float(c.pixel[1])),
            gap_source=src,
        )
        for c, f, (g, gu, gp, src) in zip(cs, flushes, gaps, strict=True)
    )
    return SeamLine(
        theta,
        off_b,
        off_o,
        (float(centre[0]), float(centre[1])),
        crossing_out,
        theta_src,
        off_src,
        b_x,
        line,
        _ends(line) if theta_src == "ambient" else (None, None),
        theta_u,
        read_on.theta if read_on is not None else None,
        read_on.theta_u if read_on is not None else math.nan,
    )


# the gap sources read from the stripe's edges alone, across a direction
_STRIPE_ONLY = ("stripe", MAP_DIRECTION_GAP)


def _gap_per_rad(c: StripeCrossing, direction: np.ndarray | None) -> float:
    """How far (mm) the stripe's gap across ``direction`` moves per radian that direction
    turns: the gap is the edges' vector on the seam's normal, which turns with the
    direction, so it moves by that vector's component along the direction (the stripe's
    length times cos(theta) where the edges lie square along it; their heights on the
    inclined sheet shift them along x too). NaN without a direction."""
    if direction is None:
        return math.nan
    d = np.asarray(direction, dtype=float)
    d = d / float(np.linalg.norm(d))
    return abs(float((c.edge_left[:2] - c.edge_right[:2]) @ d))


def _hinted(cs: list[StripeCrossing], seam_hint: SeamHint | None) -> SeamHint | None:
    """The hint, where a line with no direction of its own is one crossing that lies on
    the line the map expects (within :data:`_HINT_MM` across it); else None."""
    if seam_hint is None or len(cs) != 1:
        return None
    return seam_hint if seam_hint.distance_mm(cs[0].x_mm, cs[0].y_mm) <= _HINT_MM else None


def _map_direction_gap(
    c: StripeCrossing, hint: SeamHint, edge_break: EdgeBreak
) -> tuple[float | None, float, float, str]:
    """A lone crossing's gap from its stripe's edges across the direction the map expects
    (the stripe's reading of :func:`_combined_gap`, no dark line): as a line's own
    direction would give it, withheld likewise at a shallow crossing."""
    g, gu, gp, src = _combined_gap(c, hint.direction, None, edge_break)
    return (g, gu, gp, MAP_DIRECTION_GAP) if g is not None and src == "stripe" else (g, gu, gp, src)


def _stripes_theta_u(first: StripeCrossing, last: StripeCrossing, direction: np.ndarray) -> float:
    """The standard uncertainty (rad) of the direction through two stripes' crossings.

    Each crossing lies at its gap's centre, the mean of its two edges, so its
    place along the stripe is uncertain by half the edges' uncertainties in
    quadrature; what of that lies across the line (the stripe runs along y, so
    a share ``|direction[0]|``) tips the line by that over the two crossings'
    distance. NaN where an edge's uncertainty is not known.
    """
    span = float(np.hypot(last.point[0] - first.point[0], last.point[1] - first.point[1]))
    across = abs(float(direction[0]))
    u = [0.5 * math.hypot(*c.quality.edge_u_mm) * across for c in (first, last)]
    if span <= 0 or not all(math.isfinite(x) for x in u):
        return math.nan
    return math.hypot(*u) / span


def _combined_gap(
    c: StripeCrossing, direction: np.ndarray, line: AmbientLine | None, edge_break: EdgeBreak
) -> tuple[float | None, float, float, str]:
    """The gap at crossing ``c``: the stripe's reading (its edges, across the seam of
    ``direction``) and, where the seam's dark line was traced, the ambient image's
    (the line's width at the crossing, less the declared edge break's optical
    offset on each side over the line's contrast: its edges lie half way to a
    floor the hangar's light reaches, :meth:`EdgeBreak.optical_offset_on_step_mm`),
    weighted by the inverse of their variances.

    The weights are the readings' uncertainties: the ambient reading's is its
    stations' standard error and the pixels' phase against its edges (shared by
    the stations: :attr:`AmbientLine.width_phase_u_mm`), the stripe's its edges'
    localisation across the seam and the phase against them. Both readings are corrected by the same
    declared edge break, so the declared model shifts the gap and nothing
    else. (A doubt the weights leave out: a broken edge returns cos(alpha) of
    light from straight above, the laser's and the hangar's overhead lights',
    as the correction takes it, but (1 + cos(alpha)) / 2 under a uniformly
    bright sky; there the ambient reading would be wide by one optical offset,
    0.02 mm for a R0.1 round.) Where the two readings disagree beyond
    :data:`_GAP_AGREE_SIGMAS` the ambient one is kept alone.

    Where no dark-line station lies within :data:`_AMBIENT_GAP_HALF_MM` of the
    crossing, the window reaches :data:`_AMBIENT_GAP_WIDE_HALF_MM` or 6 mm / sin θ,
    whichever is longer (at most :data:`_AMBIENT_GAP_MAX_HALF_MM`).

    Below :data:`_FULL_QUALITY_THETA` the stripe's reading is biased (its edges
    smeared along the groove: -0.33 mm at 10° under ``harsh``, -0.17 at 20°,
    ``benchmarks/bench_shallow_gap.py``) by more than its uncertainty says; where
    no dark line's stations reach such a crossing (no ambient light, or the trace
    stops short of it) the gap is withheld (None, source
    :data:`SHALLOW_NO_GAP`) rather than reported with that bias unstated.

    Returns the gap (None: withheld), its Type A standard uncertainty across the
    seam where the ambient image took part (NaN: the stripe's reading alone, whose
    Type A the uncertainty budget takes from the edges), the part of its uncertainty
    the pixels' phase against both readings' edges leaves (NaN where none, or
    unknown; on the stripe's reading alone the budget leaves it out, a tenth of
    its edges' own under speckle), and its source (``Crossing.gap_source``:
    ``"stripe"``, ``"ambient"``, ``"stripe+ambient"`` or why none). The
    combination's are those of a weighted mean of two independent readings,
    each with the uncertainty the budget gives it (the stripe's from
    ``CrossingQuality.edge_u_mm`` where known), whatever the weights.
    """
    g_s = gap_across(c, direction, edge_break)
    sin_t = abs(float(direction[0])) / max(float(np.hypot(*direction)), 1e-12)
    shallow = sin_t < math.sin(_FULL_QUALITY_THETA)
    near = line.width_near(c.point[:2], _AMBIENT_GAP_HALF_MM) if line is not None else None
    if near is None and line is not None:
        # no stations within 6 mm: a seam crossing the stripe at a slant runs under
        # its light for ~1/sin(theta) times the light's reach across the stripe
        # (below ~35 degrees that hides the 6 mm), or a mark or a scratch touching the
        # groove there had its stations rejected (and may mislead the stripe's edges
        # too): the window reaches further along the line for its stations
        half = max(_AMBIENT_GAP_HALF_MM / max(sin_t, 1e-3), _AMBIENT_GAP_WIDE_HALF_MM)
        near = line.width_near(c.point[:2], min(half, _AMBIENT_GAP_MAX_HALF_MM))
    if near is None or line is None:
        return (None, math.nan, math.nan, SHALLOW_NO_GAP) if shallow else (g_s, math.nan, math.nan, "stripe")
    width, se, _n = near
    # the dark line's edges lie half way between the skin's level and its floor's, which
    # the hangar's light reaches: the break's missing light is counted on that step
    g_a = width - 2.0 * edge_break.optical_offset_on_step_mm(line.contrast)
    s_a = max(se, 1e-4)
    p_a = line.width_phase_u_mm if math.isfinite(line.width_phase_u_mm) else 0.0
    t_a = math.hypot(s_a, p_a)
    # the stripe's width uncertainty along the stripe, projected across the seam: its
    # edges' localisation and the pixels' phase against them
    s_s = c.width_sigma_mm * sin_t
    p_s = c.width_phase_u_mm * sin_t if math.isfinite(c.width_phase_u_mm) else 0.0
    t_s = math.hypot(s_s, p_s)
    # a shallow crossing's stripe reading is not weighed: its edges are smeared over
    # 1/sin(theta) of the groove's width, and the edges' rows (their heights on the
    # sheet, which move them across the stripe) enter the gap by cos(theta), a part
    # its uncertainty (along the stripe, times sin(theta)) does not state
    if shallow or not math.isfinite(s_s) or abs(g_s - g_a) > _GAP_AGREE_SIGMAS * math.hypot(t_s, t_a):
        return g_a, s_a, p_a if p_a > 0 else math.nan, "ambient"
    w_a, w_s = 1.0 / (t_a * t_a), 1.0 / max(t_s * t_s, 1e-12)
    u_edges = math.hypot(*c.quality.edge_u_mm) * sin_t
    u_s = u_edges if math.isfinite(u_edges) else s_s
    u = math.hypot(w_a * s_a, w_s * u_s) / (w_a + w_s)
    phase = math.hypot(w_a * p_a, w_s * p_s) / (w_a + w_s)
    return (w_a * g_a + w_s * g_s) / (w_a + w_s), u, phase if phase > 0 else math.nan, "stripe+ambient"


def _line_flushes(cs: list[StripeCrossing]) -> tuple[list[float], float, float]:
    """Each crossing's flush: a line crossed once by each of two or more stripes
    gets one flush for all, its stripes' fits weighted by the inverse of their
    variances (:attr:`StripeCrossing.flush_sigma_mm`); otherwise each its own.

    With the combined flush's standard uncertainty (that of a weighted mean of
    independent fits, each with its ``CrossingQuality.flush_u_mm``; NaN where
    none was combined or a fit's is unknown), and likewise its part from the
    ambient texture under the stripes (``CrossingQuality.flush_texture_u_mm``: the
    stripes read skin 5 mm apart, their textures independent)."""
    own = [c.flush_mm for c in cs]
    if len(cs) < 2 or len({c.stripe for c in cs}) != len(cs):
        return own, math.nan, math.nan
    w = np.array([1.0 / max(c.flush_sigma_mm, 1e-6) ** 2 for c in cs])
    if not np.all(np.isfinite(w)):
        return own, math.nan, math.nan
    f = float(w @ np.array(own) / w.sum())
    u_each = np.array([c.quality.flush_u_mm for c in cs])
    u = float(np.sqrt(np.sum((w * u_each) ** 2)) / w.sum())
    # a stripe whose texture term is not known (no clean row beside it) takes the
    # others': the same paint under the same light
    t_each = np.array([c.quality.flush_texture_u_mm for c in cs])
    known = np.isfinite(t_each)
    t_each = np.where(known, t_each, float(t_each[known].mean()) if known.any() else math.nan)
    t = float(np.sqrt(np.sum((w * t_each) ** 2)) / w.sum()) if known.any() else math.nan
    return [f] * len(cs), u, t


def _shallow_quality(q: CrossingQuality, direction: np.ndarray | None) -> CrossingQuality:
    if direction is None:
        return q
    sin_t = abs(float(direction[0]))
    if sin_t >= math.sin(_FULL_QUALITY_THETA):
        return q
    return replace(q, score=float(q.score * sin_t / math.sin(_FULL_QUALITY_THETA)))


def _on_line(line: AmbientLine, c: StripeCrossing) -> bool:
    """A crossing lies on a traced dark line (within the gap centres' scatter)."""
    n = np.array([-line.direction[1], line.direction[0]])
    return abs(float((c.point[:2] - line.point) @ n)) <= _ON_LINE_MM + 3.0 * line.rms_mm


_End = tuple[float, float] | None


def _ends(line: AmbientLine | None) -> tuple[_End, _End]:
    if line is None:
        return (None, None)
    rear, forward = (None if e is None else (float(e[0]), float(e[1])) for e in line.ends)
    return rear, forward


def ambient_only_lines(
    image32: np.ndarray,
    head: SensorHead,
    profiles: Sequence[Profile],
    made: list[LineCrossings],
    level: float,
    edge_break: EdgeBreak = SHARP,
    seam_hint: SeamHint | None = None,
) -> tuple[list[LineCrossings], list[SeamLine]]:
    """The dark lines of the ambient image not yet traced from a crossing.

    A line that passes through the crossings of a line whose direction came
    from no dark line of its own (its trace failed) gives that line its
    direction; the others are returned as SeamLines without crossings,
    longest first. Returns (made, ambient_only).
    """
    zs = np.concatenate([p.points[p.lit, 2][::8] for p in profiles if p.n_lit])
    z = median(zs) if len(zs) else 0.0  # the skin's height under the patch
    known = [sl.ambient for sl, _ in made if isinstance(sl.ambient, AmbientLine)]
    b_x = head.image_centre_x_mm
    b_name = max(head.laser_names, key=lambda n: head.laser(n).x_mm)
    made = list(made)
    out: list[tuple[AmbientLine, SeamLine]] = []
    for line in find_dark_lines(image32, head, level=level, stripe_rows=stripe_rows(profiles), z_mm=z, known=known):
        k = next(
            (
                k
                for k, (sl, cs) in enumerate(made)
                if sl.theta_source != "ambient" and all(_on_line(line, c) for c in cs)
            ),
            None,
        )
        if k is not None and not stops_at_both_ends(_ambient_only_line(line, b_x)):
            cs = made[k][1]
            made[k] = (_line_of(cs, line, b_x, b_name, edge_break, seam_hint), cs)
            continue
        if _runs_through_a_stripe(line, head, z):
            continue  # seen on both sides of a lit stripe that shows no break: a mark, not a gap
        if line.ends[0] is not None and line.ends[1] is not None:
            # a seam does not stop in the open skin at both ends: a leg no stripe
            # crosses runs out of sight at one end at least (the frame's edge, under
            # a stripe) and meets its corner at the other; a dark line that stops
            # at both ends inside the image is a mark (marker ink, a scratch)
            continue
        out.append((line, _ambient_only_line(line, b_x)))
    out.sort(key=lambda t: -t[0].length_mm)
    return made, [sl for _, sl in out]


def _ambient_only_line(line: AmbientLine, b_x: float) -> SeamLine:
    """A seam line no stripe crosses, from its traced dark line alone."""
    d = line.direction  # the fitted line itself: point, direction and extent agree
    theta = math.atan2(d[0], d[1])
    p = line.point
    off_b, off_o = _offsets(p, d, b_x)
    return SeamLine(
        theta,
        off_b,
        off_o,
        (float(p[0]), float(p[1])),
        (),
        "ambient",
        "ambient" if off_b is not None else "none",
        b_x,
        line,
        _ends(line),
    )


def _runs_through_a_stripe(line: AmbientLine, head: SensorHead, z_mm: float) -> bool:
    x = line.points[:, 0]
    for las in head.lasers:
        xs = las.x_mm - z_mm * math.tan(las.tilt)
        if x.min() < xs - _THROUGH_MM and x.max() > xs + _THROUGH_MM:
            return True
    return False


def unconfirmed(
    image32: np.ndarray, head: SensorHead, profiles: Sequence[Profile], crossed: Sequence[SeamLine], line: SeamLine
) -> bool:
    """Whether what the frame shows of a line only the ambient image shows speaks
    against its being a seam: it runs up to a stripe that shows no groove there
    (:func:`meets_a_stripe_unbroken`), it stops at a crossed seam in the middle of
    that seam's run (:func:`meets_a_seam_midrun`), or it ends in view with no other
    dark line leaving its end (:func:`ends_alone`)."""
    return (
        meets_a_stripe_unbroken(line, head, profiles, crossed)
        or meets_a_seam_midrun(line, crossed)
        or ends_alone(image32, head, profiles, line)
    )


def ends_alone(image32: np.ndarray, head: SensorHead, profiles: Sequence[Profile], line: SeamLine) -> bool:
    """Whether a line seen to end in view has no other dark line leaving its end. A
    seam's leg ends in view only at a corner, where the next leg leaves it, in view
    too (though the ambient search may not have traced it: its run beside the
    corner, or under the stripes' rows); a mark ends in the open paint. Rays from
    the end are searched for a dark line in every direction but back along the line
    itself (:func:`~seamtrack.vision.ambient_trace.ray_darkness`)."""
    return any(_end_alone(image32, head, profiles, line, k) for k in (0, 1))


def stops_at_both_ends(line: SeamLine) -> bool:
    """Whether the ambient image shows a line's dark line stop inside the image at
    both ends. A seam is the cut between two panels, its legs hundreds of mm long:
    where the stripes cross one, it runs on out of the frame at one end at least
    (the frame is ~37 mm along the robot), and a visible end is a corner into the
    next leg. A marker line or a scratch is a few tens of mm long and stops in the
    open paint at both ends. (Whether another dark line leaves an end tells little
    here: a mark may end near the seam or a scratch, and at a corner the next
    leg's dark line is often not found from the end, beside the corner or under
    the stripes' rows.) Clutter across a seam can cut its trace short too, so the
    caller keeps a line whose breaks show a groove (:func:`shows_a_groove`) whatever
    its trace."""
    return line.theta_source == "ambient" and all(e is not None for e in line.ends)


def _end_alone(image32: np.ndarray, head: SensorHead, profiles: Sequence[Profile], line: SeamLine, k: int) -> bool:
    """Whether the line's end ``k`` (0 rear, 1 forward) is seen in view with no other
    dark line leaving it (see :func:`ends_alone`)."""
    amb = line.ambient
    e = line.ends[k]
    if e is None or not isinstance(amb, AmbientLine) or line.direction is None:
        return False
    far = np.array(line.extent[1 - k] if line.extent is not None else e, dtype=float)
    return not _leaves(image32, head, profiles, amb, np.asarray(e, float), far, _skin_z(profiles))


def meets_a_seam_midrun(line: SeamLine, crossed: Sequence[SeamLine]) -> bool:
    """Whether a line only the ambient image shows stops at a seam the stripes cross
    where that seam runs on past it both ways. Two legs of a seam meet at a corner,
    where each of them stops; a dark line that comes up to a seam mid-run and stops
    there (a mark drawn up to the seam, a scratch) is no leg of it. A real branch (a
    T-joint) is read once the stripes cross it."""
    ext = line.extent
    if ext is None:
        return False
    for c in crossed:
        d, ce = c.direction, c.extent
        if d is None or ce is None:
            continue
        a, b = np.array(ce[0], float), np.array(ce[1], float)
        n = np.array([-d[1], d[0]])
        for e in np.array(ext, dtype=float):
            t = float((e - a) @ d)
            # the seam runs on past the meeting point where it is seen to, or where it
            # runs out of view without an end seen
            on_rear = t >= _MEETS_MIDRUN_MM or (c.ends[0] is None and t >= 0.0)
            on_fwd = t <= float((b - a) @ d) - _MEETS_MIDRUN_MM or (c.ends[1] is None and t <= float((b - a) @ d))
            if abs(float((e - a) @ n)) <= _MEETS_MIDRUN_MM and on_rear and on_fwd:
                return True
    return False


def ends_at_a_line(end: np.ndarray, line: SeamLine, others: Sequence[SeamLine]) -> bool:
    """Whether a line's seen ``end`` (skin x, y) lies within :data:`_CORNER_HIDDEN_MM` of
    an end of another line's seen stretch: two legs meeting at a corner each stop near
    it (a line that stops beside another one mid-run, or runs along it, is no leg)."""
    for c in others:
        ce = c.extent
        if c is line or ce is None:
            continue
        if min(float(np.hypot(*(np.asarray(e, float) - end))) for e in ce) <= _CORNER_HIDDEN_MM:
            return True
    return False


def meets_a_stripe_unbroken(
    line: SeamLine, head: SensorHead, profiles: Sequence[Profile], crossed: Sequence[SeamLine]
) -> bool:
    """Whether a line only the ambient image shows runs up to a lit stripe that shows no
    crossing where the line meets it. A seam reaching a stripe breaks it (the sheet
    falls into the groove); a dark line that stops at the stripe's rows and leaves it
    unbroken, or dimmed without depth (a refused reflectance dip), is a mark on the
    paint (marker ink, a scratch), seen in the ambient image alone.

    ``crossed`` are the frame's lines the stripes cross; ``profiles`` the stripes'.
    """
    return bool(_unbroken_meetings(line, head, profiles, crossed))


def stops_at_an_unbroken_stripe(
    image32: np.ndarray,
    head: SensorHead,
    profiles: Sequence[Profile],
    line: SeamLine,
    crossed: Sequence[SeamLine],
    lines: Sequence[SeamLine],
) -> bool:
    """Whether a line's dark line runs up to a lit stripe, leaves it unbroken
    (:func:`meets_a_stripe_unbroken`, ``crossed`` the frame's lines and breaks) and
    neither turns nor runs on there: no dark line leaves its seen end or the far side
    of the stripe's rows (:func:`_leaves`; the ambient image is traced clear of the
    stripes' rows, so a line seen to stop at a stripe may run on under it), and no other
    of the frame's ``lines`` ends near it (:func:`ends_at_a_line`: a corner's other leg,
    whose own trace stopped short of the stripe too). A seam whose crossing of that
    stripe the stripe's light did not show (a dim break, a corner just past the stripe)
    runs on or turns; a mark drawn up to the stripe does neither."""
    amb = line.ambient
    if not isinstance(amb, AmbientLine):
        return False
    for q, away, z, end in _unbroken_meetings(line, head, profiles, crossed):
        if ends_at_a_line(end, line, lines):
            continue
        if _leaves(image32, head, profiles, amb, end, end - away, z):
            continue
        if _leaves(image32, head, profiles, amb, q, q - away, z, clear_rows=STRIPE_CLEAR_PX):
            continue
        return True
    return False


def _leaves(
    image32: np.ndarray,
    head: SensorHead,
    profiles: Sequence[Profile],
    amb: AmbientLine,
    point: np.ndarray,
    back: np.ndarray,
    z: float,
    *,
    clear_rows: float = 0.0,
) -> bool:
    """Whether a dark line about as dark as ``amb`` leaves ``point`` (skin x, y, at
    height ``z``) in some direction but back towards ``back`` (skin x, y): the rays of
    :func:`ray_darkness`, started ``clear_rows`` image rows and the line's half width on
    along the line's course away from ``back`` (at most twice that along it, for a course
    within 30 deg of the rows; the rays' samples on a stripe's rows are not read anyway).
    The next leg of a corner is a groove as the line is: about as dark against the paint."""
    px = head.project_base(np.array([[point[0], point[1], z], [back[0], back[1], z]]))
    to_back = px[1] - px[0]
    n = float(np.hypot(*to_back))
    if not n > 0:
        return True  # no direction to read along: nothing told
    hw = max(0.5 * amb.width_mm / head_mm_per_px(head), 2.0)
    u = to_back / n
    start = px[0] - u * (clear_rows + hw) / max(abs(float(u[1])), 0.5) if clear_rows > 0 else px[0]
    leaving = min(_LEAVING_RATIO, 1.0 - _LEAVING_CONTRAST * amb.contrast)
    return bool(ray_darkness(image32, start, to_back, stripe_rows(profiles), half_width_px=hw) < leaving)


def _skin_z(profiles: Sequence[Profile]) -> float:
    """The skin's height under the stripes (mm): the median of their lit points' (0 where none is lit)."""
    zs = [p.points[p.lit, 2][::8] for p in profiles if p.n_lit]
    return median(np.concatenate(zs)) if zs else 0.0


def _unbroken_meetings(
    line: SeamLine, head: SensorHead, profiles: Sequence[Profile], crossed: Sequence[SeamLine]
) -> list[tuple[np.ndarray, np.ndarray, float, np.ndarray]]:
    """Where a line's seen stretch runs up to a lit stripe (within :data:`_REACH_MM`)
    that shows no crossing there: (the meeting point on the skin (x, y), the unit
    direction on from it away from the stretch, the skin's height, the stretch's end
    there)."""
    d = line.direction
    ext = line.extent
    if d is None or ext is None:
        return []
    z = _skin_z(profiles)
    ends = np.array(ext, dtype=float)
    out = []
    for p in profiles:
        if not p.n_lit or abs(float(d[0])) < 1e-6:
            continue
        las = head.laser(p.laser)
        xs = las.x_mm - z * math.tan(las.tilt)
        q = ends[0] + (xs - ends[0][0]) / float(d[0]) * d
        near = int(np.argmin(np.abs(ends[:, 0] - xs)))
        if float(abs(ends[near, 0] - xs)) > _REACH_MM:
            continue
        dy = p.points[p.lit, 1] - q[1]
        if not (np.any((dy > 0) & (dy <= _REACH_MM)) and np.any((dy < 0) & (dy >= -_REACH_MM))):
            continue  # the stripe is not lit either side there (its end): it can tell nothing
        own = [c for sl in crossed for c in sl.crossings if c.stripe == p.laser]
        if not any(abs(c.y_mm - float(q[1])) <= _MEETS_CROSSING_MM + 0.5 * c.width_along_mm for c in own):
            away = ends[near] - ends[1 - near]
            norm = float(np.hypot(*away))
            out.append((q, away / norm if norm > 1e-9 else np.asarray(d, float), float(z), ends[near]))
    return out


def head_mm_per_px(head: SensorHead) -> float:
    """The pixel's footprint on the nominal skin (mm), at the image centre."""
    return float(head.T_base_cam.t[2]) / head.camera.fx
