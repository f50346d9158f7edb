"""The reference method: stepwise seam tracking (DESIGN.md section 3).

Faithful to the published method, weak points included: it stops every
50 mm, corrects only at its samples, and searches blind (90° CCW, then 180°
CW) when no stripe sees the seam. Each picture is put in one of three cases
and answered with that case's adjustment:

single seam (each stripe crosses one seam line)
    1. move sideways by l, towards the seam, so that it crosses the image
       centre (x = b);
    2. turn by 90° - θ (CW when θ > 90°, CCW when θ < 90°);
    3. the image centre is not the rotation centre, so the seam now lies
       b·|sin(θ - 90°)| to the side: move sideways by b·sin(θ - 90°) (left
       after a CW turn, right after a CCW one).
double seam (a stripe crosses two lines: an acute corner ahead; θ and l of
the more deviated line, the next leg)
    1. move sideways by l;
    2. θ > 90°: turn CCW by 270° - θ; θ < 90°: turn CW by 90° + θ;
    3. after the CCW turn move right by b·sin(θ - 90°); after the CW turn
       move left by b·sin(90° - θ).
no seam
    turn CCW 90° and look; if still nothing, turn CW 180° and look; then the
    single-seam adjustment.

After each adjustment: 50 mm straight ahead, and the next picture.

Readings where the published text is silent (noted here, as a careful
re-implementer would choose):
- θ unknown (only one stripe crossed and no other evidence of the
  direction): no turn (θ taken as 90°), the sideways move only;
- a double seam whose next leg's direction is unknown is adjusted on the
  line that is known, as a single seam;
- after the 180° turn of a search still sees nothing, the seam is lost (a
  closed seam) or has ended (an open seam): the run stops, it never wanders;
- the run ends on a closed seam when odometry says the robot has turned once
  round (within 25°) and is back at the place of its first adjustment
  (within half a step along its heading).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

from seamtrack.geometry import Pose2, wrap_angle
from seamtrack.messages import Decision, Measurement, Move, SeamLine

__all__ = ["StepwiseParams", "StepwiseController", "single_seam_adjustment", "double_seam_adjustment"]

_HALF_PI = math.pi / 2


@functools.cache
def reference_image_centre_x_mm() -> float:
    """The reference head's image centre (stripe b) ahead of O, from its file (declared there once)."""
    from seamtrack.sensor.config import reference_head

    return float(reference_head().image_centre_x_mm)


@dataclass(frozen=True)
class StepwiseParams:
    """Parameters of the reference method."""

    step_mm: float = 50.0  # the sampling distance
    # the image centre's distance ahead of the rotation centre (default: the reference head file's)
    b_mm: float = field(default_factory=lambda: reference_image_centre_x_mm())
    closed_seam: bool = True  # the job: go once round a closed seam (False: follow to its end)
    close_turn_tol: float = math.radians(25.0)
    max_images: int = 2000

    def __post_init__(self) -> None:
        if not self.step_mm > 0 or not self.b_mm > 0:
            raise ValueError("step_mm and b_mm must be positive")


def single_seam_adjustment(theta: float | None, l_mm: float, b_mm: float) -> tuple[Move, ...]:
    """The single-seam adjustment for a line at angle theta (rad) and offset l (mm, left +)."""
    moves = [Move(left_mm=l_mm, why="single: seam to the image centre")]
    if theta is not None:
        moves.append(Move(yaw=_HALF_PI - theta, why="single: turn parallel to the seam"))
        moves.append(Move(left_mm=b_mm * math.sin(theta - _HALF_PI), why="single: l' = b sin(theta - 90)"))
    return tuple(m for m in moves if m.left_mm or m.yaw or m.forward_mm)


def double_seam_adjustment(theta: float, l_mm: float, b_mm: float) -> tuple[Move, ...]:
    """The double-seam adjustment for the next leg at angle theta (rad) and offset l (mm)."""
    moves = [Move(left_mm=l_mm, why="double: next leg to the image centre")]
    if theta > _HALF_PI:
        moves.append(Move(yaw=3 * _HALF_PI - theta, why="double: CCW 270 - theta"))
        moves.append(Move(left_mm=-b_mm * math.sin(theta - _HALF_PI), why="double: right by b sin(theta - 90)"))
    else:
        moves.append(Move(yaw=-(_HALF_PI + theta), why="double: CW 90 + theta"))
        moves.append(Move(left_mm=b_mm * math.sin(_HALF_PI - theta), why="double: left by b sin(90 - theta)"))
    return tuple(m for m in moves if m.left_mm or m.yaw or m.forward_mm)


def _offset(line: SeamLine, b_mm: float) -> float:
    """The line's offset l at the image centre; where the vision could not give it (its
    direction unknown and only the rear stripe crossing it), the lateral position of the
    crossing nearest the image centre: the only l there is, and what the method moves by."""
    if line.offset_mm is not None:
        return line.offset_mm
    if line.crossings:
        return min(line.crossings, key=lambda c: abs(c.x_mm - b_mm)).y_mm
    return line.point[1]


class StepwiseController:
    """The reference method's 8-step loop, one picture at a time.

    ``decide(measurement, pose)`` takes the Measurement of the picture just
    taken and the odometry pose at that moment, and returns the
    :class:`Decision`: the moves to make before the next picture.
    """

    name = "stepwise"
    continuous = False

    def __init__(self, params: StepwiseParams = StepwiseParams()) -> None:
        self.params = params
        self._search = 0  # 0: not searching; 1: turned CCW 90 already; 2: turned CW 180 too
        self._images = 0
        self._start: Pose2 | None = None
        self._turned = 0.0  # unwrapped heading change since the start (odometry)
        self._last_yaw: float | None = None
        self._adjusted = False  # made its first adjustment (and step) already

    # ------------------------------------------------------------------
    def decide(self, m: Measurement, pose: Pose2) -> Decision:
        p = self.params
        self._images += 1
        self._track_heading(pose)
        if self._images > p.max_images:
            return Decision(lost=True, note=f"stopped after {p.max_images} images")
        if self._start is not None and self._back_at_start(pose):
            return Decision(finished=True, note="back at the start after once round")
        if m.case == "none" or not m.seams:
            return self._no_seam()
        self._search = 0
        if m.case == "double":
            line = m.seams[0]
            if line.theta is not None:
                moves = double_seam_adjustment(line.theta, _offset(line, p.b_mm), p.b_mm)
                return self._then_step(moves, "double")
            known = [s for s in m.seams if s.theta is not None]
            line = known[0] if known else m.seams[0]
            return self._then_step(
                single_seam_adjustment(line.theta, _offset(line, p.b_mm), p.b_mm),
                "double read as single (next leg's direction unknown)",
            )
        line = m.seams[0]
        return self._then_step(single_seam_adjustment(line.theta, _offset(line, p.b_mm), p.b_mm), "single")

    # ------------------------------------------------------------------
    def _then_step(self, moves: tuple[Move, ...], note: str) -> Decision:
        self._adjusted = True
        return Decision(actions=tuple(moves) + (Move(forward_mm=self.params.step_mm, why="step"),), note=note)

    def _no_seam(self) -> Decision:
        if self._search == 0:
            self._search = 1
            return Decision(actions=(Move(yaw=_HALF_PI, why="search: CCW 90"),), search=True, note="no seam")
        if self._search == 1:
            self._search = 2
            return Decision(actions=(Move(yaw=-math.pi, why="search: CW 180"),), search=True, note="no seam")
        if self.params.closed_seam:
            return Decision(lost=True, note="no seam after the 90/180 search: lost")
        return Decision(finished=True, note="no seam after the 90/180 search: the seam has ended")

    def _track_heading(self, pose: Pose2) -> None:
        if self._last_yaw is not None:
            self._turned += float(wrap_angle(pose.yaw - self._last_yaw))
        self._last_yaw = pose.yaw
        if self._start is None and self._adjusted:
            # the first picture after the first adjustment and step: where "once round" is measured from
            self._start = pose
            self._turned = 0.0

    def _back_at_start(self, pose: Pose2) -> bool:
        p = self.params
        if self._start is None or not p.closed_seam or abs(self._turned) < 2 * math.pi - p.close_turn_tol:
            return False
        if abs(float(wrap_angle(pose.yaw - self._start.yaw))) > p.close_turn_tol:
            return False
        h = self._start.heading
        dx, dy = self._start.x - pose.x, self._start.y - pose.y
        ahead = dx * h[0] + dy * h[1]
        lateral = h[0] * dy - h[1] * dx
        return bool(ahead <= 0.5 * p.step_mm and abs(lateral) < 4 * p.step_mm)
