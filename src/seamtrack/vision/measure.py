"""One camera image plus the sensor calibration -> a :class:`Measurement`.

Stages (each timed in :attr:`Measurement.timing`):

1. ``stripes`` — sub-pixel centres of each laser stripe in its band of rows
   (:mod:`seamtrack.vision.stripes`);
2. ``profiles`` — the centres on their laser sheets, in the base frame
   (:mod:`seamtrack.vision.profile`);
3. ``crossings`` — where each stripe falls into a gap: position, flush,
   edges (:mod:`seamtrack.vision.seam`);
4. ``lines`` — crossings joined into seam lines, their direction followed in
   the ambient image (:mod:`seamtrack.vision.ambient`), θ, offsets, gap; then
   the dark lines of the ambient image that no stripe crosses, and the
   corners where one line stops and another leaves;
5. ``gate`` (timed with ``lines``) — the crossing gate
   (:mod:`seamtrack.vision.gate`): a crossing whose figures no laser
   falling into a real gap can give on this head (outside the height
   window, panels that are no surfaces, a break the ambient light shows
   bright) is refused, into :attr:`Measurement.refused`; only what passes
   counts toward the case and is a reading.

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

import itertools
import math
import time
from dataclasses import replace

import numpy as np

from seamtrack.messages.measurement import CASES, Corner, Crossing, Measurement, SeamLine, StripeLog, Timing
from seamtrack.sensor.checks import window_problems
from seamtrack.sensor.model import SensorHead
from seamtrack.uncertainty import attach_uncertainty
from seamtrack.vision.ambient import (
    AmbientLine,
    ambient_level,
    ambient_usable,
    fan_direction,
    find_dark_lines,
    trace_dark_line,
)
from seamtrack.vision.calib import vision_geometry
from seamtrack.vision.gate import CrossingGate, apply_gate
from seamtrack.vision.profile import Profile, make_profile
from seamtrack.vision.seam import SHARP, CrossingQuality, EdgeBreak, StripeCrossing, _med, find_crossings, gap_across
from seamtrack.vision.stripes import extract_stripe

# The result types live in seamtrack.messages (every layer reads them); they are
# re-exported here, where they were defined before.
__all__ = ["Crossing", "SeamLine", "Corner", "StripeLog", "Timing", "Measurement", "measure", "CASES"]

# Crossings of two stripes are taken for one seam line only if the line
# between them is no flatter than this against the stripes: just past a 100°
# corner the stripes cross the next leg at about 10°, 28 mm apart along them.
_MIN_PAIR_THETA = math.radians(6.0)
# Flatter than this, a pair must also be borne out by the breaks' lengths: a
# gap of g crosses a stripe over g / sin(theta) (g from 0.2 to 3 mm, generously).
_SHALLOW_PAIR_THETA = math.radians(15.0)
_PAIR_GAP_MM = (0.2, 3.0)
# An ambient line belongs to a crossing if it passes this close to it (mm):
# a few times the scatter of gap centres, well under any gap's width.
_ON_LINE_MM = 0.35
# Smallest stretch of seam the ambient line must cover to be trusted for a
# direction (mm): well beyond the stripes' 5 mm.
_MIN_AMBIENT_LENGTH_MM = 8.0


# ---------------------------------------------------------------------------
def _check_image(image, head: SensorHead) -> np.ndarray:
    """The frame as a plain (H, W) array, or a TypeError/ValueError that says what is wrong.

    A masked array is refused unless nothing in it is masked (the vision has no notion of
    missing pixels: it would read the values under the mask); an ``np.matrix`` is read as its
    array; pixel values above the head's bit depth are refused (a camera set to another depth
    than the head file says, or a frame scaled to 16 bits: measuring it would be wrong by that
    scale, silently)."""
    if not isinstance(head, SensorHead):
        raise TypeError(f"head must be a SensorHead (the calibrated sensor head), got {type(head).__name__}")
    if not isinstance(image, np.ndarray):
        raise TypeError(f"image must be a numpy array of shape (H, W), got {type(image).__name__}")
    if isinstance(image, np.ma.MaskedArray):
        if np.ma.getmaskarray(image).any():
            raise ValueError("image is a masked array with masked pixels: the vision cannot leave pixels out; "
                             "pass a plain array (image.filled(0) to blacken them)")
        image = np.ma.getdata(image)
    if type(image) is not np.ndarray:  # np.matrix and other subclasses: their plain array
        image = np.asarray(image).view(np.ndarray)
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.ndim != 2:
        raise ValueError(f"image must be a single-channel (H, W) array, got shape {image.shape}")
    if image.dtype not in (np.uint8, np.uint16):
        raise TypeError(f"image dtype must be uint8 or uint16 (camera pixels), got {image.dtype}")
    cam = head.camera
    if image.shape != (cam.height, cam.width):
        raise ValueError(f"image shape {image.shape} does not match the sensor's camera "
                         f"({cam.height}, {cam.width})")
    if image.dtype == np.uint16 and cam.max_value < 65535:
        top = int(image.max())
        if top > cam.max_value:
            raise ValueError(f"image has pixel values up to {top}, above the head's {cam.bit_depth}-bit camera "
                             f"(at most {cam.max_value}): the camera's bit depth is not the head file's, or the "
                             "frame was scaled")
    return image


# The widest break along a stripe find_crossings takes for a gap (mm).
_MAX_BREAK_MM = 36.0


def _check_window(head: SensorHead, z_min_mm, z_max_mm, min_gap_mm) -> None:
    """ValueError, saying which and why, for a height window or narrowest gap that cannot be."""
    for name, v in (("z_min_mm", z_min_mm), ("z_max_mm", z_max_mm), ("min_gap_mm", min_gap_mm)):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
            raise ValueError(f"{name} must be a finite number, got {v!r}")
    if not z_min_mm <= 0.0 <= z_max_mm or not z_max_mm > z_min_mm:
        raise ValueError(f"the height window z_min_mm..z_max_mm ({z_min_mm:g}..{z_max_mm:g}) must hold the "
                         "nominal skin (z = 0) with z_min_mm < z_max_mm")
    if not 0.0 < min_gap_mm < _MAX_BREAK_MM:
        raise ValueError(f"min_gap_mm must be above 0 and below {_MAX_BREAK_MM:g} mm, got {min_gap_mm!r}")
    problems = window_problems(head, float(z_min_mm), float(z_max_mm), None)
    if problems:
        raise ValueError(f"the height window {z_min_mm:g}..{z_max_mm:g} mm cannot be searched with this head: "
                         f"{problems[0]}")


def measure(image: np.ndarray, head: SensorHead, *, use_ambient: bool = True,
            z_min_mm: float = -2.5, z_max_mm: float = 2.5, min_gap_mm: float = 0.15,
            edge_break: EdgeBreak | str = SHARP) -> Measurement:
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
        gauge does (see :class:`~seamtrack.vision.seam.EdgeBreak`). Default
        sharp: no correction, the gap between the edges as the light shows them
        (a broken edge reads about 0.2 x its size wider on each side).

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
    image = _check_image(image, head)
    _check_window(head, z_min_mm, z_max_mm, min_gap_mm)
    geo = vision_geometry(head, float(z_min_mm), float(z_max_mm))
    cam = head.camera
    max_value = min(cam.max_value, int(np.iinfo(image.dtype).max))
    # a laser peak must stand clear of the shot noise of a bright ambient pixel
    # (~sqrt of its electrons) and of quantisation: 4 % of full scale
    min_peak = 0.04 * max_value
    stripes = [extract_stripe(image, band, max_value=max_value, min_peak=min_peak, read_noise=1.0)
               for band in geo.bands]
    t1 = time.perf_counter()
    profiles = [make_profile(head, sp, band) for sp, band in zip(stripes, geo.bands, strict=True)]
    logs = tuple(StripeLog(p.laser, np.column_stack([p.stripe.u[p.lit], p.stripe.v[p.lit]]),
                           p.points[p.lit], p.level) for p in profiles)
    t2 = time.perf_counter()
    crossings = {p.laser: find_crossings(image, p, band, head, mm_per_px=geo.mm_per_px, min_gap_mm=min_gap_mm)
                 for p, band in zip(profiles, geo.bands, strict=True)}
    t3 = time.perf_counter()

    def done(case, seams, reason="", level=0.0, corners=(), refused=()):
        m = Measurement(case, tuple(seams), reason, logs, Timing(), level, tuple(corners), refused=tuple(refused))
        # the last stage: only crossings a laser falling into a real gap can give are kept
        m = apply_gate(m, image, head, CrossingGate(float(z_min_mm), float(z_max_mm)))
        # each reading's u and U (docs/uncertainty.md)
        m = attach_uncertainty(m, head, edge_break_mm=edge_break.gap_tolerance_mm)
        t4 = time.perf_counter()
        return replace(m, timing=Timing(t1 - t0, t2 - t1, t3 - t2, t4 - t3, t4 - t0))

    if all(p.n_lit == 0 for p in profiles):
        return done("none", (), _why_no_laser(image, max_value))
    image32 = image.astype(np.float32) if use_ambient else None
    level = ambient_level(image32) if use_ambient else 0.0
    if use_ambient and not ambient_usable(image32, level):
        # no ambient light to speak of (a shrouded head, a filter, a dark
        # hangar): the image itself says so, and the stripes alone are read
        use_ambient, image32, level = False, None, 0.0
    made = (_seam_lines(image32, head, profiles, crossings, level, geo.mm_per_px, edge_break)
            if any(crossings.values()) else [])
    # a break with no gap, no angle and no partner on another stripe is no
    # crossing (a speckle dropout, a mark): it never counts toward the case,
    # unless the break is as dark as only a groove makes it (the stripe's light
    # gone, not dimmed: a leg that one stripe alone crosses, near a corner)
    fragments = [sl for sl, cs in made if _fragment(sl, cs)]
    made = [(sl, cs) for sl, cs in made if not _fragment(sl, cs)]
    counts = [0] * len(head.lasers)
    for sl, _ in made:
        for i, name in enumerate(head.laser_names):
            counts[i] += sum(1 for c in sl.crossings if c.stripe == name)
    ambient_only = []
    if use_ambient and level >= 8.0:
        made, ambient_only = _ambient_only_lines(image32, head, profiles, made, level, edge_break)
    seams = [sl for sl, _ in made]
    if max(counts) >= 2:
        case = "double"
        seams.sort(key=lambda s: -abs(s.theta - math.pi / 2) if s.theta is not None else 0.0)
    else:
        case = "single" if max(counts) else "none"
        seams.sort(key=lambda s: abs(s.offset_mm) if s.offset_mm is not None else math.inf)
    seams, corners = _corners(seams + ambient_only)
    reason = ""
    if case == "none":
        lit_frac = sum(p.n_lit for p in profiles) / max(sum(len(p.lit) for p in profiles), 1)
        reason = f"laser stripes found ({lit_frac:.0%} of their length lit) but no stripe crosses a seam"
        if fragments:
            reason += (f"; {len(fragments)} break(s) in a stripe with no gap, angle or partner "
                       "(too broken to read as a crossing)")
        if seams:
            reason += f"; {len(seams)} seam line(s) seen in the ambient image only"
    # the fragments are kept, with why, as the gate's refusals are (logged, never judged)
    why = "a lone break no darker than a speckle dropout or a mark leaves: no angle, gap or partner"
    return done(case, seams, reason, level, corners, [(c, why) for sl in fragments for c in sl.crossings])


# A lone break (no angle, no partner) counts as a crossing only this dark
# (1 - floor / panels): the groove takes the stripe's light wholly (its floor's
# light lands rows away), a speckle dropout or an ink mark leaves a tenth or more.
_LONE_CONTRAST = 0.9


def _fragment(sl: SeamLine, cs: list[StripeCrossing]) -> bool:
    return sl.theta is None and len(cs) == 1 and cs[0].quality.contrast < _LONE_CONTRAST


def _stripe_rows(profiles: list[Profile]) -> list[float]:
    """Median image row of each lit stripe (the rows the ambient search skips)."""
    return [_med(p.stripe.v[p.lit]) for p in profiles if p.n_lit]


def _ambient_only_lines(image32, head: SensorHead, profiles: list[Profile], made: list, level: float,
                        edge_break: EdgeBreak = SHARP):
    """The dark lines of the ambient image not yet traced from a crossing.

    A line that passes through the crossings of a line whose direction came
    from no dark line of its own (its trace failed) gives that line its
    direction; the others are returned as SeamLines without crossings.
    Returns (made, ambient_only).
    """
    zs = np.concatenate([p.points[p.lit, 2][::8] for p in profiles if p.n_lit])
    z = _med(zs) if len(zs) else 0.0  # the skin's height under the patch
    known = [sl.ambient for sl, _ in made if sl.ambient is not None]
    b_x = head.image_centre_x_mm
    b_name = max(head.laser_names, key=lambda n: head.laser(n).x_mm)
    made = list(made)
    out = []
    for line in find_dark_lines(image32, head, level=level, stripe_rows=_stripe_rows(profiles), z_mm=z,
                                known=known):
        k = next((k for k, (sl, cs) in enumerate(made) if sl.theta_source != "ambient"
                  and all(_on_line(line, c) for c in cs)), None)
        if k is not None:
            cs = made[k][1]
            made[k] = (_line_of(cs, line, b_x, b_name, edge_break), cs)
            continue
        if _runs_through_a_stripe(line, head, z):
            continue  # seen on both sides of a lit stripe that shows no break: a mark, not a gap
        if line.ends[0] is not None and line.ends[1] is not None:
            # a seam does not stop in the open skin at both ends: a leg no stripe
            # crosses runs out of sight at one end at least (the frame's edge, under
            # a stripe) and meets its corner at the other; a dark line that stops
            # at both ends inside the image is a mark (marker ink, a scratch)
            continue
        d = line.direction  # the fitted line itself: point, direction and extent agree
        theta = math.atan2(d[0], d[1])
        p = line.point
        off_b = float(p[1] + (b_x - p[0]) * d[1] / d[0]) if abs(d[0]) > 1e-6 else None
        off_o = float(p[1] + (0.0 - p[0]) * d[1] / d[0]) if abs(d[0]) > 1e-6 else None
        out.append(SeamLine(theta, off_b, off_o, (float(p[0]), float(p[1])), (), "ambient",
                            "ambient" if off_b is not None else "none", b_x, line, _ends(line)))
    out.sort(key=lambda s: -s.ambient.length_mm)
    return made, out


# An ambient-only line seen this far (mm) on both sides of a stripe runs
# through it: a gap there would break the stripe (the sheet falls into the
# groove), so a dark line that crosses an unbroken stripe is a mark on the
# paint (marker ink, a scratch), not a seam.
_THROUGH_MM = 1.5


def _runs_through_a_stripe(line: AmbientLine, head: SensorHead, z_mm: float) -> bool:
    x = line.points[:, 0]
    for las in head.lasers:
        xs = las.x_mm - z_mm * math.tan(las.tilt)
        if x.min() < xs - _THROUGH_MM and x.max() > xs + _THROUGH_MM:
            return True
    return False


def _on_line(line: AmbientLine, c: StripeCrossing) -> bool:
    """A crossing lies on a traced dark line (within the gap centres' scatter)."""
    n = np.array([-line.direction[1], line.direction[0]])
    return abs(float((c.point[:2] - line.point) @ n)) <= _ON_LINE_MM + 3.0 * line.rms_mm


def _ends(line: AmbientLine | None) -> tuple:
    if line is None:
        return (None, None)
    return tuple(None if e is None else (float(e[0]), float(e[1])) for e in line.ends)


# Two lines' visible ends this close (mm) are one corner: each run stops about
# the profile's half length (~1.5 mm) plus the other leg's half width short of
# the other leg's centre line.
_CORNER_GAP_MM = 5.0
# ... and the legs must meet at an angle the traced lines can tell apart.
_CORNER_MIN_ANGLE = math.radians(15.0)


def _corners(seams: list[SeamLine]) -> tuple[list[SeamLine], list[Corner]]:
    """Pairs of lines whose visible ends meet: their intersection is the corner
    (the better estimate of both lines' end points, which are set to it)."""
    corners = []
    seams = list(seams)
    used = set()
    for i, a in enumerate(seams):
        for j in range(i + 1, len(seams)):
            b = seams[j]
            if i in used or j in used or a.direction is None or b.direction is None:
                continue
            ea = [e for e in a.ends if e is not None]
            eb = [e for e in b.ends if e is not None]
            if not ea or not eb:
                continue
            da, db = a.direction, b.direction
            cross = float(da[0] * db[1] - da[1] * db[0])
            if abs(cross) < math.sin(_CORNER_MIN_ANGLE):
                continue
            gap, pa, pb = min(((math.dist(p, q), p, q) for p in ea for q in eb), key=lambda g: g[0])
            if gap > _CORNER_GAP_MM:
                continue
            # intersection of the two lines
            pa0, pb0 = np.array(a.point), np.array(b.point)
            t = np.linalg.solve(np.column_stack([da, -db]), pb0 - pa0)
            c = pa0 + t[0] * da
            if min(np.linalg.norm(c - np.array(pa)), np.linalg.norm(c - np.array(pb))) > _CORNER_GAP_MM:
                continue
            inc, out = (i, j) if abs(a.theta - math.pi / 2) <= abs(b.theta - math.pi / 2) else (j, i)
            far_in = _far_end(seams[inc], c)
            far_out = _far_end(seams[out], c)
            if far_in is None or far_out is None:
                continue
            t_in = c - far_in
            t_in /= np.linalg.norm(t_in)
            t_out = far_out - c
            t_out /= np.linalg.norm(t_out)
            turn = math.atan2(t_in[0] * t_out[1] - t_in[1] * t_out[0], float(t_in @ t_out))
            cp = (float(c[0]), float(c[1]))
            for k in (i, j):
                s_k = seams[k]
                ends = list(s_k.ends)
                # the end nearest the corner becomes the corner
                e_idx = min((n for n in (0, 1) if ends[n] is not None), key=lambda n: math.dist(ends[n], cp))
                ends[e_idx] = cp
                seams[k] = replace(s_k, ends=tuple(ends))
            corners.append(Corner(cp, inc, out, (float(t_in[0]), float(t_in[1])),
                                  (float(t_out[0]), float(t_out[1])), float(turn)))
            used.update((i, j))
    return seams, corners


def _far_end(line: SeamLine, corner: np.ndarray) -> np.ndarray | None:
    """The end of the line's seen stretch farther from the corner."""
    ext = line.extent
    if ext is None:
        pts = [np.array([c.x_mm, c.y_mm]) for c in line.crossings]
        if not pts:
            return None
        ext = (pts[0], pts[0])
    far = max((np.array(e) for e in ext), key=lambda e: float(np.linalg.norm(e - corner)))
    return far if np.linalg.norm(far - corner) > 2.0 else None


def _why_no_laser(image: np.ndarray, max_value: int) -> str:
    sub = image[::4, ::4]
    if np.mean(sub >= max_value) > 0.5:
        return "image saturated: no laser stripe can be told from the background"
    if np.median(sub) < 0.01 * max_value and sub.max() < 0.04 * max_value:
        return "image dark: no laser stripe and no ambient light"
    return "no laser stripe found in the bands where the calibration puts them"


# ---------------------------------------------------------------------------
def _seam_lines(image32, head: SensorHead, profiles: list[Profile], crossings: dict[str, list[StripeCrossing]],
                level: float, mm_per_px: float,
                edge_break: EdgeBreak = SHARP) -> list[tuple[SeamLine, list[StripeCrossing]]]:
    """Join crossings of the stripes into seam lines, with directions from the ambient image.
    Returns each line with the crossings it was made of."""
    order = sorted(crossings, key=lambda n: head.laser(n).x_mm)
    stripe_rows = _stripe_rows(profiles)
    b_name = max(order, key=lambda n: head.laser(n).x_mm)
    b_x = head.image_centre_x_mm
    all_c = [(n, i) for n in order for i in range(len(crossings[n]))]
    used: set = set()
    groups: list[tuple[list, AmbientLine | None]] = []
    ambient_ok = image32 is not None and level >= 8.0

    def trace(c: StripeCrossing, direction_px):
        # the dark run's half width across the line: the break along the stripe
        # (the image rows) foreshortened by the line's angle to them
        d = np.asarray(direction_px, float)
        hw = 0.5 * c.width_along_mm / mm_per_px * abs(d[1]) / max(float(np.hypot(*d)), 1e-9)
        return trace_dark_line(image32, head, c.pixel, direction_px, z_mm=c.z_mm, stripe_rows=stripe_rows,
                               half_width_px=max(hw, 2.0), level=level, coarse_first=True)

    on_line = _on_line

    # 1. pairs of crossings on neighbouring stripes, nearest first
    cands = []
    for s1, s2 in itertools.pairwise(order):
        for i, c1 in enumerate(crossings[s1]):
            for j, c2 in enumerate(crossings[s2]):
                dx = c2.x_mm - c1.x_mm
                dy = c2.y_mm - c1.y_mm
                if abs(dy) <= abs(dx) / math.tan(_MIN_PAIR_THETA):
                    sin_pair = abs(dx) / math.hypot(dx, dy)
                    if sin_pair < math.sin(_SHALLOW_PAIR_THETA) and not all(
                            _PAIR_GAP_MM[0] <= c.width_along_mm * sin_pair <= _PAIR_GAP_MM[1] for c in (c1, c2)):
                        continue
                    wdiff = abs(c1.width_along_mm - c2.width_along_mm) / max(c1.width_along_mm, c2.width_along_mm)
                    cands.append((abs(dy) + 5.0 * wdiff, (s1, i), (s2, j)))
    cands.sort(key=lambda t: t[0])
    deferred = []
    for _, k1, k2 in cands:
        if k1 in used or k2 in used:
            continue
        c1, c2 = crossings[k1[0]][k1[1]], crossings[k2[0]][k2[1]]
        if ambient_ok:
            d_px = c2.pixel - c1.pixel
            line = trace(c1, d_px)
            if line is None or not (on_line(line, c1) and on_line(line, c2)):
                deferred.append((k1, k2))
                continue  # not confirmed: left to the per-crossing search below
        else:
            line = None
        used.update((k1, k2))
        groups.append(([k1, k2], line))
    # 2. crossings left: their own dark line by a fan search; pick up others on it
    for key in all_c:
        if key in used:
            continue
        c = crossings[key[0]][key[1]]
        line = None
        if ambient_ok:
            d_px, ratio = fan_direction(image32, c.pixel, stripe_rows,
                                        half_width_px=max(0.5 * c.width_along_mm / mm_per_px, 2.0))
            if d_px is not None and ratio < 0.8:
                line = trace(c, d_px)
        members = [key]
        used.add(key)
        if line is not None:
            for other in all_c:
                if other in used or other[0] == key[0]:
                    continue
                if on_line(line, crossings[other[0]][other[1]]):
                    members.append(other)
                    used.add(other)
        groups.append((members, line))
    # 2b. crossings no dark line was traced from (the ambient light too faint
    # or too uneven there) pair up as the stripes alone would pair them
    alone = {g[0][0]: i for i, g in enumerate(groups) if g[1] is None and len(g[0]) == 1}
    drop = set()
    for k1, k2 in deferred:
        if k1 in alone and k2 in alone and alone[k1] not in drop and alone[k2] not in drop:
            groups[alone[k1]] = ([k1, k2], None)
            drop.add(alone[k2])
            del alone[k1], alone[k2]
    groups = [g for i, g in enumerate(groups) if i not in drop]
    # 3. lines: direction from the ambient line when it covers enough, else from the crossings
    out = []
    for members, line in groups:
        cs = [crossings[n][i] for n, i in sorted(members, key=lambda k: head.laser(k[0]).x_mm)]
        out.append((_line_of(cs, line, b_x, b_name, edge_break), cs))
    return out


def _line_of(cs: list[StripeCrossing], line: AmbientLine | None, b_x: float, b_name: str,
             edge_break: EdgeBreak = SHARP) -> SeamLine:
    """One SeamLine from its crossings (in stripe order) and its traced dark line, if any."""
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
    centre = pts.mean(axis=0)
    if direction is not None:
        theta = math.atan2(direction[0], direction[1])
        s = direction[0]
        off_b = float(centre[1] + (b_x - centre[0]) * direction[1] / s) if abs(s) > 1e-6 else None
        off_o = float(centre[1] + (0.0 - centre[0]) * direction[1] / s) if abs(s) > 1e-6 else None
        off_src = "stripes" if off_b is not None else "none"
    else:
        theta, off_o = None, None
        on_b = [c for c in cs if c.stripe == b_name]
        off_b = on_b[0].y_mm if on_b else None
        off_src = "stripe" if on_b else "none"
        if on_b:
            centre = on_b[0].point[:2]
    crossing_out = tuple(
        Crossing(stripe=c.stripe, x_mm=c.x_mm, y_mm=c.y_mm, z_mm=c.z_mm,
                 gap_mm=gap_across(c, direction, edge_break) if direction is not None else None,
                 flush_mm=c.flush_mm, width_along_mm=c.width_along_mm,
                 quality=_shallow_quality(c.quality, direction),
                 pixel=(float(c.pixel[0]), float(c.pixel[1])))
        for c in cs)
    return SeamLine(theta, off_b, off_o, (float(centre[0]), float(centre[1])), crossing_out,
                    theta_src, off_src, b_x, line, _ends(line) if theta_src == "ambient" else (None, None))


# Below this angle to the stripes a crossing's flush is spread along the
# stripe (the rounded edges and the darkened flanks cover ~1/sin(theta) times
# their width): its quality score is scaled down by sin(theta) / sin(this).
_FULL_QUALITY_THETA = math.radians(30.0)


def _shallow_quality(q: CrossingQuality, direction) -> CrossingQuality:
    if direction is None:
        return q
    sin_t = abs(float(direction[0]))
    if sin_t >= math.sin(_FULL_QUALITY_THETA):
        return q
    return replace(q, score=float(q.score * sin_t / math.sin(_FULL_QUALITY_THETA)))
