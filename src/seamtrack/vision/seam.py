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
stripe is taken out of the sum first (:func:`_stripe_sums`): it is not the
laser's, and its own edge need not lie where the laser's does (the gap's
shadow in the hangar's light, the flanks the summed rows reach into).
Both panels are then fitted together, ``z = c0 + c1 (y - y_c) + s [right]``,
on points from ``edge_clear_mm`` to ``fit_mm`` from each edge (clear of the
rounded edges and of the points whose background the gap disturbs), with two
rounds of 3-sigma rejection (rivet heads, speckle): ``s`` along the skin's
normal is the flush, right panel minus left panel. The gap needs the seam's
direction and is computed later (:func:`gap_across`), from wall to wall for
the edge break the part is declared to have (:class:`EdgeBreak`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import median_filter

from seamtrack.messages.measurement import CrossingQuality  # defined there (it travels on a Crossing)
from seamtrack.sensor.model import SensorHead
from seamtrack.vision.calib import StripeBand
from seamtrack.vision.profile import Profile

__all__ = ["CrossingQuality", "StripeCrossing", "EdgeBreak", "find_crossings", "gap_across", "DARK_FRACTION"]

# The gap's floor, relative to the panels: the groove reflects a few per cent
# (sealant-dark, shadowed); a rivet's dark rim takes at most about half of the
# light of a pixel or two, so a third separates them with margin.
DARK_FRACTION = 0.35
_SUM_HALF = 2  # rows either side of the stripe centre summed for the edge signal
# The stripe's row at an edge is extrapolated from the panel's points nearest
# to it, over this much (mm) less the edge clearance, as before the longer fit;
# the panels' fit for the flush takes up to fit_mm (15 mm) each side, to
# average the speckle's scatter of the centres down.
_ROW_FIT_MM = 7.0
_BRIDGE_PX = 8  # longest hole in the lit stripe, still shining, that does not end a panel
# The ambient light under the stripe, for the edges: from the rows this far
# either side of the stripe's (clear of its light: a laser line's sigma is
# under 1 px, its paint halo a few per cent at 5 px), shifted along the rows by
# the seam's slope in the image, at most _MAX_IMAGE_SLOPE px per row (a seam
# 18 deg or more from the stripe); the flanks are read _AMBIENT_REACH px beyond
# the summed window to follow the shift (8 rows at the largest slope).
_FLANK_ROWS = (5, 6)
_MAX_IMAGE_SLOPE = 3.0
_AMBIENT_REACH = 24
_MIN_AMBIENT_DN = 8.0  # fainter ambient light than this (DN) does not move an edge
# The two flanks' dark runs of one gap are centred on the hole to within this
# (px): the hole's ends are where the stripe's centres give out, a pixel or
# two short of the walls on either side, not always equally.
_FLANK_MISS_PX = 3.0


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
    """

    stripe: str
    edge_left: np.ndarray
    edge_right: np.ndarray
    point: np.ndarray
    pixel: np.ndarray
    flush_mm: float
    panel_slope: float
    quality: CrossingQuality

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


@dataclass(frozen=True)
class EdgeBreak:
    """How the panels' edges at the seam are broken, as the part's drawing gives it
    (``R0.1``: ``EdgeBreak("round", 0.1)``; ``C0.1``: ``EdgeBreak("chamfer", 0.1)``).

    This is a *model of the part*, given by the user, for the gap; nothing in
    the image measures it.

    A feeler gauge measures the gap from wall to wall. The vision finds each
    edge where the laser's light falls half way from the panel's level to the
    gap's floor, which for a sharp edge under a symmetric blur is the wall
    itself. A broken edge returns less light: on matt paint (Lambert's law) a
    surface tilted by alpha returns cos(alpha) of the flat panel's light. As
    long as the break is narrower than the blur of the optics and the pixel
    (about one pixel's footprint, ~0.15 mm on the reference head), the blurred
    edge is a sharp one moved out from the wall by the light that is missing,

        delta = integral over the break of (1 - cos alpha(e)) de,

    ``r (1 - pi/4)`` ~ 0.215 r for a round of radius r, ``c (1 - 1/sqrt 2)`` ~
    0.293 c for a 45° chamfer of leg c (:attr:`optical_offset_mm`). The gap
    from wall to wall is then the one between the optical edges less 2 delta.

    What the first order leaves out cancels in the gap (not on either edge
    alone): the laser comes in at its sheet's tilt, so one edge faces it a
    little more (brighter) and the other a little less; and the edge's drop
    moves its light along the stripe the same way on both edges (parallax,
    and the sheet meeting the dropped surface further along x).

    Why a model: the break is narrower than a pixel, and the stripe's centres
    give out 3-4 px before the wall (their flanks run into the gap), so the
    image cannot tell a 0.1 mm round from a sharp wall 0.02 mm further out.
    The gap is only as good as the declared finish: a round of 0.1 +- 0.05 mm
    is +-0.011 mm on each edge, +-0.02 mm on the gap. For breaks wider than
    about a pixel's footprint the first order over-corrects (by ~0.005 mm an
    edge for a 0.3 mm round under the reference head's blur).

    The default is a sharp edge: no correction, the gap between the optical
    edges.
    """

    kind: str = "sharp"
    size_mm: float = 0.0
    #: the drawing's tolerance on the size (``R0.1±0.05``); None: not given, taken as
    #: half the size (a break is drawn to its size within about that)
    tolerance_mm: float | None = None

    def __post_init__(self) -> None:
        if self.tolerance_mm is not None and not (0.0 <= self.tolerance_mm <= max(self.size_mm, 0.0)):
            raise ValueError(f"edge break tolerance_mm must be between 0 and the size, got {self.tolerance_mm}")
        if self.kind not in ("sharp", "round", "chamfer"):
            raise ValueError(f"edge break kind must be sharp, round or chamfer, got {self.kind!r}")
        if not 0.0 <= self.size_mm <= 2.0:
            raise ValueError(f"edge break size_mm must be between 0 and 2, got {self.size_mm}")
        if self.kind == "sharp" and self.size_mm != 0.0:
            raise ValueError("a sharp edge has no size (size_mm must be 0)")
        if self.kind != "sharp" and self.size_mm <= 0.0:
            raise ValueError(f"a {self.kind} edge break needs a size above 0 (a sharp edge is 'sharp')")

    @classmethod
    def parse(cls, spec: str) -> EdgeBreak:
        """From a drawing's callout: ``sharp``, ``R0.1`` (round, radius in mm) or
        ``C0.1`` (45° chamfer, leg in mm); ValueError saying what is expected."""
        text = str(spec).strip()
        if text.lower() == "sharp":
            return cls()
        tol = None
        for sep in ("±", "+-", "+/-"):
            if sep in text:
                text, _, t = text.partition(sep)
                try:
                    tol = float(t)
                except ValueError:
                    tol = math.nan
                if not (math.isfinite(tol) and tol >= 0):
                    raise ValueError(f"edge break {spec!r}: the tolerance after {sep} must be a number of mm "
                                     "(R0.1±0.05)")
                break
        kind = {"r": "round", "c": "chamfer"}.get(text[:1].lower())
        try:
            size = float(text[1:])
        except ValueError:
            size = math.nan
        if kind is None or not math.isfinite(size) or size <= 0.0:
            raise ValueError(f"edge break {spec!r}: expected sharp, R<radius mm> or C<chamfer mm> (e.g. R0.1)")
        return cls(kind, size, tol)

    def __str__(self) -> str:
        if self.kind == "sharp":
            return "sharp"
        tol = "" if self.tolerance_mm is None else f"±{self.tolerance_mm!r}"
        return f"{'R' if self.kind == 'round' else 'C'}{self.size_mm!r}{tol}"

    @property
    def gap_tolerance_mm(self) -> float:
        """Half-width (mm) of the gap's error from the break's size tolerance: both optical
        edges move together, by the offset's share of the size (0.215 for a round,
        0.293 for a chamfer) times the tolerance, uniform within it (a drawing's
        tolerance says where a part lies, not how often)."""
        if self.kind == "sharp" or self.size_mm <= 0:
            return 0.0
        tol = 0.5 * self.size_mm if self.tolerance_mm is None else self.tolerance_mm
        return 2.0 * self.optical_offset_mm / self.size_mm * tol

    @property
    def optical_offset_mm(self) -> float:
        """How far outside the wall the edge is seen (mm): the light the break does not return."""
        if self.kind == "round":
            return self.size_mm * (1.0 - math.pi / 4.0)
        if self.kind == "chamfer":
            return self.size_mm * (1.0 - math.sqrt(0.5))
        return 0.0


SHARP = EdgeBreak()


def gap_across(crossing: StripeCrossing, direction_xy, edge_break: EdgeBreak = SHARP) -> float:
    """Gap perpendicular to a seam of direction ``direction_xy`` (base frame, unit or not):
    the edge-to-edge vector projected on the seam's in-plane normal, less the two
    edges' optical offset for the declared ``edge_break`` (see :class:`EdgeBreak`;
    default sharp, no correction)."""
    d = np.asarray(direction_xy, dtype=float)
    d = d / np.linalg.norm(d)
    n = np.array([-d[1], d[0]])
    optical = float(abs((crossing.edge_left[:2] - crossing.edge_right[:2]) @ n))
    return optical - 2.0 * edge_break.optical_offset_mm


def _med(x: np.ndarray) -> float:
    """Median of a small 1-D array (np.median's overhead dominates at this size)."""
    n = len(x)
    if n == 0:
        return math.nan
    k = n // 2
    part = np.partition(x, (k - 1, k) if n % 2 == 0 and n > 1 else k)
    return float(part[k]) if n % 2 else 0.5 * float(part[k - 1] + part[k])


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) index pairs of the True runs of a boolean array."""
    if not mask.any():
        return []
    d = np.diff(np.concatenate([[0], mask.view(np.int8), [0]]))
    starts = np.flatnonzero(d == 1)
    stops = np.flatnonzero(d == -1)
    return list(zip(starts.tolist(), stops.tolist(), strict=True))


def _robust_step_fit(y: np.ndarray, z: np.ndarray, right: np.ndarray, yc: float, min_sigma: float):
    """Least-squares z = c0 + c1 (y - yc) + s * right with two rounds of 3-sigma rejection.

    Returns (c0, c1, s, rms, keep mask) or None if too few points. The fit is
    two lines of one slope, solved from each side's sums (a 3-parameter
    least-squares problem needs no general solver).
    """
    t = y - yc
    M = np.empty((5, len(t)))  # per point: 1, t, t^2, z, t z
    M[0] = 1.0
    M[1] = t
    np.multiply(t, t, out=M[2])
    M[3] = z
    np.multiply(t, z, out=M[4])
    keep = np.ones(len(y), bool)
    for _ in range(3):
        kl, kr = keep & ~right, keep & right
        sl, sr = M @ kl, M @ kr  # sums over each side's kept points
        if sl[0] < 3 or sr[0] < 3:
            return None
        sxx = (sl[2] - sl[1] * sl[1] / sl[0]) + (sr[2] - sr[1] * sr[1] / sr[0])
        sxy = (sl[4] - sl[1] * sl[3] / sl[0]) + (sr[4] - sr[1] * sr[3] / sr[0])
        c1 = sxy / sxx if sxx > 0 else 0.0
        c0 = (sl[3] - c1 * sl[1]) / sl[0]
        step = (sr[3] - c1 * sr[1]) / sr[0] - c0
        res = np.abs(z - (c0 + c1 * t) - step * right)
        sigma = max(1.4826 * _med(res[keep]), min_sigma)
        new = res <= 3.0 * sigma
        if not (new != keep).any():
            break
        keep = new
    if np.count_nonzero(keep & right) < 3 or np.count_nonzero(keep & ~right) < 3:
        return None
    rk = z[keep] - (c0 + c1 * t[keep]) - step * right[keep]
    rms = float(np.sqrt(rk @ rk / len(rk)))
    return float(c0), float(c1), float(step), rms, keep, _step_std(t, right, keep, rk, rms)


# Residual autocorrelation is summed up to this lag (points) for the step's
# standard uncertainty: speckle moves neighbouring stripe centres together
# (its grain on the skin spans a few columns), so the fit's points are not
# independent; beyond ~20 columns (3 mm) the correlation is gone.
_MAX_LAG = 20


def _step_std(t: np.ndarray, right: np.ndarray, keep: np.ndarray, rk: np.ndarray, rms: float) -> float:
    """Standard uncertainty of the fitted step (Type A, from the fit itself): the
    least-squares variance sigma^2 (1/n_l + 1/n_r + (mean t_r - mean t_l)^2 / S_tt)
    times the residuals' integrated autocorrelation 1 + 2 sum rho_k (each side's
    residuals in stripe order, summed while rho_k stays positive): correlated
    residuals average down as fewer independent points."""
    kr = right[keep]
    tt = t[keep]
    nl, nr = int(np.count_nonzero(~kr)), int(np.count_nonzero(kr))
    tl, tr = tt[~kr], tt[kr]
    stt = float(((tl - tl.mean()) ** 2).sum() + ((tr - tr.mean()) ** 2).sum())
    var = 1.0 / nl + 1.0 / nr + ((tr.mean() - tl.mean()) ** 2 / stt if stt > 0 else 0.0)
    c0 = float(rk @ rk)
    tau = 1.0
    if c0 > 0:
        rl, rr = rk[~kr], rk[kr]
        for lag in range(1, _MAX_LAG + 1):
            c = ((float(rl[lag:] @ rl[:-lag]) if len(rl) > lag else 0.0)
                 + (float(rr[lag:] @ rr[:-lag]) if len(rr) > lag else 0.0))
            rho = c / c0
            if rho <= 0:
                break
            tau += 2.0 * rho
    return rms * math.sqrt(var * tau)


def find_crossings(image: np.ndarray, profile: Profile, band: StripeBand, head: SensorHead, *,
                   mm_per_px: float, min_gap_mm: float = 0.15, max_break_mm: float = 36.0,
                   min_side_mm: float = 1.5, edge_clear_mm: float = 1.0, fit_mm: float = 15.0,
                   noise_mm: float = 0.01) -> list[StripeCrossing]:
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
    lit = profile.lit.copy()
    # light from the groove's floor (it lies a millimetre or more below the
    # panels) is no panel's: lit points well below their neighbourhood are not lit
    lit &= ~_below_panels(profile.points[:, 2], lit)
    # lone lit columns inside a break (a bright speckle in the groove) do not split it
    for a, b in _runs(lit):
        if b - a <= 2:
            lit[a:b] = False
    if np.count_nonzero(lit) < 4:
        return []
    st = profile.stripe
    cols = band.columns
    lit_runs = _runs(lit)
    px_per_mm = 1.0 / mm_per_px
    min_side = int(math.ceil(min_side_mm * px_per_mm))
    # holes: between consecutive lit runs
    out: list[StripeCrossing] = []
    for k in range(len(lit_runs) - 1):
        i0 = lit_runs[k][1] - 1  # last lit column before the hole
        i1 = lit_runs[k + 1][0]  # first lit column after it
        hole = i1 - i0 - 1
        if hole * mm_per_px > max_break_mm:
            continue
        # a break where the stripe still shines (a rivet's rim through a flank) is no gap
        if float(np.min(st.peak[i0 + 1:i1])) > 0.5 * profile.level:
            continue
        # lit extent on each side, stopping at the next hole big enough to be a
        # break: a short hole where the stripe still shines is none (where a seam
        # runs at a shallow angle its dark line darkens the stripe's flanks, and
        # the points there are rejected, for a millimetre or so before the gap)
        def bridged(lo_run, hi_run):
            a0, a1 = lit_runs[lo_run][1], lit_runs[hi_run][0]
            return a1 - a0 <= 2 or (a1 - a0 <= _BRIDGE_PX and float(np.min(st.peak[a0:a1])) > 0.5 * profile.level)

        left_lo = lit_runs[k][0]
        j = k
        while j > 0 and bridged(j - 1, j):
            j -= 1
            left_lo = lit_runs[j][0]
        right_hi = lit_runs[k + 1][1]
        j = k + 1
        while j < len(lit_runs) - 1 and bridged(j, j + 1):
            j += 1
            right_hi = lit_runs[j][1]
        n_left_lit = np.count_nonzero(lit[left_lo:i0 + 1])
        n_right_lit = np.count_nonzero(lit[i1:right_hi])
        if n_left_lit < min_side or n_right_lit < min_side:
            continue
        # the image summed across the stripe, each side on its own panel's row
        wl = np.flatnonzero(lit[max(left_lo, i0 - 10):i0 + 1]) + max(left_lo, i0 - 10)
        wr = np.flatnonzero(lit[i1:min(right_hi, i1 + 11)]) + i1
        vl, vr = _med(st.v[wl]), _med(st.v[wr])
        s0 = max(i0 - 12, 0)
        s1 = min(i1 + 13, len(cols))
        R, centre, amb = _stripe_sums(image, cols, s0, s1, i0, i1, vl, vr)
        a, b = i0 - s0, i1 - s0  # hole bounds within R
        level_l = _med(R[max(a - 10, 0):max(a - 1, 1)])
        level_r = _med(R[b + 2:b + 12]) if b + 2 < len(R) else float(R[-1])
        inner = R[a:b + 1]
        m = a + int(np.argmin(inner))
        # the groove's own level, from the darkest pixels of the stripe's
        # centre rows: the minimum of the summed signal is not it where the
        # seam runs obliquely through the summed rows and the gap is narrow
        floor = min(float(np.min(centre[a:b + 1])) * (2 * _SUM_HALF + 1), float(R[m]))
        level = min(level_l, level_r)
        if not (level > 0 and floor < DARK_FRACTION * level):
            continue
        # a gap is dark across the stripe's rows over columns, not in one
        # speckle-dark pixel: a quarter of the break's inner columns (at least
        # two) must be dark in the summed signal (a speckle dropout, an ink line,
        # dim the stripe but leave its light there; the break of a seam crossed
        # obliquely also holds lit columns whose flanks the dark line spoils)
        if b - a >= 4 and np.count_nonzero(R[a + 1:b] < DARK_FRACTION * level) < min(max(2.0, 0.25 * (b - a - 1)), 3.0):
            continue
        # the edges, on the laser's own light where the ambient light under the
        # stripe can be told (else on the summed image as it is)
        if amb is not None:
            E = R - amb
            m_e = a + int(np.argmin(E[a:b + 1]))
            # the laser's own floor: nothing (the groove's light falls far off
            # the stripe's rows), unless some light is seen there
            e_floor = max(float(E[m_e]), 0.0)
            e_l = _med(E[max(a - 10, 0):max(a - 1, 1)])
            e_r = _med(E[b + 2:b + 12]) if b + 2 < len(E) else float(E[-1])
        else:
            E, m_e, e_floor, e_l, e_r = R, m, floor, level_l, level_r
        t_l = 0.5 * (e_l + e_floor)
        t_r = 0.5 * (e_r + e_floor)
        above_l = np.flatnonzero(E[:m_e] >= t_l)
        above_r = np.flatnonzero(E[m_e:] >= t_r)
        if len(above_l) == 0 or len(above_r) == 0:
            continue
        jl = int(above_l[-1])
        jr = m_e + int(above_r[0])
        ul = jl + (E[jl] - t_l) / max(E[jl] - E[jl + 1], 1e-9)
        ur = jr - (E[jr] - t_r) / max(E[jr] - E[jr - 1], 1e-9)
        width_px = ur - ul
        edge_px = (_edge_std(E, a, jl, t_l, e_l, True), _edge_std(E, b, jr, t_r, e_r, False))
        if width_px * mm_per_px < min_gap_mm:
            continue
        u_l = float(cols[s0] + ul)
        u_r = float(cols[s0] + ur)
        # panel points either side, clear of the edges
        pts = profile.points
        clear = edge_clear_mm * px_per_mm
        # the panel points reach fit_mm beyond the break's lit ends: where the seam
        # crosses the stripe at a shallow angle the dark line darkens the
        # stripe's flanks for millimetres beside the gap itself, and no point is
        # valid there
        reach_l = max(fit_mm * px_per_mm, u_l - cols[i0] + (fit_mm - edge_clear_mm) * px_per_mm)
        reach_r = max(fit_mm * px_per_mm, cols[i1] - u_r + (fit_mm - edge_clear_mm) * px_per_mm)
        cl = np.arange(left_lo, i0 + 1)
        cl = cl[lit[cl] & (cols[cl] <= u_l - clear) & (cols[cl] >= u_l - reach_l)]
        cr = np.arange(i1, right_hi)
        cr = cr[lit[cr] & (cols[cr] >= u_r + clear) & (cols[cr] <= u_r + reach_r)]
        if len(cl) < 3 or len(cr) < 3:
            # short panels (near the stripe's end or another seam): come closer to the edge
            clear = 0.5 * clear
            cl = np.arange(left_lo, i0 + 1)
            cl = cl[lit[cl] & (cols[cl] <= u_l - clear) & (cols[cl] >= u_l - reach_l)]
            cr = np.arange(i1, right_hi)
            cr = cr[lit[cr] & (cols[cr] >= u_r + clear) & (cols[cr] <= u_r + reach_r)]
            if len(cl) < 3 or len(cr) < 3:
                continue
        # the stripe's row at each edge, from a line through the panel's centres
        # (the nearest _ROW_FIT_MM of each panel: the line bends with the lens's
        # distortion and the skin, which a straight line over more would miss)
        near_l = cl[cols[cl] >= cols[cl].max() - (_ROW_FIT_MM - edge_clear_mm) * px_per_mm]
        near_r = cr[cols[cr] <= cols[cr].min() + (_ROW_FIT_MM - edge_clear_mm) * px_per_mm]
        v_el = _extrapolate(cols[near_l].astype(float), st.v[near_l], u_l)
        v_er = _extrapolate(cols[near_r].astype(float), st.v[near_r], u_r)
        edges = head.pixel_to_plane(np.array([[u_l, v_el], [u_r, v_er]]), profile.laser)
        e_l, e_r = edges[0], edges[1]
        yc = 0.5 * (e_l[1] + e_r[1])
        sel = np.concatenate([cl, cr])
        right = np.concatenate([np.zeros(len(cl), bool), np.ones(len(cr), bool)])
        fit = _robust_step_fit(pts[sel, 1], pts[sel, 2], right, yc, noise_mm)
        if fit is None:
            continue
        c0, c1, s, rms, keep, s_std = fit
        flush = s / math.sqrt(1.0 + c1 * c1)
        # edge points on the fitted panel surfaces (not the rounded edge itself)
        point = 0.5 * (e_l + e_r)
        contrast = 1.0 - floor / level
        nl, nr = int(np.count_nonzero(keep & ~right)), int(np.count_nonzero(keep & right))
        full = fit_mm - edge_clear_mm
        score = (min(1.0, nl / (0.8 * full * px_per_mm)) * min(1.0, nr / (0.8 * full * px_per_mm))
                 * min(1.0, contrast / 0.8) * math.exp(-max(rms - 2 * noise_mm, 0.0) / (5 * noise_mm)))
        quality = CrossingQuality(float(contrast), nl, nr, rms, float(min(max(score, 0.0), 1.0)),
                                  flush_u_mm=s_std / math.sqrt(1.0 + c1 * c1),
                                  edge_u_mm=(edge_px[0] * mm_per_px, edge_px[1] * mm_per_px))
        out.append(StripeCrossing(
            stripe=profile.laser, edge_left=e_l, edge_right=e_r, point=point,
            pixel=np.array([0.5 * (u_l + u_r), 0.5 * (v_el + v_er)]),
            flush_mm=float(flush), panel_slope=float(c1), quality=quality,
        ))
    return out


def _edge_std(E: np.ndarray, hole_end: int, j: int, t: float, level: float, left: bool) -> float:
    """Standard uncertainty (px) of one edge's half-level crossing (Type A, from the
    image): the panel's signal scatter beside the edge (robust, over the same 9
    columns its level is the median of), scaled to the half level (speckle and
    shot noise grow with the light: at the threshold about half the panel's),
    with the threshold's own scatter (half the median's, 1.25 sigma / 3), over the
    signal's slope where it crosses the threshold."""
    panel = E[max(hole_end - 10, 0):max(hole_end - 1, 1)] if left else E[hole_end + 2:hole_end + 12]
    if len(panel) < 3 or level <= 0:
        return math.nan
    sigma = 1.4826 * _med(np.abs(panel - _med(panel)))
    # the slope at the crossing, between pixels k and k + 1: the mean of the two
    # central differences beside it (exact on a straight edge, less noisy than the
    # one-pixel difference, which is as noisy as the signal it divides)
    k = j if left else j - 1
    if k - 1 >= 0 and k + 2 < len(E):
        slope = abs(float(E[k - 1] + E[k] - E[k + 1] - E[k + 2])) / 4.0
    else:
        slope = abs(float(E[k] - E[k + 1]))
    if slope <= 0:
        return math.nan
    at_threshold = sigma * min(max(t / level, 0.0), 1.0)
    return math.hypot(at_threshold, 0.5 * 1.25 * sigma / math.sqrt(len(panel))) / slope


# Lit points this far (mm) below the median of the panels around them are the
# groove's floor (1-3 mm down; sealant a few tenths), not a panel: far beyond a
# flush step's half (a few tenths of a mm) and the stripe's noise (hundredths).
_FLOOR_DROP_MM = 0.5
_FLOOR_WINDOW = 41  # lit points in the running median (~6 mm of stripe)


def _below_panels(z: np.ndarray, lit: np.ndarray) -> np.ndarray:
    """Lit columns whose height lies :data:`_FLOOR_DROP_MM` below the running
    median of the lit heights around them (the groove's floor seen through the gap)."""
    idx = np.flatnonzero(lit)
    out = np.zeros(len(z), bool)
    if len(idx) < _FLOOR_WINDOW:
        return out
    zl = z[idx]
    ref = median_filter(zl, size=_FLOOR_WINDOW, mode="nearest")
    out[idx] = zl < ref - _FLOOR_DROP_MM
    return out


def _stripe_sums(image: np.ndarray, cols: np.ndarray, s0: int, s1: int, i0: int, i1: int,
                 vl: float, vr: float) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The image summed across the stripe at band columns ``s0:s1`` around a hole
    (``i0``, ``i1``: its last lit columns), and the ambient light in that sum.

    Each side of the hole is summed on its own panel's stripe row (``vl``,
    ``vr``), over ``+-_SUM_HALF`` rows. The ambient light under the stripe is
    not seen there, but the flank rows above and below (:data:`_FLANK_ROWS`,
    clear of the stripe) see the same skin and the same dark gap, shifted
    along the row by the seam's slope in the image: the slope is had from
    where this gap's dark run lies in each flank, and each summed row's
    ambient is the two flanks shifted onto it (linear interpolation). The
    band's columns are consecutive image columns.

    Returns (sum, centre row, ambient), each of shape (s1 - s0,); the ambient
    is None where the flanks do not show this gap clearly (or lie outside the
    image): then the sum, laser and ambient together, is all there is.
    """
    H = image.shape[0]
    rl, rr = int(round(vl)), int(round(vr))
    f0, f1 = _FLANK_ROWS
    top, bottom = min(rl, rr), max(rl, rr)
    e0, e1 = max(s0 - _AMBIENT_REACH, 0), min(s1 + _AMBIENT_REACH, len(cols))
    n = e1 - e0
    c0 = int(cols[e0])
    r0 = top - f1
    inside = r0 >= 0 and bottom + f1 < H
    if inside:
        blk = image[r0:bottom + f1 + 1, c0:c0 + n].astype(np.float64)
    else:  # rows past the image's edge repeat its last row; no ambient from them
        blk = image[np.clip(np.arange(r0, bottom + f1 + 1), 0, H - 1), c0:c0 + n].astype(np.float64)
    j0, j1 = s0 - e0, s1 - e0
    jm = min(max(int(math.floor(0.5 * (i0 + i1))) - e0 + 1, j0), j1)  # first column of the right side
    h = _SUM_HALF
    if rl == rr:
        S = blk[rl - h - r0:rl + h + 1 - r0, j0:j1].sum(axis=0)
        C = blk[rl - r0, j0:j1]
    else:
        S = np.concatenate([blk[rl - h - r0:rl + h + 1 - r0, j0:jm].sum(axis=0),
                            blk[rr - h - r0:rr + h + 1 - r0, jm:j1].sum(axis=0)])
        C = np.concatenate([blk[rl - r0, j0:jm], blk[rr - r0, jm:j1]])
    if not inside:
        return S, C, None
    fl = blk[[0, -1]] + blk[[f1 - f0, -1 - (f1 - f0)]]  # (up, lo), each two rows summed
    level = float(np.add.reduce(fl[0])) / n  # the mean: the dark gap is a small part of it
    if not level >= 2.0 * _MIN_AMBIENT_DN:
        return S, C, np.zeros(len(S))  # no ambient light to speak of: the sum is the laser's
    v_up, v_lo = top - 0.5 * (f0 + f1), bottom + 0.5 * (f0 + f1)  # the flanks' mean rows
    # where this gap lies in each flank: the centroid of a dark run's darkness.
    # Its runs in the two flanks lie either side of the hole, in proportion to
    # their rows' distances from the stripe's (another gap, a rivet's rim, do
    # not), and are as dark as each other. A run the window cuts (no rise or
    # no fall within it) has no known centre and is left out
    w = np.maximum(0.6 * level - fl, 0.0)
    d = np.diff((w > 0).view(np.int8), axis=1)
    sides, at = np.nonzero(d)
    found = ([], [])
    x = np.arange(n, dtype=np.float64)
    start = [None, None]
    for sd, i, rise in zip(sides.tolist(), (at + 1).tolist(), (d[sides, at] > 0).tolist(), strict=True):
        if rise:
            start[sd] = i
        elif start[sd] is not None:
            p = start[sd]
            mass = float(w[sd, p:i].sum())
            found[sd].append((mass, float(w[sd, p:i] @ x[p:i]) / mass))
    centre = 0.5 * (i0 + i1) - e0
    v_c = 0.5 * (vl + vr)
    best = None
    for mu, cu in found[0]:
        for md, cd in found[1]:
            slope = (cd - cu) / (v_lo - v_up)  # du/dv of the seam in the image, px per row
            miss = abs(cu + (v_c - v_up) * slope - centre)
            if (0.5 * md <= mu <= 2.0 * md and abs(slope) <= _MAX_IMAGE_SLOPE and miss <= _FLANK_MISS_PX
                    and (best is None or miss < best[0])):
                best = (miss, slope)
    if best is None:
        return S, C, None
    slope = best[1]
    # each summed row's ambient: the two flanks shifted onto it along the seam
    # (a flank at row f, read for row r, at u - (r - f) slope)
    base = x[j0:j1] - rl * slope
    if rr != rl:
        base[jm - j0:] -= (rr - rl) * slope
    ks = (np.arange(-h, h + 1, dtype=np.float64) * slope)[:, None]
    amb = (np.interp(base + v_up * slope - ks, x, fl[0]).sum(axis=0)
           + np.interp(base + v_lo * slope - ks, x, fl[1]).sum(axis=0))
    return S, C, 0.25 * amb  # each flank is two rows summed, and the two flanks are averaged


def _extrapolate(u: np.ndarray, v: np.ndarray, u0: float) -> float:
    """Value at u0 of a straight line fitted to (u, v) by least squares."""
    n = len(u)
    um = float(u.sum()) / n
    vm = float(v.sum()) / n
    du = u - um
    sxx = float(du @ du)
    if n < 2 or sxx == 0:
        return vm
    return vm + float(du @ (v - vm)) / sxx * (u0 - um)
