"""Seam crossings on one stripe's profile: where the laser falls into a gap.

A seam shows on a stripe as a *break*: over the gap the sheet's light falls
into the groove and the stripe goes dark, and so does the ambient-lit skin
under it. A crossing is accepted when

- the stripe is lit on both sides of the break over at least
  ``min_side_mm`` (the stripe's own ends and the skin's edge are not seams);
- the break is dark: the image summed across the stripe falls to less than
  :data:`DARK_FRACTION` of the panels' level (a rivet's rim, a scratch or
  speckle dim the stripe but leave it far brighter);
- the break's width lies between ``min_gap_mm`` and ``max_break_mm``.

Each edge is the sub-pixel column where the laser's light, summed across the
stripe on the panel's stripe row, crosses half way between the panel's level
beside it and the gap's floor (a symmetric blur moves neither), put on the
laser sheet at the panel's stripe row there. The ambient light under the
stripe is taken out of the sum first (:func:`~seamtrack.vision.break_signal.break_signal`,
read only for a break dark enough to be a gap):
it is not the laser's, and its own edge need not lie where the laser's does.
Each edge's uncertainty is the scatter of the summed signal on its panel
(speckle, above all) over the signal's slope where it crosses the threshold
(:attr:`StripeCrossing.width_sigma_mm`): what a noise of sigma does to a
level crossing of that steepness.
Both panels are then fitted together, ``z = c0 + c1 (y - y_c) + c2 (y - y_c)^2 + s [right]``
(one smooth skin across the seam, its curvature in c2),
on points from ``edge_clear_mm`` to ``fit_mm`` from each edge (clear of the
rounded edges and of the points whose background the gap disturbs), with two
rounds of 3-sigma rejection (rivet heads, speckle): ``s`` along the skin's
normal is the flush, right panel minus left panel. The gap needs the seam's
direction and is computed later (:func:`gap_across`), from wall to wall for
the edge break the part is declared to have
(:class:`~seamtrack.vision.edge_break.EdgeBreak`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from seamtrack.messages.measurement import CrossingQuality  # defined there (it travels on a Crossing)
from seamtrack.sensor.model import SensorHead
from seamtrack.vision import crossing_kernels as kernels
from seamtrack.vision.background_texture import step_variance
from seamtrack.vision.break_light import SURE_CORE, BreakLight, break_light, is_reflectance_dip
from seamtrack.vision.break_signal import SUM_HALF_ROWS, break_block
from seamtrack.vision.calib import StripeBand
from seamtrack.vision.edge_break import SHARP, EdgeBreak
from seamtrack.vision.edge_sampling import crossing_phase_u_px
from seamtrack.vision.numeric import integrated_autocorrelation, median
from seamtrack.vision.profile import Profile

__all__ = ["CrossingQuality", "StripeCrossing", "find_crossings", "gap_across", "DARK_FRACTION", "MAX_BREAK_MM"]

# The gap's floor, relative to the panels: the groove reflects a few per cent
# (sealant-dark, shadowed); a rivet's dark rim takes at most about half of the
# light of a pixel or two, so a third separates them with margin.
DARK_FRACTION = 0.35
# The widest break along a stripe taken for a gap (mm): a gap of up to ~3 mm
# crossed at ~5 deg to the stripe (just past a 100 deg corner) is 36 mm long.
MAX_BREAK_MM = 36.0
# The stripe's row at an edge is extrapolated from the panel's points nearest
# to it, over this much (mm) less the edge clearance, as before the longer fit;
# the panels' fit for the flush takes up to fit_mm each side, to average the
# speckle's scatter of the centres down.
_ROW_FIT_MM = 7.0
# The panels' fit for the flush, each side (mm): under speckle the flush's
# scatter falls as the fit lengthens (0.075, 0.045, 0.036 mm std at 8, 15 and
# 25 mm on randomized frames); further out a straight panel no longer follows
# the skin's curvature and the lens's residual bending, and the fit gets worse.
FIT_MM = 25.0
# A panel seen over this much (mm, less the edge clearance) counts as fully
# seen in the quality score (the score is a weight the tracker sums; it keeps
# the scale it had when the fit took 15 mm).
_FULL_SUPPORT_MM = 15.0
_BRIDGE_PX = 8  # longest hole in the lit stripe, still shining, that does not end a panel


@dataclass(frozen=True)
class StripeCrossing:
    """One stripe crossing one seam line (base frame, mm).

    ``left`` is the robot's left (+y, smaller image column), ``right`` its right.

    Attributes
    ----------
    stripe : str
    edge_left, edge_right : ndarray, shape (3,)
        Where the stripe leaves each panel's surface at the gap.
    point : ndarray, shape (3,)
        Midpoint of the two edges: on the seam's centre line.
    pixel : ndarray, shape (2,)
        The crossing's (u, v) in the image.
    flush_mm : float
        Right panel minus left panel, along the skin's normal.
    panel_slope : float
        dz/dy of the panels across the stripe.
    quality : CrossingQuality
    width_sigma_mm : float
        Standard uncertainty of the edge-to-edge width along the stripe (mm)
        from the two edges' localisation (inf where it cannot be told).
    flush_sigma_mm : float
        The flush's standard uncertainty from the fit's residuals, as if they
        were independent (a relative weight: speckle makes the true scatter a
        few times larger).
    """

    stripe: str
    edge_left: np.ndarray
    edge_right: np.ndarray
    point: np.ndarray
    pixel: np.ndarray
    flush_mm: float
    panel_slope: float
    quality: CrossingQuality
    width_sigma_mm: float = math.inf
    flush_sigma_mm: float = math.inf
    #: the width's standard uncertainty along the stripe from the pixels' phase against
    #: its edges (mm; shared by the frames of a stretch: a Type B term; NaN: not known)
    width_phase_u_mm: float = math.nan
    #: the light the break's core holds (:func:`~seamtrack.vision.break_light.break_light`)
    light: BreakLight | None = None

    @property
    def y_mm(self) -> float:
        return float(self.point[1])

    @property
    def x_mm(self) -> float:
        return float(self.point[0])

    @property
    def z_mm(self) -> float:
        return float(self.point[2])

    @property
    def width_along_mm(self) -> float:
        """Edge-to-edge distance along the stripe, in the skin plane (not yet corrected
        for the crossing angle)."""
        return float(np.hypot(*(self.edge_left[:2] - self.edge_right[:2])))


def gap_across(crossing: StripeCrossing, direction_xy: np.ndarray, edge_break: EdgeBreak = SHARP) -> float:
    """Gap perpendicular to a seam of direction ``direction_xy`` (base frame, unit or not):
    the edge-to-edge vector projected on the seam's in-plane normal, less the two
    edges' optical offset for the declared ``edge_break`` (see
    :class:`~seamtrack.vision.edge_break.EdgeBreak`; default sharp, no correction)."""
    d = np.asarray(direction_xy, dtype=float)
    d = d / np.linalg.norm(d)
    n = np.array([-d[1], d[0]])
    optical = float(abs((crossing.edge_left[:2] - crossing.edge_right[:2]) @ n))
    return optical - 2.0 * edge_break.optical_offset_mm


@dataclass(frozen=True)
class _Search:
    """What one stripe's crossing search works on: its profile and band columns, the
    columns lit on a panel and their runs, and the search's settings in pixels."""

    image: np.ndarray
    profile: Profile
    cols: np.ndarray
    lit: np.ndarray
    lit_runs: list[tuple[int, int]]
    head: SensorHead
    mm_per_px: float
    min_gap_mm: float
    max_break_mm: float
    min_side_mm: float
    edge_clear_mm: float
    fit_mm: float
    noise_mm: float
    #: the side of the stripe light from below the skin lies on (+1: larger rows, -1:
    #: smaller, 0: not known; the sign of StripeBand.depth_rows_per_mm)
    deep: int = 0

    @property
    def px_per_mm(self) -> float:
        return 1.0 / self.mm_per_px


@dataclass(frozen=True)
class _Edges:
    """A break's two edges on the summed signal: image columns, the floor and
    panel level of the summed light (DN), and the width's uncertainty (px)."""

    u_l: float
    u_r: float
    floor: float
    level: float
    width_sigma_px: float = math.inf
    #: each edge's standard uncertainty along the stripe (px; Type A, :func:`_edge_std`)
    u_std: tuple[float, float] = (math.nan, math.nan)
    #: the width's standard uncertainty from the pixels' phase against both edges (px;
    #: :mod:`.edge_sampling`, for edges as sharp as the signal shows them)
    phase_u_px: float = math.nan


def find_crossings(
    image: np.ndarray,
    profile: Profile,
    band: StripeBand,
    head: SensorHead,
    *,
    mm_per_px: float,
    min_gap_mm: float = 0.15,
    max_break_mm: float = MAX_BREAK_MM,
    min_side_mm: float = 1.5,
    edge_clear_mm: float = 1.0,
    fit_mm: float = FIT_MM,
    noise_mm: float = 0.01,
) -> list[StripeCrossing]:
    """Seam crossings along one stripe, left (+y) to right (-y).

    Parameters
    ----------
    image : ndarray, shape (H, W)
    profile : Profile
    band : StripeBand
        The band the profile came from (its columns index the profile).
    head : SensorHead
        The calibrated head.
    mm_per_px : float
        Pixel footprint on the skin, to turn the mm figures into columns.
    noise_mm : float
        Smallest residual sigma assumed in the panel fits (mm).
    """
    lit = _panel_lit(profile)
    if np.count_nonzero(lit) < 4:
        return []
    search = _Search(
        image,
        profile,
        band.columns,
        lit,
        _runs(lit),
        head,
        mm_per_px,
        min_gap_mm,
        max_break_mm,
        min_side_mm,
        edge_clear_mm,
        fit_mm,
        noise_mm,
        int(np.sign(band.depth_rows_per_mm)) if math.isfinite(band.depth_rows_per_mm) else 0,
    )
    found = [c for c in (_crossing_at(search, k) for k in _dark_holes(search)) if c is not None]
    return _one_per_break(found)


def _dark_holes(s: _Search) -> list[int]:
    """The holes (indices ``k`` of :func:`_crossing_at`) that pass its tests up to its
    edges' reading (:func:`_break_edges`' darkness on the summed signal), all screened
    in one compiled pass (:func:`~seamtrack.vision.crossing_kernels.dark_holes`): most
    holes of a stripe are dropouts, rivets' rims or speckle, and end there."""
    if len(s.lit_runs) < 2:
        return []
    runs = np.array(s.lit_runs, dtype=np.int64)
    st = s.profile.stripe
    holes = kernels.dark_holes(
        s.image,
        s.cols,
        s.lit,
        st.peak,
        st.v,
        runs[:, 0].copy(),
        runs[:, 1].copy(),
        float(s.profile.level),
        float(s.mm_per_px),
        float(s.max_break_mm),
        int(math.ceil(s.min_side_mm * s.px_per_mm)),
        _BRIDGE_PX,
        DARK_FRACTION,
        SUM_HALF_ROWS,
    )
    return [int(k) for k in holes]


def _one_per_break(found: list[StripeCrossing]) -> list[StripeCrossing]:
    """The crossings with those whose edges overlap the one before taken out: a lit
    speck inside a gap (its floor's or a wall's light) splits the hole in the stripe
    in two, and the edges of both halves can be read on the same break, which is
    one crossing (two gaps are a panel's width apart, their breaks disjoint). Of
    two such readings the one with the wider break is kept: it holds both edges of
    the gap, where the other may hold one of them and the speck."""
    out: list[StripeCrossing] = []
    for c in found:  # left (+y) to right (-y)
        if out and c.edge_left[1] > out[-1].edge_right[1]:
            if c.width_along_mm > out[-1].width_along_mm:
                out[-1] = c
            continue
        out.append(c)
    return out


def _panel_lit(profile: Profile) -> np.ndarray:
    """The profile's lit columns that are on a panel."""
    lit = profile.lit.copy()
    # light from the groove's floor (it lies a millimetre or more below the
    # panels) is no panel's: lit points well below their neighbourhood are not lit
    lit &= ~_below_panels(profile.points[:, 2], lit)
    # lone lit columns inside a break (a bright speckle in the groove) do not split it
    for a, b in _runs(lit):
        if b - a <= 2:
            lit[a:b] = False
    return lit


def _crossing_at(s: _Search, k: int) -> StripeCrossing | None:
    """The crossing in the hole after lit run ``k``, or None where the hole is no gap."""
    i0 = s.lit_runs[k][1] - 1  # last lit column before the hole
    i1 = s.lit_runs[k + 1][0]  # first lit column after it
    hole = i1 - i0 - 1
    if hole * s.mm_per_px > s.max_break_mm:
        return None
    peak, level = s.profile.stripe.peak, s.profile.level
    # a break where the stripe still shines (a rivet's rim through a flank) is no gap
    if float(np.min(peak[i0 + 1 : i1])) > 0.5 * level:
        return None
    left_lo, right_hi = _panel_span(s, k)
    min_side = int(math.ceil(s.min_side_mm * s.px_per_mm))
    if np.count_nonzero(s.lit[left_lo : i0 + 1]) < min_side or np.count_nonzero(s.lit[i1:right_hi]) < min_side:
        return None
    edges = _break_edges(s, left_lo, i0, i1, right_hi)
    if edges is None:
        return None
    sides = _panel_columns(s, edges, left_lo, i0, i1, right_hi)
    if sides is None:
        return None
    return _crossing_of(s, edges, *sides)


def _panel_span(s: _Search, k: int) -> tuple[int, int]:
    """Lit extent either side of the hole after lit run ``k``, stopping at the next
    hole big enough to be a break: a short hole where the stripe still shines is
    none (where a seam runs at a shallow angle its dark line darkens the stripe's
    flanks, and the points there are rejected, for a millimetre or so before the gap)."""
    peak, level, runs = s.profile.stripe.peak, s.profile.level, s.lit_runs

    def bridged(lo_run: int, hi_run: int) -> bool:
        a0, a1 = runs[lo_run][1], runs[hi_run][0]
        return a1 - a0 <= 2 or (a1 - a0 <= _BRIDGE_PX and float(np.min(peak[a0:a1])) > 0.5 * level)

    j = k
    while j > 0 and bridged(j - 1, j):
        j -= 1
    left_lo = runs[j][0]
    j = k + 1
    while j < len(runs) - 1 and bridged(j, j + 1):
        j += 1
    return left_lo, runs[j][1]


def _break_edges(s: _Search, left_lo: int, i0: int, i1: int, right_hi: int) -> _Edges | None:
    """The break's edges on the image summed across the stripe, each side on its own
    panel's row, or None where the break is not dark as a gap or narrower than one."""
    lit, st, cols = s.lit, s.profile.stripe, s.cols
    wl = np.flatnonzero(lit[max(left_lo, i0 - 10) : i0 + 1]) + max(left_lo, i0 - 10)
    wr = np.flatnonzero(lit[i1 : min(right_hi, i1 + 11)]) + i1
    s0 = max(i0 - 12, 0)
    s1 = min(i1 + 13, len(cols))
    block = break_block(s.image, cols, s0, s1, i0, i1, median(st.v[wl]), median(st.v[wr]), s.deep)
    R, centre = block.summed()
    a, b = i0 - s0, i1 - s0  # hole bounds within R
    level_l, level_r = _levels_beside(R, a, b)
    m = a + int(np.argmin(R[a : b + 1]))
    # the groove's own level, from the darkest pixels of the stripe's
    # centre rows: the minimum of the summed signal is not it where the
    # seam runs obliquely through the summed rows and the gap is narrow
    floor = min(float(np.min(centre[a : b + 1])) * (2 * SUM_HALF_ROWS + 1), float(R[m]))
    level = min(level_l, level_r)
    if not (level > 0 and floor < DARK_FRACTION * level):
        return None
    # a gap is dark across the stripe's rows over columns, not in one
    # speckle-dark pixel: a quarter of the break's inner columns (at least
    # two) must be dark in the summed signal (a speckle dropout, an ink line,
    # dim the stripe but leave its light there; the break of a seam crossed
    # obliquely also holds lit columns whose flanks the dark line spoils)
    if b - a >= 4 and np.count_nonzero(R[a + 1 : b] < DARK_FRACTION * level) < min(max(2.0, 0.25 * (b - a - 1)), 3.0):
        return None
    # the edges, on the laser's own light where the ambient light under the
    # stripe can be told (else on the summed image as it is)
    amb = block.ambient()
    if amb is not None:
        E = R - amb
        m_e = a + int(np.argmin(E[a : b + 1]))
        # the laser's own floor: nothing (the groove's light falls far off
        # the stripe's rows), unless some light is seen there
        e_floor = max(float(E[m_e]), 0.0)
        e_l, e_r = _levels_beside(E, a, b)
    else:
        E, m_e, e_floor, e_l, e_r = R, m, floor, level_l, level_r
    cut = _half_way_columns(E, m_e, 0.5 * (e_l + e_floor), 0.5 * (e_r + e_floor))
    if cut is None:
        return None
    ul, ur, slope_l, slope_r = cut
    if (ur - ul) * s.mm_per_px < s.min_gap_mm:
        return None
    noise_l, noise_r = _scatter_beside(E, a, b)
    sigma_px = math.hypot(noise_l / max(slope_l, 1e-9), noise_r / max(slope_r, 1e-9))
    u_std = (
        _edge_std(E, a, int(math.floor(ul)), 0.5 * (e_l + e_floor), e_l, True),
        _edge_std(E, b, int(math.ceil(ur)), 0.5 * (e_r + e_floor), e_r, False),
    )
    phase_px = math.hypot(
        crossing_phase_u_px(slope_l / (e_l - e_floor) if e_l > e_floor else math.nan),
        crossing_phase_u_px(slope_r / (e_r - e_floor) if e_r > e_floor else math.nan),
    )
    return _Edges(float(cols[s0] + ul), float(cols[s0] + ur), floor, level, sigma_px, u_std, phase_px)


def _edge_std(E: np.ndarray, hole_end: int, j: int, t: float, level: float, left: bool) -> float:
    """Standard uncertainty (px) of one edge's half-level crossing (Type A, from the
    image): the panel's signal scatter beside the edge (robust, over the same 9
    columns its level is the median of), scaled to the half level (speckle and
    shot noise grow with the light: at the threshold about half the panel's),
    with the threshold's own scatter (half the median's, 1.25 sigma / 3), over the
    signal's slope where it crosses the threshold. ``j`` is the crossing's pixel
    on the panel's side (left: the last above the threshold; right: the first)."""
    panel = E[max(hole_end - 10, 0) : max(hole_end - 1, 1)] if left else E[hole_end + 2 : hole_end + 12]
    if len(panel) < 3 or level <= 0:
        return math.nan
    sigma = 1.4826 * median(np.abs(panel - median(panel)))
    # the slope at the crossing, between pixels k and k + 1: the mean of the two
    # central differences beside it (exact on a straight edge, less noisy than the
    # one-pixel difference, which is as noisy as the signal it divides)
    k = j if left else j - 1
    if k < 0 or k + 1 >= len(E):
        return math.nan
    if k - 1 >= 0 and k + 2 < len(E):
        slope = abs(float(E[k - 1] + E[k] - E[k + 1] - E[k + 2])) / 4.0
    else:
        slope = abs(float(E[k] - E[k + 1]))
    if slope <= 0:
        return math.nan
    at_threshold = sigma * min(max(t / level, 0.0), 1.0)
    return math.hypot(at_threshold, 0.5 * 1.25 * sigma / math.sqrt(len(panel))) / slope


def _levels_beside(signal: np.ndarray, a: int, b: int) -> tuple[float, float]:
    """The signal's level on the panels beside the hole ``a..b`` (medians of ~10 columns)."""
    left = median(signal[max(a - 10, 0) : max(a - 1, 1)])
    right = median(signal[b + 2 : b + 12]) if b + 2 < len(signal) else float(signal[-1])
    return left, right


def _scatter_beside(signal: np.ndarray, a: int, b: int) -> tuple[float, float]:
    """The signal's robust scatter (1.4826 MAD) on the panels beside the hole ``a..b``,
    over the columns :func:`_levels_beside` takes the levels from."""

    def mad(x: np.ndarray) -> float:
        if len(x) < 3:
            return math.inf
        return 1.4826 * median(np.abs(x - median(x)))

    return mad(signal[max(a - 10, 0) : max(a - 1, 1)]), mad(signal[b + 2 : b + 12])


def _half_way_columns(E: np.ndarray, m: int, t_l: float, t_r: float) -> tuple[float, float, float, float] | None:
    """Sub-pixel positions, either side of the minimum ``m``, where ``E`` crosses
    ``t_l`` (left) and ``t_r`` (right) (linear interpolation), and the signal's
    slope there (per px); None where it does not."""
    above_l = np.flatnonzero(E[:m] >= t_l)
    above_r = np.flatnonzero(E[m:] >= t_r)
    if len(above_l) == 0 or len(above_r) == 0:
        return None
    jl = int(above_l[-1])
    jr = m + int(above_r[0])
    slope_l = max(float(E[jl] - E[jl + 1]), 1e-9)
    slope_r = max(float(E[jr] - E[jr - 1]), 1e-9)
    return jl + (E[jl] - t_l) / slope_l, jr - (E[jr] - t_r) / slope_r, slope_l, slope_r


def _panel_columns(
    s: _Search, e: _Edges, left_lo: int, i0: int, i1: int, right_hi: int
) -> tuple[np.ndarray, np.ndarray] | None:
    """Band columns of each panel's points for the fit, clear of the edges, or None
    where either panel has fewer than three."""
    cols, lit, px_per_mm = s.cols, s.lit, s.px_per_mm
    clear = s.edge_clear_mm * px_per_mm
    # the panel points reach fit_mm beyond the break's lit ends: where the seam
    # crosses the stripe at a shallow angle the dark line darkens the
    # stripe's flanks for millimetres beside the gap itself, and no point is
    # valid there
    reach_l = max(s.fit_mm * px_per_mm, e.u_l - cols[i0] + (s.fit_mm - s.edge_clear_mm) * px_per_mm)
    reach_r = max(s.fit_mm * px_per_mm, cols[i1] - e.u_r + (s.fit_mm - s.edge_clear_mm) * px_per_mm)

    def sides(clear: float) -> tuple[np.ndarray, np.ndarray]:
        cl = np.arange(left_lo, i0 + 1)
        cl = cl[lit[cl] & (cols[cl] <= e.u_l - clear) & (cols[cl] >= e.u_l - reach_l)]
        cr = np.arange(i1, right_hi)
        cr = cr[lit[cr] & (cols[cr] >= e.u_r + clear) & (cols[cr] <= e.u_r + reach_r)]
        return cl, cr

    cl, cr = sides(clear)
    if len(cl) < 3 or len(cr) < 3:
        # short panels (near the stripe's end or another seam): come closer to the edge
        cl, cr = sides(0.5 * clear)
        if len(cl) < 3 or len(cr) < 3:
            return None
    return cl, cr


def _crossing_of(s: _Search, e: _Edges, cl: np.ndarray, cr: np.ndarray) -> StripeCrossing | None:
    """The crossing from its edges and its panels' columns: the edges on the laser
    sheet, the panels' step fit (the flush) and the quality; None where the fit fails."""
    cols, st, px_per_mm = s.cols, s.profile.stripe, s.px_per_mm
    # the stripe's row at each edge, from a line through the panel's centres
    # (the nearest _ROW_FIT_MM of each panel: the line bends with the lens's
    # distortion and the skin, which a straight line over more would miss)
    near_l = cl[cols[cl] >= cols[cl].max() - (_ROW_FIT_MM - s.edge_clear_mm) * px_per_mm]
    near_r = cr[cols[cr] <= cols[cr].min() + (_ROW_FIT_MM - s.edge_clear_mm) * px_per_mm]
    v_el = _extrapolate(cols[near_l].astype(float), st.v[near_l], e.u_l)
    v_er = _extrapolate(cols[near_r].astype(float), st.v[near_r], e.u_r)
    # a break whose core still holds the stripe at the panels' height is a mark on
    # the paint (ink, a scuff), no groove: the light did not fall anywhere
    near = np.concatenate([near_l, near_r])
    light = break_light(
        s.image,
        s.head,
        s.profile.laser,
        (e.u_l, e.u_r),
        (v_el, v_er),
        cols[near].astype(float),
        st.v[near],
        st.background[near],
        stripe_sigma_px=st.sigma_px,
    )
    if is_reflectance_dip(light) and light.n_core >= SURE_CORE:
        return None  # read over enough columns to tell alone; else the line's crossings together
    edges = s.head.pixel_to_plane(np.array([[e.u_l, v_el], [e.u_r, v_er]]), s.profile.laser)
    e_l, e_r = edges[0], edges[1]
    yc = 0.5 * (e_l[1] + e_r[1])
    pts = s.profile.points
    sel = np.concatenate([cl, cr])
    right = np.concatenate([np.zeros(len(cl), bool), np.ones(len(cr), bool)])
    fit = _robust_step_fit(pts[sel, 1], pts[sel, 2], right, yc, s.noise_mm)
    if fit is None:
        return None
    _c0, c1, step, rms, keep, step_std = fit
    flush = step / math.sqrt(1.0 + c1 * c1)
    texture_u = _texture_u(s.profile, sel[keep], pts[sel[keep], 1] - yc, right[keep]) / math.sqrt(1.0 + c1 * c1)
    contrast = 1.0 - e.floor / e.level
    nl, nr = int(np.count_nonzero(keep & ~right)), int(np.count_nonzero(keep & right))
    full = _FULL_SUPPORT_MM - s.edge_clear_mm
    score = (
        min(1.0, nl / (0.8 * full * px_per_mm))
        * min(1.0, nr / (0.8 * full * px_per_mm))
        * min(1.0, contrast / 0.8)
        * math.exp(-max(rms - 2 * s.noise_mm, 0.0) / (5 * s.noise_mm))
    )
    quality = CrossingQuality(
        float(contrast),
        nl,
        nr,
        rms,
        float(min(max(score, 0.0), 1.0)),
        flush_u_mm=step_std / math.sqrt(1.0 + c1 * c1),
        edge_u_mm=(e.u_std[0] * s.mm_per_px, e.u_std[1] * s.mm_per_px),
        flush_texture_u_mm=texture_u,
    )
    # the crossing on the seam's centre line: the midpoint of the two edges
    return StripeCrossing(
        stripe=s.profile.laser,
        edge_left=e_l,
        edge_right=e_r,
        point=0.5 * (e_l + e_r),
        pixel=np.array([0.5 * (e.u_l + e.u_r), 0.5 * (v_el + v_er)]),
        flush_mm=float(flush),
        panel_slope=float(c1),
        quality=quality,
        width_sigma_mm=float(e.width_sigma_px * s.mm_per_px),
        width_phase_u_mm=float(e.phase_u_px * s.mm_per_px),
        flush_sigma_mm=float(rms * math.sqrt(1.0 / max(nl, 1) + 1.0 / max(nr, 1))),
        light=light,
    )


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) index pairs of the True runs of a boolean array."""
    if not mask.any():
        return []
    d = np.diff(np.concatenate([[0], mask.view(np.int8), [0]]))
    starts = np.flatnonzero(d == 1)
    stops = np.flatnonzero(d == -1)
    return list(zip(starts.tolist(), stops.tolist(), strict=True))


_StepFit = tuple[float, float, float, float, np.ndarray, float]


def _texture_u(profile: Profile, index: np.ndarray, t: np.ndarray, right: np.ndarray) -> float:
    """The fitted step's standard uncertainty (mm) from the ambient texture under the
    stripe (:mod:`seamtrack.vision.background_texture`): the fit's linear weights of the
    step on its kept points (band columns ``index``, ``t`` from the seam, ``right``
    panel) over the centres' error's autocovariance; NaN where not known."""
    acov = profile.stripe.bg_acov_px2  # worked out here, for a stripe with a crossing
    dz_dv = profile.dz_dv if len(acov) else None
    if dz_dv is None:
        return math.nan
    X = np.column_stack([np.ones(len(t)), t, t * t, right.astype(float)])
    try:
        weights = np.linalg.solve(X.T @ X, X.T)[-1]
    except np.linalg.LinAlgError:
        return math.nan
    return math.sqrt(step_variance(weights, index, dz_dv[index], acov))


def _robust_step_fit(y: np.ndarray, z: np.ndarray, right: np.ndarray, yc: float, min_sigma: float) -> _StepFit | None:
    """Least-squares z = c0 + c1 (y - yc) + c2 (y - yc)^2 + s * right with two rounds of
    3-sigma rejection.

    Returns (c0, c1, s, rms, keep mask, standard uncertainty of s) or None if too few points.
    The skin either side of a seam is one smooth surface: the quadratic term takes
    its curvature across the seam (a 2.5 m fuselage radius drops the panels 0.13 mm
    26 mm out, which two straight lines of one slope leave in their residuals, far
    above the stripe's noise, and which the step's uncertainty would then count as
    correlated noise); on a flat skin it is nought within its scatter, and with the
    support about symmetric about the seam it is nearly orthogonal to the step. c1
    is the panels' slope at the seam.
    """
    t = y - yc
    X = np.column_stack([np.ones(len(t)), t, t * t, right.astype(float)])
    keep = np.ones(len(y), bool)
    beta = np.zeros(4)
    for _ in range(3):
        if np.count_nonzero(keep & ~right) < 3 or np.count_nonzero(keep & right) < 3:
            return None
        beta = np.linalg.lstsq(X[keep], z[keep], rcond=None)[0]
        res = np.abs(z - X @ beta)
        sigma = max(1.4826 * median(res[keep]), min_sigma)
        new = res <= 3.0 * sigma
        if not (new != keep).any():
            break
        keep = new
    if np.count_nonzero(keep & right) < 3 or np.count_nonzero(keep & ~right) < 3:
        return None
    rk = z[keep] - X[keep] @ beta
    rms = float(np.sqrt(rk @ rk / len(rk)))
    c0, c1, _c2, step = (float(v) for v in beta)
    return c0, c1, step, rms, keep, _step_std(X[keep], right[keep], rk, rms)


# Residual autocorrelation is summed up to this lag (points) for the step's
# standard uncertainty: speckle moves neighbouring stripe centres together
# (its grain on the skin spans a few columns), so the fit's points are not
# independent; beyond ~20 columns (3 mm) the correlation is gone.
_MAX_LAG = 20


def _step_std(Xk: np.ndarray, kr: np.ndarray, rk: np.ndarray, rms: float) -> float:
    """Standard uncertainty of the fitted step (Type A, from the fit itself): the
    least-squares variance sigma^2 [(X^T X)^-1]_ss over the kept points' design ``Xk``
    (the step its last column) times the residuals' integrated autocorrelation
    1 + 2 sum rho_k (each side's residuals in stripe order, summed while rho_k stays
    positive): correlated residuals average down as fewer independent points."""
    try:
        var = float(np.linalg.inv(Xk.T @ Xk)[-1, -1])
    except np.linalg.LinAlgError:
        return math.inf
    tau = integrated_autocorrelation((rk[~kr], rk[kr]), _MAX_LAG)
    return rms * math.sqrt(max(var, 0.0) * tau)


# Lit points this far (mm) below the median of the panels around them are the
# groove's floor (1-3 mm down; sealant a few tenths), not a panel: far beyond a
# flush step's half (a few tenths of a mm) and the stripe's noise (hundredths).
_FLOOR_DROP_MM = 0.5
_FLOOR_WINDOW = 41  # lit points in the running median (~6 mm of stripe)
# A sealed groove's floor (sealant 0.2-0.8 mm down, lit by the laser where it returns
# 20-30 % of the paint's light) keeps the stripe lit across the gap, 1-3 rows off, and
# lies within a flush step's reach of the running median: it is told by lying below
# BOTH panels' levels beside it (a flush step lies below one side only), by more than
# the points' scatter under fully developed speckle (~0.07 mm: 3.5 sigma) and less
# than the shallow floors worth telling (0.3 mm).
_DIP_MM = 0.25
_DIP_SIDE = 25  # lit points in each side's median (~3.5 mm of stripe) ...
_DIP_CLEAR = 10  # ... from this many lit points beyond the point (~1.5 mm: a gap's half width)
# A floor spans the gap's columns (0.5 mm and more: 3 columns on the reference head);
# a lone point that low is the speckle's scatter under contrasty speckle, not a floor.
_DIP_POINTS = 3


def _below_panels(z: np.ndarray, lit: np.ndarray) -> np.ndarray:
    """Lit columns whose height lies :data:`_FLOOR_DROP_MM` below the running
    median of the lit heights around them (the groove's floor seen through the gap),
    or :data:`_DIP_MM` below the medians of the lit heights either side of them (a
    sealed groove's floor)."""
    idx = np.flatnonzero(lit)
    out = np.zeros(len(z), bool)
    if len(idx) < _FLOOR_WINDOW:
        return out
    zl = np.ascontiguousarray(z[idx], dtype=np.float64)
    # scipy.ndimage.median_filter(zl, _FLOOR_WINDOW, mode="nearest"), compiled
    ref = kernels.running_median(zl, _FLOOR_WINDOW)
    below = zl < ref - _FLOOR_DROP_MM
    # each side's median: a running median of _DIP_SIDE points centred _DIP_CLEAR +
    # _DIP_SIDE // 2 + 1 points away (of the lit points, in order: a dropout between does
    # not count); no dip within that many points of the lit run's ends, and up to
    # _DIP_SIDE // 2 points further in a side's median is of the fewer points the running
    # median has near its own end
    side = kernels.running_median(zl, _DIP_SIDE)
    k = _DIP_CLEAR + _DIP_SIDE // 2 + 1
    n = len(zl)
    if n > 2 * k:
        i = np.arange(k, n - k)
        dip = np.zeros(n, bool)
        dip[i] = zl[i] < np.minimum(side[i - k], side[i + k]) - _DIP_MM
        below |= _runs_of_at_least(dip, _DIP_POINTS)
    out[idx] = below
    return out


def _runs_of_at_least(mask: np.ndarray, length: int) -> np.ndarray:
    """``mask`` with its runs of True shorter than ``length`` cleared."""
    out = np.zeros(len(mask), bool)
    for a, b in _runs(mask):
        if b - a >= length:
            out[a:b] = True
    return out


def _extrapolate(u: np.ndarray, v: np.ndarray, u0: float) -> float:
    """Value at u0 of the least-squares regression line of v on u (the columns u are
    exact, the rows v carry the noise: an ordinary regression, not a line fit)."""
    n = len(u)
    um = float(u.sum()) / n
    vm = float(v.sum()) / n
    du = u - um
    sxx = float(du @ du)
    if n < 2 or sxx == 0:
        return vm
    return vm + float(du @ (v - vm)) / sxx * (u0 - um)
