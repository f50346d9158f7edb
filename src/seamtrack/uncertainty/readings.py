"""The budget of one reading, and of a fused one (docs/uncertainty.md).

Gap (wall to wall, perpendicular to the seam):

- Type A, edge localisation: each edge's standard uncertainty along the
  stripe from the vision (``CrossingQuality.edge_u_mm``: the signal's scatter
  beside the edge over its slope there), the two edges independent, projected
  on the seam's normal (times |sin theta|); 8 degrees of freedom each (the
  scatter is taken over 9 columns).
- Type B, calibration: the head's parameter covariance through the head
  model's Jacobians (:mod:`.calibration`), normal.
- Type B, edge break: the declared break's tolerance moves both optical edges
  together, uniform over +- ``edge_break_mm`` on the gap.
- Type B, pixel phase (a gap read with the ambient image's dark line): the
  half-level crossings' interpolation error for edges as sharp as the image
  shows them (:data:`PIXEL_PHASE`), normal.
- Type B, the edges' model (:data:`GAP_MODEL`): the gap's error at a place on
  frames with no noise beyond what the components above state there, normal.

Flush (right panel minus left, normal to the skin):

- Type A, the panels' fit: the step's standard uncertainty from the fit
  (``CrossingQuality.flush_u_mm``: residuals, their correlation along the
  stripe, the points' spread), with n_eff - 4 degrees of freedom (n_eff: the
  fit's points over the residuals' integrated autocorrelation).
- Type A, the ambient texture under the stripe (``CrossingQuality.flush_texture_u_mm``,
  :data:`TEXTURE`): the paint's grain under ambient light curves the background
  the centre extractor takes as straight under the stripe; read from the rows
  beside the stripe (:mod:`seamtrack.vision.background_texture`), normal, its
  autocovariance resting on hundreds of columns (taken as known).
- Type B, calibration, as for the gap.
- Type B, the panels' model (:data:`PANEL_MODEL`): the method's own error at a
  place, which no residual shows and which repeats wherever the robot reads
  that place, normal.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

from seamtrack.messages.measurement import Measurement
from seamtrack.sensor.model import SensorHead
from seamtrack.uncertainty.budget import Component, ReadingUncertainty, combine
from seamtrack.uncertainty.calibration import CalibrationSensitivity, calibration_sensitivity

__all__ = [
    "crossing_uncertainty",
    "attach_uncertainty",
    "fused_uncertainty",
    "EDGE_DOF",
    "DARK_LINE",
    "PIXEL_PHASE",
    "PANEL_MODEL",
    "PANEL_MODEL_U_MM",
    "GAP_MODEL",
    "GAP_MODEL_U_MM",
    "TEXTURE",
    "MAP_DIRECTION",
    "STRIPES_DIRECTION",
]

#: Degrees of freedom of one edge's Type A scatter: taken over 9 panel columns.
EDGE_DOF = 8.0
#: The Type A component of a gap read with the ambient image's dark line (its width over
#: +-6 mm of seam about the crossing, weighted with the stripe's edges). Neighbouring
#: frames of one stretch read nearly the same 12 mm of line, so its error (the line's
#: own structure, the paint's texture at its edges) is in every one of them: in a fused
#: reading it does not average down.
DARK_LINE = "edges_and_dark_line"
#: The Type B component of a gap read with the ambient image's dark line from the
#: pixels' phase against its edges (:mod:`seamtrack.vision.edge_sampling`): the same
#: for every station of the line and, the robot holding the seam under the camera,
#: for the frames of a stretch; normal (its distribution over the phases is narrower-
#: tailed than a normal of the same RMS: the normal's 95 % point covers it).
PIXEL_PHASE = "dark_line_pixel_phase"
#: The Type B component of a flush from the panels' model: the flush's error on frames
#: with no noise at all (no speckle, no read noise, the true head), where the fit's
#: residuals say nothing: the panels' fit against the skin's true shape (rivet rims
#: inside the 25 mm fit, the paint's texture under the stripe), the stripe centres'
#: error with the line's place in the pixels. It depends on the place, not the frame:
#: frames of one stretch share it, and it does not average down in a fused reading.
PANEL_MODEL = "flush_panel_model"
#: The Type B component of a gap from the edges' model: the gap's error on frames with
#: no noise (no speckle, no read noise, the true head, the edge break as declared) beyond
#: the Type A and pixel phase the budget states for them: the half-level edges against
#: the walls under the optics' blur, with the groove floor's and walls' light in the
#: break; the declared break's first-order correction; the edges' sub-pixel place where
#: the phase model does not reach it. It depends on the place and the light, not the
#: frame: frames of one stretch share it, and it does not average down in a fused reading.
GAP_MODEL = "gap_edge_model"
#: Its standard uncertainty (mm): the error's RMS beyond the stated parts, per condition,
#: over floor reflectance 0-0.3 x blur 0.6 and 0.9 px x ambient 0.45 and 0.8, on 1280
#: crossings of tracking poses on the four worlds with seams
#: (``python benchmarks/bench_gap_model.py --per-world 10``,
#: docs/benchmarks/gap-model-2026-12-25.json: 0.0057 mm; the error's RMS itself 0.0072).
#: Measured on readings with ambient light; a gap read on the stripe alone carries it
#: too, beside its edges' speckle-driven Type A (~0.05 mm), which it barely moves.
GAP_MODEL_U_MM = 0.0057
#: The Type A component of a flush from the ambient light's texture under the stripe.
TEXTURE = "ambient_texture"
#: Its standard uncertainty (mm): the RMS flush error on 322 crossings of 160 `ideal`
#: single-seam frames of the four built-in worlds with seams
#: (``python benchmarks/bench_flush_model.py``: 0.0032 mm; `straight`, rivet rows 20 mm
#: from the seam inside the fit, 0.0042; the reference piece 0.0033). Below the speckle's
#: scatter under ``harsh`` (~0.02 mm), a third of it on ``realistic`` (~0.010 mm).
PANEL_MODEL_U_MM = 0.0032
#: The Type B component of a lone crossing's gap read across the direction the robot's
#: map expects (:class:`seamtrack.messages.SeamHint`, ``SeamLine.gap_theta``), not one
#: the picture showed: the gap's change per radian (``CrossingQuality.gap_per_rad_mm``,
#: about the break's length along the stripe times cos(theta)) times that direction's
#: standard uncertainty. The map's direction belongs to the stretch the robot follows,
#: the same in its frames: it does not average down. Near square across (following,
#: theta ~90 deg) it is a few ten-thousandths of a mm.
MAP_DIRECTION = "map_direction"
#: The Type A component of a gap read across a direction through the two stripes'
#: crossings (``SeamLine.theta_u``, their break centres' scatter over the stripes' 5 mm):
#: the same sensitivity, ``CrossingQuality.gap_per_rad_mm``. A centre is the mean of a break's
#: two edges, its length their difference: for independent edges the two errors are
#: uncorrelated, so this adds to the edges' own term. It changes with the frame.
STRIPES_DIRECTION = "stripes_direction"
#: Readings a stretch needs for its observed spread to overrule the model's Type A
#: (the fusion's own threshold for rejecting outliers by the spread: fewer say too little).
MIN_OBSERVED = 6


def crossing_uncertainty(
    crossing: Any,
    theta: float | None,
    sens: CalibrationSensitivity,
    *,
    edge_break_mm: float = 0.0,
    theta_u: float = 0.0,
    theta_from_map: bool = False,
) -> tuple[ReadingUncertainty | None, ReadingUncertainty]:
    """(gap, flush) uncertainty of one :class:`~seamtrack.messages.Crossing` of a line at ``theta``.

    ``edge_break_mm`` is the half-width of the declared edge break's tolerance on the
    gap (both edges: :attr:`seamtrack.vision.EdgeBreak.gap_tolerance_mm`). The gap's is
    None where the crossing has no gap (its direction unknown). ``theta_u``: the standard
    uncertainty of the direction the gap was read across, which moves a stripe's gap by
    ``CrossingQuality.gap_per_rad_mm`` per radian (about the break's length times
    cos(theta)). The picture's own
    (two stripes' crossings, :attr:`seamtrack.messages.SeamLine.theta_u`:
    :data:`STRIPES_DIRECTION`, Type A) or, with ``theta_from_map``, the robot's map's
    (:attr:`seamtrack.messages.SeamLine.gap_theta`: :data:`MAP_DIRECTION`, Type B).
    """
    q = crossing.quality
    gap_along = crossing.width_along_mm if crossing.gap_mm is not None else None
    ub_gap, ub_flush = sens.u(crossing.stripe, crossing.y_mm, gap_along, crossing.flush_mm)
    # flush
    n = q.n_left + q.n_right
    naive = q.fit_rms_mm * math.sqrt(1.0 / max(q.n_left, 1) + 1.0 / max(q.n_right, 1))
    tau = (q.flush_u_mm / naive) ** 2 if naive > 0 and math.isfinite(q.flush_u_mm) else 1.0
    dof_f = max(n / max(tau, 1.0) - 4.0, 1.0)  # four parameters: level, slope, curvature, step
    flush = combine(
        [
            Component("fit", "A", _finite(q.flush_u_mm), "normal", dof_f),
            Component(TEXTURE, "A", _finite(q.flush_texture_u_mm), "normal"),
            Component("calibration", "B", ub_flush),
            Component(PANEL_MODEL, "B", PANEL_MODEL_U_MM),
        ]
    )
    if crossing.gap_mm is None or theta is None:
        return None, flush
    s = abs(math.sin(theta))
    if math.isfinite(q.gap_u_mm):
        # the vision combined the stripe's gap with the ambient image's width: its own Type A
        # (many stations and columns behind it: taken as normal)
        ua, dof_a, name = q.gap_u_mm, math.inf, DARK_LINE
    else:
        el, er = (_finite(v) for v in q.edge_u_mm)
        ua = math.hypot(el, er) * s
        dof_a = (ua**4 / (((el * s) ** 4 + (er * s) ** 4) / EDGE_DOF)) if ua > 0 else math.inf
        name = "edges"
    comps = [
        Component(name, "A", ua, "normal", dof_a),
        Component("calibration", "B", ub_gap * s),
        Component("edge_break", "B", edge_break_mm / math.sqrt(3.0), "uniform"),
        Component(GAP_MODEL, "B", GAP_MODEL_U_MM),
    ]
    if math.isfinite(q.gap_phase_u_mm):
        comps.append(Component(PIXEL_PHASE, "B", q.gap_phase_u_mm))
    if theta_u > 0 and math.isfinite(q.gap_per_rad_mm):
        u_dir = q.gap_per_rad_mm * theta_u
        name, kind = (MAP_DIRECTION, "B") if theta_from_map else (STRIPES_DIRECTION, "A")
        comps.append(Component(name, kind, u_dir))
    gap = combine(comps)
    return gap, flush


def _finite(v: float) -> float:
    return float(v) if v is not None and math.isfinite(v) else 0.0


def attach_uncertainty(measurement: Measurement, head: SensorHead, *, edge_break_mm: float = 0.0) -> Measurement:
    """The :class:`~seamtrack.messages.Measurement` with every crossing's ``gap_u`` and ``flush_u`` set."""
    if not measurement.seams:
        return measurement
    sens = calibration_sensitivity(head)
    seams = []
    for line in measurement.seams:
        if not line.crossings:
            seams.append(line)
            continue
        cs = []
        # the gap is read across the line's own direction, or a lone crossing's across the map's
        # (SeamLine.gap_theta): propagated across that direction, with its uncertainty where stated
        # (the two stripes' crossings' for a line they made, the map's; an ambient line's tangent
        # over tens of mm is far surer than either and states none)
        own = line.theta is not None
        theta = line.theta if own else line.gap_theta
        theta_u = line.theta_u if own else line.gap_theta_u
        for c in line.crossings:
            g, f = crossing_uncertainty(
                c,
                theta,
                sens,
                edge_break_mm=edge_break_mm,
                theta_u=theta_u if math.isfinite(theta_u) else 0.0,
                theta_from_map=not own,
            )
            cs.append(replace(c, gap_u=g, flush_u=f))
        seams.append(replace(line, crossings=tuple(cs)))
    return replace(measurement, seams=tuple(seams))


def fused_uncertainty(
    members: list[ReadingUncertainty], spread_mm: float, n: int, independent: int | None = None
) -> ReadingUncertainty | None:
    """The uncertainty of the mean of ``n`` raw readings of one stretch, ``independent`` of
    them (default all) read on distinct skin.

    Type A averages down: the mean's is sqrt(sum u_A^2) / n (independent
    frames: the speckle, the pixels and the edges differ from frame to frame)
    times sqrt(n / independent) where fewer than all lie apart on the skin
    (a robot standing still, or creeping, reads one line of skin in many
    frames: the same speckle, frozen while the skin does not move, and the
    same paint; their mean knows no more than one of them),
    except the part read on the ambient image's dark line (:data:`DARK_LINE`),
    which the stretch's frames share and which stays at the members' mean; or
    the stretch's observed spread / sqrt(n) where that is larger and rests on
    :data:`MIN_OBSERVED` readings or more (the model missed something the readings
    show: the seam's own variation within the stretch, an outlier kept; the spread
    of fewer is too uncertain to overrule the model by: with n - 1 degrees of
    freedom its own coverage factor would be 4.3 for three readings, 12.7 for two).
    The Type B parts — the calibration's, the edge break's, the edges' model,
    the pixels' phase against the dark line's edges — are the same error in every reading of the
    stretch: they do not average down (each keeps its name, at its mean over
    the members).
    """
    if not members or n < 1:
        return None
    k = n if independent is None else max(1, min(independent, n))
    shared = [math.sqrt(sum(c.u_mm**2 for c in m.components if c.kind == "A" and c.name == DARK_LINE)) for m in members]
    own2 = [m.part("A") ** 2 - sh**2 for m, sh in zip(members, shared, strict=True)]
    own = math.sqrt(max(sum(own2), 0.0)) / len(members) * math.sqrt(n / k)
    ua_model = math.hypot(sum(shared) / len(members), own)
    ua_obs = spread_mm / math.sqrt(k) if k > 1 else 0.0
    dofs = [c.dof for m in members for c in m.components if c.kind == "A" and math.isfinite(c.dof)]
    if k >= MIN_OBSERVED and ua_obs > ua_model:
        ua, dof = ua_obs, float(k - 1)
    else:
        ua, dof = ua_model, (sum(dofs) * k / n if dofs else math.inf)
    comps = [Component("mean", "A", ua, "normal", max(dof, 1.0))]
    # each Type B component by name, at the members' mean (a name a member lacks counts 0 there)
    names = list(dict.fromkeys(c.name for m in members for c in m.components if c.kind == "B"))
    for name in names:
        parts = [next((c for c in m.components if c.kind == "B" and c.name == name), None) for m in members]
        dist = next(c.distribution for c in parts if c is not None)
        u = sum(c.u_mm for c in parts if c is not None) / len(members)
        if u > 0:
            comps.append(Component(name, "B", u, dist))
    return combine(comps)
