"""Evaluation against simulation truth (simulation only).

For every image of a run: which seam leg the robot was on, the true position
error (distance from that leg to the image centre at x = b, and to O), the
true angle error between the heading and the leg, and whether the image is a
*straight-run image* — O at least 100 mm from both ends of its leg (and of
the straight piece it is on, where a seam bends smoothly), heading within 30°
of it — over which the headline figures are taken, as in the
reference experiment. Also the coverage of gap/flush readings along the seam
and the corners passed.

The frame it scores in is the truth's (``Truth.pose``): the base frame the
vision's head is given in. For a drawing's head that is the body (x along its
centre line); for a head calibrated on the robot it is the frame whose x axis
is the direction that robot really drives when told to go straight — the
rollers' sideways creep included, which the calibration measures and the
simulator knows (``SlipPlant.drive_direction``; ``sim.truth.truth_in_frame_of``).
Both turn about O, so the figures at O are the same; the heading and the
image centre x = b are those of that frame. Scoring a driving-frame head
against the body would count the creep angle (0.1-0.4 deg on ``realistic``
robots) as angle error and b times it as offset at the image centre, though
the robot then drives exactly along the seam.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from seamtrack.geometry import Pose2, wrap_angle
from seamtrack.sim.world import Segment, World

__all__ = [
    "STRAIGHT_END_MM",
    "STRAIGHT_HEADING",
    "ImageEval",
    "SeamProgress",
    "acquired_at",
    "corners_passed",
    "coverage",
    "evaluate_pose",
    "following",
    "stats",
]

STRAIGHT_END_MM = 100.0
STRAIGHT_HEADING = math.radians(30.0)
# The robot is placed off the seam and askew (the reference run: ~47 mm, ~20°);
# its figures are those of *following* the seam. The approach — from the start
# until the robot has first been on the seam (O within 5 mm, heading within 5°)
# and has then gone 50 mm along it — is left out, by the same rule for every
# controller.
ON_SEAM_MM = 5.0
ON_SEAM_HEADING = math.radians(5.0)
SETTLE_MM = 50.0


@dataclass(frozen=True)
class ImageEval:
    """Truth-based figures of one image."""

    seam: int  # index of the nearest seam (-1: none)
    leg: int
    s_mm: float  # arc length of O's nearest point on the seam
    position_error_mm: float  # |distance| from the leg to the image centre (b, 0)
    position_error_at_o_mm: float  # |distance| from the leg to O
    angle_error: float  # heading minus the leg's direction of travel, wrapped (rad)
    straight: bool


def _nearest(world: World, *points):
    """(seam, arc length, distance) of the nearest seam, for each point (one field for all)."""
    xy = np.asarray(points, dtype=np.float32).reshape(-1, 2)
    f = world.seam_field(xy[:, 0].copy(), xy[:, 1].copy())
    return [(int(f.seam[i]), float(f.s[i]), float(f.distance[i])) for i in range(len(xy))]


def evaluate_pose(world: World, pose: Pose2, b_mm: float) -> ImageEval:
    """Truth-based figures for a robot pose (world frame)."""
    if not world.seams:
        return ImageEval(-1, -1, math.nan, math.nan, math.nan, math.nan, False)
    centre = pose.apply([b_mm, 0.0])
    (k, s, d_o), (kc, sc, d_c) = _nearest(world, pose.xy, centre)
    seam = world.seams[k]
    leg = int(seam.leg_index(s))
    lo, hi = seam.leg_range(leg)
    s_leg = s + seam.length if (seam.closed and s < lo) else s
    tangent = seam.tangent_at(s)
    angle_error = float(wrap_angle(pose.yaw - math.atan2(tangent[1], tangent[0])))
    same_leg = kc == k and int(seam.leg_index(sc)) == leg
    if not same_leg:
        # the image centre is nearer another leg (round a corner): its distance to this leg's line
        p = seam.point_at(s)
        d_c = float(tangent[0] * (centre[1] - p[1]) - tangent[1] * (centre[0] - p[0]))
    # a straight run is on a straight piece: on a smoothly bending seam the bends count as
    # corners do (no pose puts both O and the image centre on an arc)
    piece, s_piece = seam.piece_at(s)
    on_segment = isinstance(piece, Segment) and (
        s_piece - piece.s0 >= STRAIGHT_END_MM and piece.s0 + piece.length - s_piece >= STRAIGHT_END_MM
    )
    straight = (
        s_leg - lo >= STRAIGHT_END_MM
        and hi - s_leg >= STRAIGHT_END_MM
        and on_segment
        and abs(angle_error) <= STRAIGHT_HEADING
    )
    return ImageEval(k, leg, s, abs(d_c), abs(d_o), angle_error, bool(straight))


class SeamProgress:
    """How far O has truly advanced along the seam, pose after pose.

    Summed step to step from O's arc position on its nearest seam (wrapped on
    a closed seam, so going round the start point counts on; moving back
    counts back); a pose near no seam, or on another seam than the last, adds
    nothing.
    """

    def __init__(self, world: World) -> None:
        self.world = world
        self.mm = 0.0
        self._last: tuple[int, float] | None = None

    def update(self, pose: Pose2) -> float:
        f = self.world.seam_field(np.array([pose.x], np.float32), np.array([pose.y], np.float32))
        k, s = int(f.seam[0]), float(f.s[0])
        if k >= 0:
            if self._last is not None and self._last[0] == k:
                ds = s - self._last[1]
                seam = self.world.seams[k]
                self.mm += math.remainder(ds, seam.length) if seam.closed else ds
            self._last = (k, s)
        return self.mm


def acquired_at(world: World, poses, b_mm: float) -> float | None:
    """The seam progress (mm, SeamProgress) at the first pose with O on the seam — within
    ON_SEAM_MM of it and heading within ON_SEAM_HEADING of its direction, the rule that ends the
    approach — or None if O never got there."""
    progress = SeamProgress(world)
    for pose in poses:
        done = progress.update(pose)
        e = evaluate_pose(world, pose, b_mm)
        if e.seam >= 0 and e.position_error_at_o_mm <= ON_SEAM_MM and abs(e.angle_error) <= ON_SEAM_HEADING:
            return done
    return None


def following(evals: list[ImageEval]) -> list[bool]:
    """Per image: whether the approach was over by then (see SETTLE_MM)."""
    out, s_on, done = [], None, False
    for e in evals:
        if not done and e.seam >= 0:
            if s_on is None and e.position_error_at_o_mm <= ON_SEAM_MM and abs(e.angle_error) <= ON_SEAM_HEADING:
                s_on = e.s_mm
            if s_on is not None and abs(e.s_mm - s_on) >= SETTLE_MM:
                done = True
        out.append(done)
    return out


def coverage(world: World, s_values, seam: int = 0, window_mm: float = 5.0) -> dict:
    """Length of a seam with a reading within ``window_mm``, over its length."""
    if not world.seams:
        return {"seam_mm": 0.0, "measured_mm": 0.0, "fraction": None}
    sm = world.seams[seam]
    L = sm.length
    s = np.sort(np.asarray(list(s_values), dtype=float))
    if s.size == 0:
        return {"seam_mm": L, "measured_mm": 0.0, "fraction": 0.0}
    grid = np.arange(0.0, L, 0.5)
    idx = np.searchsorted(s, grid)
    left = np.abs(grid - s[np.clip(idx - 1, 0, s.size - 1)])
    right = np.abs(s[np.clip(idx, 0, s.size - 1)] - grid)
    near = np.minimum(left, right)
    if sm.closed:  # readings near the start also cover the end, and back
        near = np.minimum(near, np.minimum(np.abs(grid + L - s[-1]), np.abs(s[0] + L - grid)))
    cells = np.diff(np.append(grid, L))  # 0.5 mm each, the last one what is left of the seam
    covered = float(cells[near <= window_mm].sum())
    return {"seam_mm": L, "measured_mm": covered, "fraction": covered / L}


def corners_passed(world: World, evals: list[ImageEval], *, follow_mm: float = 20.0) -> dict:
    """Corners after which the robot found and followed the next leg.

    A corner counts as passed when, after the robot was last on the leg
    before it, at least two images show it on the next leg, within
    ``follow_mm`` of it and heading within 30° of it.
    """
    total = sum(len(s.corners) for s in world.seams)
    passed = 0
    for k, seam in enumerate(world.seams):
        n_legs = seam.n_legs
        for ci in range(len(seam.corners)):
            # corner ci ends leg ci and starts the next one (on a closed seam leg n is leg 0)
            before = ci
            after = (ci + 1) % n_legs if seam.closed else ci + 1
            seen_before = False
            follows = 0
            done = False
            for e in evals:
                if e.seam != k:
                    continue
                if e.leg == before:
                    seen_before = True
                    follows = 0
                elif (
                    seen_before
                    and e.leg == after
                    and e.position_error_at_o_mm <= follow_mm
                    and abs(e.angle_error) <= STRAIGHT_HEADING
                ):
                    follows += 1
                    if follows >= 2:
                        done = True
                        break
            passed += done
    return {"total": total, "passed": passed}


def stats(values) -> dict:
    """max / rms / mean of absolute values (None for no values)."""
    v = np.abs(np.asarray(list(values), dtype=float))
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"max": None, "rms": None, "mean": None}
    return {"max": float(v.max()), "rms": float(np.sqrt(np.mean(v * v))), "mean": float(v.mean())}
