"""Ground truth of a pose: which seam legs each stripe crosses, where, and how.

Simulation only. The figures follow DESIGN.md section 2: ``theta`` is the
angle from the stripe's +y direction to the seam's forward-pointing
direction (90° aligned, < 90° the seam heads left); offsets are the seam's
lateral position (positive left) at the image centre x = b and at O; gap is
perpendicular to the seam; flush is the panel on the robot's right of the
seam minus the one on its left.
"""

from __future__ import annotations

import math

import numpy as np

from seamtrack.geometry import Pose2, Rigid3
from seamtrack.messages.truth import Truth, TruthCrossing, TruthSeam  # the record's types live there
from seamtrack.sensor.model import LaserPlane, SensorHead
from seamtrack.sim.world import Arc, Segment, World

__all__ = [
    "TruthCrossing",
    "TruthSeam",
    "Truth",
    "truth_at",
    "stripe_trace",
    "head_in_drive_frame",
    "head_in_body_frame",
    "truth_in_frame_of",
]

_TRACE_STEP_MM = 0.5


def stripe_trace(world: World, T_wb: Rigid3, laser: LaserPlane, step_mm: float = _TRACE_STEP_MM) -> np.ndarray:
    """Where a laser sheet meets the skin (at the panels' mid height): world points (N, 3)."""
    y = np.arange(-laser.half_length_mm, laser.half_length_mm + 1e-9, step_mm)
    n = laser.normal
    z = np.zeros_like(y)
    for _ in range(4):
        x = (laser.offset - n[1] * y - n[2] * z) / n[0]
        p_w = T_wb.apply(np.stack([x, y, z], axis=-1))
        surf = world.skin.height(p_w[:, 0], p_w[:, 1])
        # move the base-frame point along base z until it lies on the skin (tangent-plane step)
        z = z + (surf - p_w[:, 2]) / T_wb.R[2, 2]
    x = (laser.offset - n[1] * y - n[2] * z) / n[0]
    return T_wb.apply(np.stack([x, y, z], axis=-1))


def _cross2(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _intersections(trace_xy: np.ndarray, piece) -> list[tuple[float, float]]:
    """(index along the trace as a float, arc length on the piece) of each crossing."""
    p = trace_xy[:-1]
    r = trace_xy[1:] - p
    out = []
    if isinstance(piece, Segment):
        q = piece.a
        sv = piece.b - piece.a
        denom = _cross2(r, sv)
        ok = np.abs(denom) > 1e-12
        with np.errstate(divide="ignore", invalid="ignore"):
            t = _cross2(q - p, sv) / denom
            u = _cross2(q - p, r) / denom
        hit = ok & (t >= 0) & (t < 1) & (u >= 0) & (u <= 1)
        for i in np.flatnonzero(hit):
            out.append((i + t[i], piece.s0 + u[i] * piece.length))
    elif isinstance(piece, Arc):
        c, R = piece.centre, piece.radius
        f = p - c
        A = np.einsum("ij,ij->i", r, r)
        B = 2 * np.einsum("ij,ij->i", f, r)
        C = np.einsum("ij,ij->i", f, f) - R * R
        disc = B * B - 4 * A * C
        for sign in (-1.0, 1.0):
            with np.errstate(invalid="ignore"):
                t = (-B + sign * np.sqrt(np.maximum(disc, 0))) / (2 * A)
            hit = (disc >= 0) & (t >= 0) & (t < 1)
            for i in np.flatnonzero(hit):
                pt = p[i] + t[i] * r[i]
                ang = math.atan2(pt[1] - c[1], pt[0] - c[0]) - piece.start
                ang = (ang + math.pi) % (2 * math.pi) - math.pi
                if piece.sweep < 0:
                    ang = -ang
                if 0 <= ang <= abs(piece.sweep):
                    out.append((i + t[i], piece.s0 + ang * R))
    return out


def _lift(world: World, xy: np.ndarray) -> np.ndarray:
    return np.array([xy[0], xy[1], float(world.skin.height(xy[0], xy[1]))])


def head_in_drive_frame(head: SensorHead, angle: float) -> SensorHead:
    """``head`` (given in the body frame) re-expressed in the frame whose x axis is the direction
    the base really drives, ``angle`` (rad, CCW) from the body's x axis, about O."""
    from dataclasses import replace

    from seamtrack.geometry import rotation_xyz

    T = Rigid3(rotation_xyz(0.0, 0.0, -angle), np.zeros(3)) @ head.T_base_cam
    lasers = tuple(replace(l, yaw=l.yaw - angle) for l in head.lasers)
    return replace(head, T_base_cam=T, lasers=lasers, base_frame="driving")


def head_in_body_frame(head: SensorHead, angle: float) -> SensorHead:
    """A head given in the driving frame (``angle`` rad CCW from the body's x axis) re-expressed
    in the body frame: the inverse of :func:`head_in_drive_frame`."""
    from dataclasses import replace

    return replace(head_in_drive_frame(head, -angle), base_frame="body")


def truth_in_frame_of(
    world: World,
    true_head: SensorHead,
    body_pose: Pose2,
    *,
    vision_head: SensorHead,
    drive_direction: float,
    b_mm: float | None = None,
) -> Truth:
    """The truth of one capture in the base frame the vision's head is given in.

    ``true_head`` is the head as built, in the body frame (what renders); ``body_pose`` the body's
    TRUE pose. A head in the body frame is scored against the body; a head whose base x is the
    driving direction (``vision_head.base_frame == "driving"``, a calibrated head) against the
    frame turned by this robot's ``drive_direction`` about O: the pose, θ, the offsets and the
    crossings are then those of that frame — the image centre x = b lies on its x axis, the
    heading is the direction the robot drives in. Scoring such a head against the body would
    count the creep (a property of the wheels, not an error of tracking) as angle and offset
    error: b * creep at the image centre."""
    if vision_head.base_frame != "driving" or true_head.base_frame == "driving":
        return truth_at(world, true_head, body_pose, b_mm=b_mm)
    return truth_at(
        world, head_in_drive_frame(true_head, drive_direction), body_pose @ Pose2(0.0, 0.0, drive_direction), b_mm=b_mm
    )


def _leg_tangent(world: World, T_bw: Rigid3, k: int, leg: int, s: float) -> np.ndarray:
    """Unit tangent (base frame, xy) of seam ``k``'s leg ``leg`` at arc length ``s``, in the
    seam's own direction."""
    seam = world.seams[k]
    lo, hi = seam.leg_range(leg)
    if seam.closed and s < lo:
        s += seam.length  # the first leg wraps past the seam's start
    ta = T_bw.apply(_lift(world, seam.point_at(max(s - 1.0, lo))))
    tb = T_bw.apply(_lift(world, seam.point_at(min(s + 1.0, hi))))
    d = (tb - ta)[:2]
    out: np.ndarray = d / np.linalg.norm(d)
    return out


def _travel_signs(world: World, T_bw: Rigid3, found: dict[tuple[int, int], list], b: float) -> dict[int, int]:
    """Per seam: +1 where the robot travels it in the seam's own direction, -1 against it.
    The leg the robot travels is the one seen nearest its heading (base +x), as the
    vision's map takes it; the seam's other legs in view (a corner's next leg, running
    back) are travelled the same way round the seam."""
    best: dict[int, tuple[float, int]] = {}
    for (k, leg), hits in found.items():
        _name, pb, s = min(hits, key=lambda h: abs(h[1][0] - b))
        tx = float(_leg_tangent(world, T_bw, k, leg, s)[0])
        if k not in best or abs(tx) > best[k][0]:
            best[k] = (abs(tx), 1 if tx >= 0 else -1)
    return {k: sign for k, (_a, sign) in best.items()}


def truth_at(world: World, head: SensorHead, pose: Pose2, *, b_mm: float | None = None) -> Truth:
    """Ground truth for a robot pose, seen through the TRUE sensor head.

    ``b_mm`` is where the offset ``offset_mm`` is given: the image centre's x as
    designed (the calibrated head's), default the true head's front stripe.
    """
    T_wb = world.skin.base_frame(pose)
    T_bw = T_wb.inverse()
    b = head.image_centre_x_mm if b_mm is None else float(b_mm)
    found: dict[tuple[int, int], list] = {}
    for las in head.lasers:
        trace = stripe_trace(world, T_wb, las)
        trace_b = T_bw.apply(trace)
        lo, hi = trace[:, :2].min(axis=0), trace[:, :2].max(axis=0)
        for k, seam in enumerate(world.seams):
            for i in seam.pieces_near((lo[0], lo[1], hi[0], hi[1]), 1.0):
                piece = seam.pieces[i]
                for fi, s in _intersections(trace[:, :2], piece):
                    i = int(fi)
                    frac = fi - i
                    pb = trace_b[i] + frac * (trace_b[min(i + 1, len(trace_b) - 1)] - trace_b[i])
                    s = s % seam.length if seam.closed else s
                    leg = int(seam.leg_index(s))
                    found.setdefault((k, leg), []).append((las.name, pb, s))
    seams_out = []
    legs_per_stripe: dict[str, set] = {}
    travel = _travel_signs(world, T_bw, found, b)
    for (k, leg), hits in sorted(found.items()):
        seam = world.seams[k]
        # the leg's direction at the crossing nearest the image centre line x = b
        name, pb, s = min(hits, key=lambda h: abs(h[1][0] - b))
        t_travel = _leg_tangent(world, T_bw, k, leg, s)
        t_fwd = t_travel if t_travel[0] >= 0 else -t_travel
        phi = math.atan2(t_fwd[1], t_fwd[0])
        theta = math.pi / 2 - phi
        slope = t_fwd[1] / t_fwd[0] if abs(t_fwd[0]) > 1e-9 else math.copysign(1e9, t_fwd[1])
        offset_b = float(pb[1] + (b - pb[0]) * slope)
        offset_o = float(pb[1] + (0.0 - pb[0]) * slope)
        # flush as the robot sees it: its right panel minus its left one
        same_side = t_travel[0] > 0
        crossings = []
        for stripe, p, sc in sorted(hits, key=lambda h: (h[0], h[1][1])):
            f = float(seam.flush(sc))
            crossings.append(
                TruthCrossing(
                    stripe,
                    float(p[0]),
                    float(p[1]),
                    float(seam.gap(sc)),
                    f if same_side else -f,
                    float(sc),
                    travel[k] * f,
                )
            )
            legs_per_stripe.setdefault(stripe, set()).add((k, leg))
        seams_out.append(TruthSeam(seam.name, leg, theta, offset_b, offset_o, tuple(crossings)))
    counts = [len(v) for v in legs_per_stripe.values()]
    case = "none" if not counts else ("double" if max(counts) >= 2 else "single")
    # the more deviated leg first, as the reference method reads a double seam
    seams_out.sort(key=lambda t: -abs(t.theta - math.pi / 2))
    if case == "single":
        seams_out.sort(key=lambda t: abs(t.offset_mm))
    return Truth(pose, case, tuple(seams_out))
