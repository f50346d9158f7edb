"""One camera image plus the sensor calibration -> a :class:`Measurement`.

Stages (each timed in :attr:`Measurement.timing`):

1. ``stripes`` — sub-pixel centres of each laser stripe in its band of rows
   (:mod:`seamtrack.vision.stripes`);
2. ``profiles`` — the centres on their laser sheets, in the base frame
   (:mod:`seamtrack.vision.profile`);
3. ``crossings`` — where each stripe falls into a gap: position, flush,
   edges (:mod:`seamtrack.vision.crossings`);
4. ``lines`` — crossings joined into seam lines (:mod:`seamtrack.vision.lines`),
   their direction followed in the ambient image
   (:mod:`seamtrack.vision.ambient_trace`), θ, offsets, gap; then the dark
   lines of the ambient image that no stripe crosses
   (:mod:`seamtrack.vision.ambient_detect`), and the corners where one line
   stops and another leaves (:mod:`seamtrack.vision.corners`);
5. ``gate`` (timed with ``lines``) — the crossing gate
   (:mod:`seamtrack.vision.gate`): a crossing whose figures no laser
   falling into a real gap can give on this head (outside the height
   window, panels that are no surfaces, a break the ambient light shows
   bright) is refused, into :attr:`Measurement.refused`; only what passes
   counts toward the case and is a reading. Then the gaps no one groove gives
   are withheld (:mod:`seamtrack.vision.seam_turns`: a corner's vertex in the
   break, a stripes-only line's two gaps disagreeing), their flush kept.

The case follows DESIGN.md section 3 and is decided by the STRIPES alone:
``double`` where some stripe crosses two or more seam lines, ``single`` where
some stripe crosses exactly one and none more, ``none`` where no stripe
crosses a seam. In the double case the seams are listed as the reference
method reads them: the more deviated line (the next leg) first; otherwise the
seam nearest the centre line first.

After the lines the stripes cross come the lines only the ambient image shows
(``crossings == ()``, ``theta_source == "ambient"``): a leg ahead of the
stripes (the next leg of a 90° corner runs parallel to them and no stripe
ever crosses it; the next leg of a 100° corner is seen ~10 mm before the
stripes reach it), or the current leg behind them once they have passed a
corner. They never change the case (a ``none`` frame may hold them, and its
``reason`` says so). Each line says where it visibly stops inside the image
(:attr:`SeamLine.ends`, :attr:`SeamLine.end_point`), and where two such ends
meet, :attr:`Measurement.corners` gives the corner: the two lines'
intersection, the incoming and outgoing legs and the turn between them.

Crossings at a shallow angle (down to ~8° from the stripes, as just past a
100° corner) are found too: the break along the stripe is gap / sin θ long
and the dark line darkens the stripe's flanks for millimetres beside it, so
breaks up to 36 mm are accepted and the panels fitted beyond the darkened
flanks; their flush is less certain (spread along the rounded edges) and
their quality score is scaled down by sin θ / sin 30° below 30°.

Conventions (DESIGN.md section 2): base frame, mm and radians; θ is the angle
from the stripes' +y direction to the seam's forward-pointing direction (90°:
aligned; < 90°: the seam heads left); offsets are the seam's lateral
position, positive left; flush is the robot's right panel minus its left one.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from seamtrack.messages.measurement import (
    CASES,
    Case,
    Corner,
    Crossing,
    Measurement,
    SeamHint,
    SeamLine,
    StripeLog,
    Timing,
)
from seamtrack.sensor.model import SensorHead
from seamtrack.uncertainty import attach_uncertainty
from seamtrack.vision.ambient_trace import MIN_LEVEL_DN, ambient_level, ambient_usable
from seamtrack.vision.break_light import holds_the_stripe, lights_the_floor
from seamtrack.vision.calib import VisionGeometry, vision_geometry
from seamtrack.vision.case import case_of, in_case_order
from seamtrack.vision.corners import anchored, find_corners
from seamtrack.vision.crossings import StripeCrossing, find_crossings
from seamtrack.vision.edge_break import SHARP, EdgeBreak
from seamtrack.vision.gate import CrossingGate, apply_gate
from seamtrack.vision.inputs import check_image, check_window, why_no_laser
from seamtrack.vision.lines import (
    ambient_only_lines,
    is_fragment,
    seam_lines,
    shows_a_groove,
    stops_at_an_unbroken_stripe,
    stops_at_both_ends,
    stripe_rows,
    unconfirmed,
)
from seamtrack.vision.profile import Profile, make_profile
from seamtrack.vision.seam_turns import without_gaps_at_turns
from seamtrack.vision.stripes import StripePoints, extract_stripe

# The result types live in seamtrack.messages (every layer reads them); they are
# re-exported here, where they were defined before.
__all__ = ["Crossing", "SeamLine", "Corner", "StripeLog", "Timing", "Measurement", "measure", "CASES"]

_MARK_WHY = "breaks that still hold the stripe at the panels' height: a mark on the paint, no groove"
_STOPS_WHY = "its dark line stops inside the image at both ends and its breaks show no groove: a mark on the paint"
_UNBROKEN_WHY = "its dark line stops at a stripe it leaves unbroken: a mark on the paint, no groove"
_FRAGMENT_WHY = (
    "breaks no darker than a speckle dropout or a mark leaves, their light not below the panels,"
    " and no dark line of their own in the ambient image: no groove"
)


def measure(
    image: np.ndarray,
    head: SensorHead,
    *,
    use_ambient: bool = True,
    z_min_mm: float = -2.5,
    z_max_mm: float = 2.5,
    min_gap_mm: float = 0.15,
    edge_break: EdgeBreak | str = SHARP,
    seam_hint: SeamHint | None = None,
) -> Measurement:
    """Measure the seams one camera image shows.

    Parameters
    ----------
    image : ndarray, shape (H, W), uint8 or uint16
        A raw camera frame, (H, W) as the head's camera.
    head : SensorHead
        The CALIBRATED sensor head.
    use_ambient : bool
        Use the ambient-lit skin (the gap's dark line) for the seams' directions.
        Off, only the stripes are used (a head that filters ambient light out).
    z_min_mm, z_max_mm : float
        Heights of the skin (base frame) the stripes are searched for; the
        window must hold the nominal skin (z = 0), and over all of it each
        stripe must stay in view and clear of its neighbour
        (:func:`seamtrack.sensor.checks.window_problems`). Crossings whose
        panels lie outside it are refused by the gate.
    min_gap_mm : float
        Narrowest break along a stripe taken for a gap (above 0, below 36 mm,
        the widest break taken for one).
    edge_break : EdgeBreak or str
        How the panels' edges are broken, from the part's drawing (or its
        callout, ``"R0.1"``, see :meth:`EdgeBreak.parse`): a model of
        the part the gap is corrected by, to read wall to wall as a feeler
        gauge does (see :class:`~seamtrack.vision.edge_break.EdgeBreak`). Default
        sharp: no correction, the gap between the edges as the light shows them
        (a broken edge reads about 0.2 x its size wider on each side).
    seam_hint : SeamHint, optional
        Where the robot's own map expects the seam in this picture (base frame):
        a lone crossing (one stripe crosses the seam, no dark line gives its
        direction) that lies on that line has its gap read across the map's
        direction (``gap_source`` ``"stripe, across the map's direction"``); the
        picture's own lines, case and directions are as without it.

    Returns
    -------
    Measurement

    Raises
    ------
    TypeError, ValueError
        If ``image`` is not a single-channel integer image of the camera's size,
        ``edge_break`` a callout that is not one, or the height window or
        ``min_gap_mm`` one that cannot be.
    """
    t0 = time.perf_counter()
    if isinstance(edge_break, str):
        edge_break = EdgeBreak.parse(edge_break)
    image = check_image(image, head)
    check_window(head, z_min_mm, z_max_mm, min_gap_mm)
    geo = vision_geometry(head, float(z_min_mm), float(z_max_mm))
    max_value = min(head.camera.max_value, int(np.iinfo(image.dtype).max))
    stripes = _stripes(image, geo, max_value)
    t1 = time.perf_counter()
    profiles = [make_profile(head, sp, band) for sp, band in zip(stripes, geo.bands, strict=True)]
    logs = _stripe_logs(profiles)
    t2 = time.perf_counter()
    crossings = {
        p.laser: find_crossings(image, p, band, head, mm_per_px=geo.mm_per_px, min_gap_mm=min_gap_mm)
        for p, band in zip(profiles, geo.bands, strict=True)
    }
    t3 = time.perf_counter()
    if all(p.n_lit == 0 for p in profiles):
        seen = _Seen("none", reason=why_no_laser(image, max_value))
    else:
        seen = _read_seams(image, head, profiles, crossings, geo.mm_per_px, use_ambient, edge_break, seam_hint)
    m = Measurement(
        seen.case,
        tuple(seen.seams),
        seen.reason,
        logs,
        Timing(),
        seen.level,
        tuple(seen.corners),
        refused=tuple(seen.refused),
        seam_hint=seam_hint,
    )
    # the last stage: only crossings a laser falling into a real gap can give are kept
    m = apply_gate(m, image, head, CrossingGate(float(z_min_mm), float(z_max_mm)), lit_floor=seen.lit_floor)
    # a crossing where the seam turns or stops holds no one gap in its break (after the
    # gate: a line it refused is no other leg)
    m = replace(m, seams=tuple(without_gaps_at_turns(seen.image32, head, seen.stripe_rows, m.seams)))
    # each reading's u and U (docs/uncertainty.md)
    m = attach_uncertainty(m, head, edge_break_mm=edge_break.gap_tolerance_mm)
    t4 = time.perf_counter()
    return replace(m, timing=Timing(t1 - t0, t2 - t1, t3 - t2, t4 - t3, t4 - t0))


def _stripes(image: np.ndarray, geo: VisionGeometry, max_value: int) -> list[StripePoints]:
    """Each laser's sub-pixel stripe centres in its band."""
    # a laser peak must stand clear of the shot noise of a bright ambient pixel
    # (~sqrt of its electrons) and of quantisation: 4 % of full scale
    min_peak = 0.04 * max_value
    return [extract_stripe(image, band, max_value=max_value, min_peak=min_peak, read_noise=1.0) for band in geo.bands]


def _stripe_logs(profiles: Sequence[Profile]) -> tuple[StripeLog, ...]:
    return tuple(
        StripeLog(p.laser, np.column_stack([p.stripe.u[p.lit], p.stripe.v[p.lit]]), p.points[p.lit], p.level)
        for p in profiles
    )


@dataclass(frozen=True)
class _Seen:
    """What a frame shows before the gate: the case, the seam lines in the order the
    case reads them, the corners, the breaks refused as fragments, and why."""

    case: Case
    seams: Sequence[SeamLine] = ()
    reason: str = ""
    level: float = 0.0
    corners: Sequence[Corner] = ()
    refused: Sequence[tuple[Crossing, str]] = ()
    #: the image pixels of the crossings whose break holds light below the panels (a lit floor)
    lit_floor: frozenset[tuple[float, float]] = frozenset()
    #: the ambient image (float32; None: no ambient light, or not used) and the lit
    #: stripes' image rows, for the turns (:mod:`seamtrack.vision.seam_turns`)
    image32: np.ndarray | None = field(default=None, compare=False, repr=False)
    stripe_rows: Sequence[float] = ()


def _read_seams(
    image: np.ndarray,
    head: SensorHead,
    profiles: list[Profile],
    crossings: dict[str, list[StripeCrossing]],
    mm_per_px: float,
    use_ambient: bool,
    edge_break: EdgeBreak,
    seam_hint: SeamHint | None = None,
) -> _Seen:
    """The seam lines, case and corners of a frame whose stripes were found."""
    image32, level = _ambient_image(image) if use_ambient else (None, 0.0)
    made = (
        seam_lines(image32, head, profiles, crossings, level, mm_per_px, edge_break, seam_hint)
        if any(crossings.values())
        else []
    )
    # breaks no dark line of their own confirms (a lone break, or a pair the stripes
    # alone join) are no crossing unless one shows a groove: as dark as only a
    # groove makes it (the stripe's light gone, not dimmed: a leg one stripe alone
    # crosses, near a corner), or holding its light below the panels (a lit floor);
    # a speckle dropout or a mark dims the stripe where it is
    fragments, made = _split(made, is_fragment)
    # a line whose breaks all still hold the stripe at the panels' height is a mark on the
    # paint (ink, a scuff): its light never fell into a groove
    marks, made = _split(made, lambda sl, cs: holds_the_stripe([c.light for c in cs]))
    # ... and so is a line whose dark line stops in the open paint at both ends, its
    # breaks showing no groove (a seam runs on out of the frame or turns at a corner)
    stopped, made = _split(made, lambda sl, cs: stops_at_both_ends(sl) and not shows_a_groove(cs))
    # ... and so is a line whose dark line runs up to a lit stripe it does not cross and
    # stops there, that stripe unbroken where it meets it, no other line there and its
    # breaks showing no groove: a seam reaching a stripe breaks it, or stops at a corner
    lines = [sl for sl, _ in made]
    broken = lines + fragments + marks + stopped
    unbroken: list[SeamLine] = []
    if image32 is not None:
        img32 = image32
        unbroken, made = _split(
            made,
            lambda sl, cs: (
                not shows_a_groove(cs) and stops_at_an_unbroken_stripe(img32, head, profiles, sl, broken, lines)
            ),
        )
    case = case_of([sl for sl, _ in made])
    ambient_only: list[SeamLine] = []
    if image32 is not None and level >= MIN_LEVEL_DN:
        made, ambient_only = ambient_only_lines(image32, head, profiles, made, level, edge_break, seam_hint)
    crossed = in_case_order([sl for sl, _ in made], case)
    seams, corners = find_corners(crossed + ambient_only)
    if image32 is not None:
        img = image32
        seams, corners = anchored(seams, corners, is_mark=lambda s: unconfirmed(img, head, profiles, crossed, s))
    n_frag = sum(len(sl.crossings) for sl in fragments)
    reason = _none_reason(profiles, n_frag, len(seams)) if case == "none" else ""
    # the fragments are kept, with why, as the gate's refusals are (logged, never judged)
    refused = [(c, _FRAGMENT_WHY) for sl in fragments for c in sl.crossings]
    refused += [(c, _MARK_WHY) for sl in marks for c in sl.crossings]
    refused += [(c, _STOPS_WHY) for sl in stopped for c in sl.crossings]
    refused += [(c, _UNBROKEN_WHY) for sl in unbroken for c in sl.crossings]
    lit = frozenset(
        (float(c.pixel[0]), float(c.pixel[1])) for _, cs in made for c in cs if c.light and lights_the_floor(c.light)
    )
    return _Seen(case, seams, reason, level, corners, refused, lit, image32, stripe_rows(profiles))


def _split(
    made: list[tuple[SeamLine, list[StripeCrossing]]], out: Callable[[SeamLine, list[StripeCrossing]], bool]
) -> tuple[list[SeamLine], list[tuple[SeamLine, list[StripeCrossing]]]]:
    """The lines ``out`` takes out of ``made`` (each tested once), and the rest with their crossings."""
    taken: list[SeamLine] = []
    kept: list[tuple[SeamLine, list[StripeCrossing]]] = []
    for sl, cs in made:
        if out(sl, cs):
            taken.append(sl)
        else:
            kept.append((sl, cs))
    return taken, kept


def _ambient_image(image: np.ndarray) -> tuple[np.ndarray | None, float]:
    """The frame as float32 for the ambient search, and its ambient level; (None, 0)
    where there is no ambient light to speak of (a shrouded head, a filter, a dark
    hangar): the image itself says so, and the stripes alone are read."""
    image32 = image.astype(np.float32)
    level = ambient_level(image32)
    if not ambient_usable(image32, level):
        return None, 0.0
    return image32, level


def _none_reason(profiles: Sequence[Profile], n_fragments: int, n_ambient_only: int) -> str:
    lit_frac = sum(p.n_lit for p in profiles) / max(sum(len(p.lit) for p in profiles), 1)
    reason = f"laser stripes found ({lit_frac:.0%} of their length lit) but no stripe crosses a seam"
    if n_fragments:
        reason += (
            f"; {n_fragments} break(s) in the stripes that show no groove (no darker than a speckle"
            " dropout or a mark leaves, no dark line of their own: too broken to read as a crossing)"
        )
    if n_ambient_only:
        reason += f"; {n_ambient_only} seam line(s) seen in the ambient image only"
    return reason
