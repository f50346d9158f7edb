"""The project's own tracker: continuous holonomic seam following.

It never stops to look. At every frame it places what the stripes saw into
a local map of the seam in the odom frame (:mod:`seamtrack.control.seam_map`)
and steers O along the mapped seam with the Mecanum base's three freedoms at
once: sideways to close the lateral error, yaw to close the heading error,
forward at a speed set by what lies ahead. Because the stripes run 65–70 mm
ahead of O, the map holds the seam where O is about to be, and a corner is
seen — and located, with the next leg's direction — before O reaches it: O
runs up to the corner, turns in place onto the next leg and goes on. Only
when the seam ends without a next leg in sight does it search, briefly and
near where the seam was last seen (a bounded turn either way); if that
fails it stops — at the end of an open seam that is the end of the run.

It is a state machine (:class:`Mode`), one handler per mode:

``ACQUIRE``
    First sight: line up on the seam in place (sideways and turning), creep
    on once nearly there, go once settled → ``FOLLOW``.
``FOLLOW``
    Steer along the mapped seam at speed; a corner located ahead is run up
    to (the stripes' centre stopping over it) → ``TURN``; the leg seen to
    end with no next leg known → ``TO_END``.
``TURN``
    Turn in place about the corner under the stripes' centre until the next
    leg lies square under the stripes → ``FOLLOW`` on the next leg.
``TO_END``
    Run up to the last point seen of the leg; there → ``SEARCH``. The leg seen
    again under the stripes, running on past that point (a line past it needs
    a later picture's further on: :meth:`SeamMap.add`'s ``past_end``) → ``FOLLOW``.
``SEARCH``
    A bounded search round where the seam was last seen; a corner found
    (and plausible, as one ahead must be) → ``TURN``; nothing → the run ends
    (lost on a closed seam, finished on an open one).

At the end of an open seam there is nothing to search for when the camera
has seen the seam end: the ambient image showed the line stop ahead with no
other line leaving it, and then the stripes passed that point and crossed
nothing. The run ends there, a few pictures after the stripes measured the
last of the seam. Only with no ambient image (stripes alone, where a
right-angle corner's next leg, parallel to the stripes, is invisible too)
does an open seam's end take the bounded search.

Every tuning number is a field of :class:`ContinuousParams`, with its reason;
the stripes' positions come from the sensor head (:meth:`ContinuousParams.from_head`).
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from seamtrack.control.seam_map import Corner, LineObs, PastEnd, SeamMap, Vec, corners_of, observations_of
from seamtrack.geometry import Pose2, fit_line, wrap_angle
from seamtrack.messages import Decision, Drive, Measurement, SeamAhead
from seamtrack.robot.mecanum import MotionLimits
from seamtrack.robot.odometry import OdometryNoise
from seamtrack.sensor.model import SensorHead

__all__ = ["ContinuousController", "ContinuousParams", "Mode"]

_deg = math.radians


class Mode(enum.Enum):
    """What the continuous tracker is doing (see the module docstring)."""

    ACQUIRE = "acquire"
    FOLLOW = "follow"
    TURN = "turn"
    TO_END = "to_end"
    SEARCH = "search"


@functools.cache
def reference_stripe_xs_mm() -> tuple[float, ...]:
    """The reference head's stripes' distances ahead of O, from its file (declared there once)."""
    from seamtrack.sensor.config import reference_head

    return tuple(float(laser.x_mm) for laser in reference_head().lasers)


@functools.cache
def reference_stripe_half_length_mm() -> float:
    """How far the reference head's shortest stripe reaches to each side of the centre line (its file's)."""
    from seamtrack.sensor.config import reference_head

    return min(float(laser.half_length_mm) for laser in reference_head().lasers)


@dataclass(frozen=True)
class ContinuousParams:
    """Gains, limits and thresholds of the continuous tracker (mm, rad, s).

    The defaults are the reference robot's and head's; :meth:`from_head`
    takes the stripes from a sensor head and the speeds from the base's
    motion limits, which is how a run builds it.
    """

    # --- motion limits (the base's: from_head takes them from its MotionLimits) ---
    speed: float = 120.0  # forward speed on straight runs (mm/s)
    accel: float = 250.0  # deceleration planned into a corner or a leg's end (mm/s^2)
    omega_max: float = _deg(60.0)  # turn rate at corners (rad/s)
    yaw_accel: float = _deg(180.0)  # angular deceleration planned into the end of a turn (rad/s^2)
    max_speed_lateral: float = 80.0  # sideways speed bound while steering (mm/s)
    # --- the head: where the stripes are (from_head takes them from the head) ---
    # each stripe's distance ahead of O (default: the reference head file's)
    stripe_xs_mm: tuple[float, ...] = field(default_factory=lambda: reference_stripe_xs_mm())
    # how far the stripes reach to each side of the centre line (the shortest's; default: the reference head's)
    stripe_half_length_mm: float = field(default_factory=lambda: reference_stripe_half_length_mm())
    # --- the camera: the controller's clock ticks once a picture ---
    frame_period_s: float = 0.04  # time between pictures, the mission's frame period
    # --- steering gains ---
    k_lateral: float = 4.0  # 1/s: sideways speed per mm of lateral error (closes it in ~0.25 s)
    k_heading: float = 4.0  # 1/s: yaw rate per rad of heading error
    k_corner: float = 3.0  # 1/s: pull of the corner back under the stripes while turning (and O while searching)
    # A Mecanum base told to drive straight creeps sideways by a fraction of its travel (its rollers' play
    # and wear; realistic 0.5 %, 1 sigma), which odometry does not see: a proportional lateral loop holds
    # it at creep x speed / k_lateral (0.15 mm at 120 mm/s, 0.5 mm at 400). The tracker learns it from
    # its own lateral error per mm driven (integral action over distance, d creep = y0 ds / D^2) and feeds
    # it forward. D = 100 mm: learned over a few hundred mm of a leg, damped (k_lateral D / 2v >= 0.5) up
    # to 400 mm/s. (The yaw drift per mm is held at under 0.02 deg at 120 mm/s by the heading loop alone.)
    creep_distance_mm: float = 100.0
    creep_max: float = 0.03  # more creep than 3 % of the travel is a wheel fault, not the rollers' play
    # --- the map ---
    window_mm: float = 35.0  # half-length of the map window fitted round O: a few stripe spacings, short of a bend
    # Where the map expects the seam under the stripes in the next picture (Decision.seam_ahead: the
    # vision reads a lone crossing's gap across that direction) it says so only following a leg with no
    # corner within this far (mm, along the leg) of the stripes, ahead (known) or behind (just turned at):
    # a crossing near a vertex may hold the next leg's groove, whose direction the map does not give. A
    # stripe's break is at most a few mm long along the leg, the stripes 5 mm apart.
    ahead_corner_clear_mm: float = 20.0
    # ... and its direction's standard uncertainty is at least this (rad): the map's points carry the base's
    # sideways creep, which odometry does not see (realistic 0.5 %, 1 sigma: 0.29 deg), less what the
    # tracker learned of it; the floor takes it whole. Near square across, the gap does not feel it at all
    ahead_heading_u_min: float = _deg(0.3)
    # stripes alone, the direction steered on straight ahead is the mean of this many pictures' (0.4 s at
    # 25 Hz): a picture's, through two crossings 5 mm apart, is a few tenths of a degree off; ten of them
    # a third of that, and a straight leg's direction does not change in 0.4 s
    stripes_direction_pictures: int = 10
    steady_turn_rate: float = _deg(8.0)  # turning slower than this, odometry keeps up with the camera: its points map
    next_leg_fades_s: float = 1.0  # a next leg not seen again for this long is forgotten (a glimpse at one corner
    #                                 is no guide to the next one): 120 mm of travel at full speed
    extrapolate_points: int = 40  # at first sight, the last points seen that the line ahead is fitted to
    extrapolate_min_points: int = 4  # ... at least this many ...
    extrapolate_min_spread_mm: float = 8.0  # ... spread over more than the stripes' 5 mm, or the direction seen is used
    # ... and running within this of the directions seen (their noise is about a degree, a fit's over 8 mm of
    # points a few degrees): a fit further off spans two lines or odometry's drift, and the direction seen is used
    extrapolate_within: float = _deg(10.0)
    across_cos: float = 0.2  # a line closer than acos(0.2) = 78 deg to across the robot: its lateral error is read at O
    # --- first sight (ACQUIRE) ---
    approach_speed: float = 30.0  # forward speed while closing in on the seam (mm/s)
    settled_lateral_mm: float = 0.3  # lined up: O this close to the seam line (the stripes' noise, ~0.1 mm, x 3) ...
    settled_heading: float = _deg(0.3)  # ... and the heading this close to it: then full speed
    approach_lateral_mm: float = 1.0  # nearly lined up (creep on at approach_speed): this close ...
    approach_heading: float = _deg(1.0)  # ... and this well aligned; further off it lines up standing
    acquire_lateral_fraction: float = 0.5  # sideways limit while lining up, of max_speed_lateral, and ...
    acquire_turn_slowdown: float = 3.0  # ... turn-rate limit omega_max / this: the stripes must keep the seam in view
    start_lateral_mm: float = 1.0  # "once round" is measured from the first point where O is on the seam within this
    # --- bends ---
    bend_window_mm: tuple[float, float] = (-20.0, 10.0)  # map points from 20 mm behind O to 10 mm past the stripes
    bend_min_points: int = 12  # ... at least this many, ...
    bend_min_span_mm: float = 40.0  # ... spanning this far, decide whether O-to-stripes is straight
    bend_fit_rms_mm: float = 0.3  # a parabola fitting them this well (the points' scatter) ...
    # ... with a radius under 2 m is a real bend: steer on the map, not the view
    bend_min_curvature: float = 1.0 / 2000.0
    curvature_lookahead_mm: float = 30.0  # the map's direction this far ahead of O gives the curvature fed forward
    curvature_floor: float = 1.0 / 5000.0  # flatter than a 5 m radius is straight (the map's noise)
    # --- corners ---
    corner_creep_speed: float = 2.0  # mm/s above the stopping speed, so that the run-up never stalls short of it
    at_corner_mm: float = 0.5  # the stripes' centre within this of the corner (along the leg): turn
    late_turn_mm: float = 30.0  # a corner seen this far behind the stripes' centre is turned about from there
    # a corner further than this x late_turn_mm from its place (odometry drift): turn about O
    far_corner_factor: float = 3.0
    min_leg_mm: float = 20.0  # a corner closer than this to the last one is the last one seen again
    corner_turns: tuple[float, float] = (_deg(10.0), _deg(160.0))  # turns believed (corners of 170 to 20 deg)
    corner_behind_mm: float = 5.0  # a corner more than this behind O is no corner ahead
    corner_past_last_mm: float = 90.0  # a corner further than this past the leg's last point seen is a line far off
    corner_min_pictures: int = 2  # one odd line (a stripe lying along a gap, say) is no corner
    # A seam never runs back over itself: a next leg that runs back along a leg already followed (its
    # travel within 180 deg less the sharpest corner believed, corner_turns, of that leg's reversed) is
    # that leg found again, by a search or a turn that overshot sweeping the stripes back onto the
    # line it came by (`randomized` seed 5: a -149 deg turn at a -80 deg corner, then a search that took
    # the leg before it the other way round; odometry and the planned turns then both read once round
    # after 2 of 9 corners, 18 % of the seam measured). Its line lies within odometry's drift of the old
    # one: 4 sigma of a whole search's 300 deg in place (robot file: rotation_frac 2.5 % at 90 deg, 16 deg)
    # over the ~100 mm from where the robot turned to the stripes, 28 mm. A leg followed that does so ends
    # the run, lost; the leg just left aside (at a sharp corner the two legs run side by side, parting
    # slowly, and odometry's drift in the turn can put them within the angle: a retrace onto it would be
    # a turn of about 180 deg, which no corner is). A U-shaped seam whose legs lie closer than this would
    # be taken for one.
    retrace_mm: float = 30.0
    # A corner ahead is held only while its next leg stays in sight where the stripes must cross it. A seam's
    # leg is hundreds of mm long: once the next leg's crossing is due on the stripes (the leg, a ray from the
    # corner, reaches their line within their reach, clear of the current leg's crossing) it is there in
    # picture after picture up to the corner. A marker line or a scratch (5-40 mm) the vision took for a
    # line in a picture or two is not, and its line produced meets the leg far ahead, where a turn onto it
    # leaves the seam. The vision misses a crossed seam in single pictures or short bursts (its speckle
    # renews every ~0.5 mm of travel): this many pictures running with the next leg due and unseen
    # (0.2 s, 24 mm at full speed) and the corner is dropped, with the line it came from.
    corner_unseen_pictures: int = 5
    # ... and at the corner, where the turn is committed to, this many will do: near the corner the next
    # leg's crossing comes within next_leg_clear_mm of the current leg's and is no longer due, so a line
    # first seen 20-30 mm short of the corner is run up to in 4-5 pictures, too few to reach the count
    # above (`harsh` seed 2: a marker line 47 mm to the side seen in two pictures, due and unseen in the
    # next three, turned onto at -119 deg and the seam lost). Three pictures with the leg due and unseen
    # since it was last seen (14 mm at the default 120 mm/s, less braking; pictures where it is not due
    # do not count either way) are no short burst of misses; a true corner passed up costs a search at
    # the leg's end, a mark turned onto the seam
    corner_unseen_at_turn: int = 3
    # ... due this far along a stripe from the current leg's crossing (two holes closer than a few mm merge
    # into one, docs/vision-family-diagnosis.md) ...
    next_leg_clear_mm: float = 10.0
    next_leg_reach_margin_mm: float = 10.0  # ... and this far inside the stripes' ends (dimmed by roll-off)
    # --- turning (TURN) ---
    next_leg_within: float = _deg(30.0)  # a line within this of the next leg's travel is the next leg
    next_leg_square: float = _deg(15.0)  # ... and once this square under the stripes, it says how far is left to turn
    # ... if it runs within this of the corner turned about (the next leg starts there; a turn in place drifts
    # odometry by millimetres): a line crossing the stripes tens of mm to the side is another line
    next_leg_through_mm: float = 15.0
    # ... and if it agrees with odometry on where the leg lies, as the map planned it before the turn.
    # A turn in place drifts odometry by the fraction the robot file states of what it turned
    # (`odometry`: rotation_frac at correlation_rad, growing like the square root of the turn): 2.7 deg
    # one sigma on a 130 deg turn (the whole turn's, for every picture of it: a bound, not a track of
    # what is turned so far). A picture that says the turn is 23 deg shorter than that is a misread (a
    # stripe's crossing placed in the middle of a hole that runs along the last leg to the corner,
    # paired with the next leg's on the other stripe), and taken, it ends the turn short of the leg.
    # Held within this many sigmas (of the drift and the pictures' error, below, together): wider than
    # any drift the robot believes in, and a picture refused costs nothing (the turn goes on by
    # odometry; the next picture, or the leg once followed, says the rest). Each picture is held to
    # the plan, not to the picture taken before it: misreads do not walk the turn away a step at a time
    turn_seen_sigmas: float = 4.0
    # the heading error of a picture of the next leg and of the plan's direction for it (itself from
    # pictures of it), one sigma together: a dark line of 20-60 mm, its points ~0.1 mm apart in
    # scatter, is well under a degree off; the stripes alone, 5 mm apart, about a degree
    turn_seen_error: float = _deg(2.0)
    # the robot file's belief in its odometry (from_head takes the robot's)
    odometry: OdometryNoise = field(default_factory=OdometryNoise)
    # A corner's current leg ends at it: turning about the corner under the stripes' centre, the stripe past
    # it (half the stripes' spacing, 2.5 mm, at the turn's start, further as it turns) crosses nothing of
    # that leg. Where it still crosses the leg's line, this far past the corner (its groove's rounded end
    # reaches half a gap, ~0.5 mm, past the vertex), within this of it (odometry's drift in the turn), in
    # this many pictures running, the leg runs on and the corner was none: the turn is given up, the line
    # it came from forgotten (`randomized` seed 4: a marker line crossing the seam under the stripes, an
    # X seen as an L in the one picture that made the corner; the seam crossed both stripes all through
    # the turn, and the run was lost). A true corner placed 2.5 mm or more short of its vertex gives its
    # turn up too, and is found again ahead
    turn_runs_on_mm: float = 1.5
    turn_runs_on_within_mm: float = 2.0
    turn_runs_on_pictures: int = 3
    # ... looked for only in the turn's first half, and its first 45 deg: an X shows from the turn's first
    # pictures, while later odometry's drift in the turn (2.5 % at 90 deg: 3-4 mm at the stripes after
    # 120 deg) moves what they see against the corner by more than the millimetres above, and a turn past
    # 90 deg sweeps stripe a across the current leg's line past the corner, where the next leg's first
    # millimetres lie (`realistic` seed 4: a -130 deg turn given up at 120 deg, a crossing of the next
    # leg paired into the last leg's line; the robot then left the seam)
    turn_runs_on_until: float = _deg(45.0)
    turn_done: float = _deg(0.5)  # heading error on the next leg at which the turn is over
    turn_min_rate: float = 0.02  # rad/s: the slowest turn near its end, so that it never stalls short of it
    # --- the leg's end (TO_END) ---
    end_margin_mm: float = 8.0  # stripes this far past the last seen point: the leg has ended ...
    end_unseen_pictures: int = 2  # ... if they have not seen it in this many pictures running
    end_reached_mm: float = 1.0  # O this close to the leg's last point: there, search
    # an end the ambient image showed within this of the leg's last crossing (plus a picture's travel at full
    # speed: the last crossing lies up to one picture short of the end) is the end of the seam
    end_agree_mm: float = 10.0
    # --- searching (SEARCH) ---
    search_turn: float = _deg(150.0)  # bounded search: 90 deg each way, then this far each way
    search_first_turn: float = _deg(90.0)  # the stripes, 65 mm out, see a leg leaving O within ~45 deg of the heading
    search_done: float = _deg(2.0)  # a sweep within this of its target is done
    search_min_rate: float = 0.15  # rad/s: the slowest sweep (the last degrees still turn); braked as turns are
    search_reach_mm: float = 110.0  # a corner found by a search lies within this of where it began
    # --- closing the loop ---
    closed_seam: bool = True
    close_turn_tol: float = _deg(30.0)  # back at the start: turned once round within this, heading within this
    close_overrun_mm: float = 60.0  # ... and past the start by more than odometry drifts in a loop
    # ... and the start within this of the leg followed, across it: the start lies on the first leg, and a
    # loop drifts odometry across it as along it (7 logged loops of the reference piece under `realistic`,
    # `harsh` and `randomized`: 4-94 mm). A robot further off is on another leg, or off the seam and
    # spinning (`realistic` seed 4, a turn given up wrongly: odometry's heading once round, 4 of 9 corners
    # turned, the start 1 m to the side; `harsh` seed 5: odometry's heading 20 deg adrift read once round on
    # the left side, 7 of 9 corners turned, the start 370 mm to the side; `randomized` seed 5 before the
    # retrace rule: 280 mm)
    close_lateral_mm: float = 200.0

    def __post_init__(self) -> None:
        if not (self.speed > 0 and self.accel > 0 and self.omega_max > 0):
            raise ValueError("speed, accel and omega_max must be positive")
        if not self.stripe_xs_mm or min(self.stripe_xs_mm) <= 0:
            raise ValueError("the stripes must lie ahead of O (stripe_xs_mm all > 0)")
        if not self.frame_period_s > 0:
            raise ValueError("frame_period_s must be positive")
        if not self.stripe_half_length_mm > 0:
            raise ValueError("stripe_half_length_mm must be positive")

    @property
    def stripe_x_mm(self) -> float:
        """The rear stripe's distance ahead of O: where the leg is seen to end."""
        return min(self.stripe_xs_mm)

    @property
    def pivot_x_mm(self) -> float:
        """The stripes' centre ahead of O: what turns about a corner, and where the seam
        is first expected."""
        return 0.5 * (min(self.stripe_xs_mm) + max(self.stripe_xs_mm))

    @property
    def past_end(self) -> PastEnd:
        """How the map tells a line past a leg's seen end from the leg running on
        (:meth:`SeamMap.add`): past :attr:`end_margin_mm`, at most :attr:`speed`, the stripes'
        spread along the leg, a picture every :attr:`frame_period_s`."""
        return PastEnd(
            self.end_margin_mm, self.speed, max(self.stripe_xs_mm) - min(self.stripe_xs_mm), self.frame_period_s
        )

    @property
    def end_within_mm(self) -> float:
        """How near the leg's last crossing an end seen in the ambient image must lie to be
        the seam's end (:attr:`end_agree_mm` plus one picture's travel at full speed)."""
        return self.end_agree_mm + self.speed * self.frame_period_s

    @classmethod
    def from_head(
        cls,
        head: SensorHead,
        limits: MotionLimits,
        *,
        closed_seam: bool = True,
        frame_period_s: float = 0.04,
        odometry: OdometryNoise | None = None,
        **overrides: Any,
    ) -> ContinuousParams:
        """The tracker for a sensor head (its stripes' x) on a base with these motion
        limits (:class:`seamtrack.robot.mecanum.MotionLimits`: speed, acceleration,
        turn rate and angular acceleration), at the camera's frame period, with the
        robot file's belief in its odometry (how far a turn in place drifts it; None: the
        robot file's defaults)."""
        return cls(
            stripe_xs_mm=tuple(float(l.x_mm) for l in head.lasers),
            stripe_half_length_mm=min(float(l.half_length_mm) for l in head.lasers),
            speed=float(limits.max_speed_mm_s),
            accel=float(limits.max_accel_mm_s2),
            omega_max=float(limits.max_yaw_rate),
            yaw_accel=float(limits.max_yaw_accel),
            closed_seam=closed_seam,
            frame_period_s=frame_period_s,
            odometry=odometry if odometry is not None else OdometryNoise(),
            **overrides,
        )

    @property
    def retrace_within(self) -> float:
        """How near (rad) to a followed leg's reversed a line runs back along it: closer than the
        sharpest corner believed (:attr:`corner_turns`) turns."""
        return math.pi - self.corner_turns[1]

    def turn_drift(self, turn: float) -> float:
        """How far (rad) the heading may be from odometry's after a turn in place of
        ``turn`` (rad) and a picture of the next leg: :attr:`turn_seen_sigmas` one-sigma
        errors of the odometry's drift and the picture together."""
        drift = self.odometry.rotation_frac * math.sqrt(self.odometry.correlation_rad * abs(turn))
        return self.turn_seen_sigmas * math.hypot(drift, self.turn_seen_error)


@dataclass(frozen=True)
class _Steer:
    """Where the seam lies against O this picture: lateral error at O (mm, left +),
    heading error (rad), curvature fed forward (1/mm), the leg's direction of
    travel (odom), whether the line steered on is local (seen now or fitted round O), and
    whether it is this picture's own line (straight ahead, no odometry between)."""

    y0: float
    psi: float
    curvature: float
    direction: Vec
    local: bool
    seen_now: bool = False


@dataclass
class _Search:
    """A bounded search under way: its sweeps (relative to the heading it began at),
    the one being turned, how far it has turned, and where it began (odom)."""

    targets: tuple[float, ...]
    centre: Vec
    yaw: float
    i: int = 0
    turned: float = 0.0


@dataclass
class _State:
    """What the tracker carries from one picture to the next (besides the map)."""

    corner: Corner | None = None  # (point, travel, turn) run up to / turned at
    search: _Search | None = None
    last_yaw: float | None = None
    turned: float = 0.0  # unwrapped heading change since the start point (odometry)
    # the corners' turns since the start point, each as the map planned it before the turn (between two
    # legs' lines seen at about the same time: none of the drift a turn in place adds to odometry's heading)
    corners_turned: float = 0.0
    start_xy: Vec | None = None
    start_heading: Vec | None = None
    unseen: int = 0  # pictures running in which the stripes saw nothing of the current leg
    # pictures running in which the corner run up to had its next leg due under the stripes and unseen
    corner_unseen: int = 0
    runs_on: int = 0  # pictures running, turning, in which the current leg was seen to run on past the corner
    seen_now: LineObs | None = None  # the line of this picture on the current leg, steered on
    pivot_body: Vec | None = None  # where the corner is held in the body frame while turning
    # the next leg's travel (odom) as the map planned it when the turn began, at that corner
    turn_plan: tuple[Vec, Vec] | None = None
    turn_start_yaw: float = 0.0  # odometry's heading when the turn began
    frame_obs: list[LineObs] = field(default_factory=list)
    last_omega: float = 0.0
    pictures: int = 0  # the controller's clock: pictures seen
    creep: float = 0.0  # the base's sideways creep learned, left per forward (fraction; ContinuousParams)
    last_xy: Vec | None = None  # where the last picture was taken (odom)


class ContinuousController:
    """Velocity commands at every frame from the picture and the odometry."""

    name = "continuous"
    continuous = True

    def __init__(self, params: ContinuousParams = ContinuousParams()) -> None:
        self.p = params
        # the clock ticks by frame periods: "not seen for longer than next_leg_fades_s" to the nearest picture
        self.map = SeamMap(next_fades=params.next_leg_fades_s + 0.5 * params.frame_period_s)
        self.mode = Mode.ACQUIRE
        self._s = _State()
        self._handlers: dict[Mode, Callable[[Pose2], Decision]] = {
            Mode.ACQUIRE: self._on_acquire,
            Mode.FOLLOW: self._on_follow,
            Mode.TURN: self._on_turn,
            Mode.TO_END: self._on_to_end,
            Mode.SEARCH: self._on_search,
        }

    @property
    def t_s(self) -> float:
        """The controller's clock (s): pictures seen times the frame period."""
        return self._s.pictures * self.p.frame_period_s

    # ------------------------------------------------------------------
    def decide(self, m: Measurement, pose: Pose2) -> Decision:
        d = self._decide(m, pose)
        drive = d.drive
        self._s.last_omega = drive.omega if drive is not None else 0.0
        self._s.last_xy = pose.xy
        return dataclasses.replace(d, seam_ahead=self._seam_ahead(pose, d), travel_headings=self._travel_headings(pose))

    def _travel_headings(self, pose: Pose2) -> tuple[float, ...]:
        """The directions of travel (odom, rad) of the legs the map knows near the stripes:
        the one followed (turning at a corner, still the leg come by), the next one where a
        corner is located, and the one just left while the stripes are within
        :attr:`ContinuousParams.window_mm` of the corner turned at (beyond, it is out of their
        reach; and a leg left two corners back may run against the next one, a U's or a
        rectangle's: it must not sign that one's flush)."""
        legs: list[Vec] = []
        cur = self.map.current
        if cur is not None:
            legs.append(cur.direction)
        if self._s.corner is not None:
            legs.append(self._s.corner[1])
        elif cur is not None and cur.start is not None and self.map.done_legs and self.mode is not Mode.TURN:
            if abs(float((self._stripes_at(pose) - cur.start) @ cur.direction)) <= self.p.window_mm:
                legs.append(self.map.done_legs[-1].direction)
        return tuple(math.atan2(float(t[1]), float(t[0])) for t in legs)

    def _stripes_at(self, pose: Pose2) -> Vec:
        """Where the rear stripe lies on the robot's centre line at ``pose`` (odom)."""
        at: Vec = pose.xy + self.p.stripe_x_mm * pose.heading
        return at

    def _seam_ahead(self, pose: Pose2, d: Decision) -> SeamAhead | None:
        """Where the map expects the seam under the stripes in the next picture: the current
        leg's line fitted round the stripes, while following it with no corner near them, ahead
        or just turned at (:attr:`ContinuousParams.ahead_corner_clear_mm`); else None."""
        p, s = self.p, self._s
        leg = self.map.current
        if d.finished or d.lost or d.search or self.mode is not Mode.FOLLOW or leg is None:
            return None
        stripes = self._stripes_at(pose)
        near = [c for c in (s.corner[0] if s.corner is not None else None, leg.start) if c is not None]
        if any(abs(float((c - stripes) @ leg.direction)) <= p.ahead_corner_clear_mm for c in near):
            return None
        pts = leg.window_points(stripes, p.window_mm)
        fit = fit_line(pts) if len(pts) >= 6 else None
        if not fit:
            return None
        direction = fit.direction if fit.direction @ leg.direction >= 0 else -fit.direction
        along = (pts - fit.point) @ direction
        spread = float(np.std(along))
        if not spread > 0:
            return None
        # the fit's own (its residuals over the points' spread along it), the map's bend between the
        # points and the stripes (a curve's tangent turns by the curvature times that distance), and the
        # floor (the creep the points carry)
        u_fit = fit.rms / (math.sqrt(len(pts)) * spread)
        u_bend = abs(self._curvature(pose, direction)) * abs(float((stripes - fit.point) @ direction))
        u = math.hypot(u_fit, u_bend, p.ahead_heading_u_min)
        heading = math.atan2(float(direction[1]), float(direction[0]))
        return SeamAhead(float(fit.point[0]), float(fit.point[1]), heading, u)

    def _decide(self, m: Measurement, pose: Pose2) -> Decision:
        p, s = self.p, self._s
        s.pictures += 1
        self._track_heading(pose)
        obs = observations_of(m, pose, self.t_s)
        s.frame_obs = obs
        if self.map.current is None:
            return self._first_sight(obs, pose)
        # points seen while turning in place (at a corner, searching) or lining up at first
        # sight (sideways and turning, where Mecanum odometry is at its worst) go apart:
        # odometry lags the camera then, and they would bend the map; following a bend is
        # steady driving
        steady = self.mode in (Mode.FOLLOW, Mode.TO_END) or (
            self.mode is not Mode.ACQUIRE and abs(s.last_omega) < p.steady_turn_rate
        )
        # once the leg was seen to end, a lone crossing past its end makes it run on only where a
        # later picture shows the leg on where the stripes have come to (SeamMap.add's past_end)
        past_end = p.past_end if self.mode is Mode.TO_END else None
        assigned = self.map.add(obs, steady=steady, now=self.t_s, past_end=past_end)
        if self.mode is not Mode.TURN:
            self.map.observe_corners(corners_of(m, pose), t_s=self.t_s)
        s.unseen = 0 if any(not o.ambient for o in assigned["on_current"]) else s.unseen + 1
        seen = [o for o in assigned["on_current"] if o.direction is not None and not o.ambient]
        s.seen_now = max(seen, key=lambda o: o.weight) if seen else None
        if self.mode in (Mode.FOLLOW, Mode.TO_END) and self.map.retraced(
            self.map.current, p.retrace_within, p.retrace_mm, but_the_last=True
        ):
            return Decision((Drive(),), lost=True, note="running back along a leg already followed: lost")
        if self._back_at_start(pose):
            return Decision((Drive(),), finished=True, note="back at the start after once round")
        if self.mode in (Mode.ACQUIRE, Mode.FOLLOW, Mode.TO_END):
            # once turning, the corner stays as it was when the turn began (the picture then says
            # when the turn is done, see _on_turn): lines seen mid-turn, with the stripes across both
            # legs at once, are the least sure of all
            corner = self.map.corner()
            if corner is not None and self._plausible(corner, pose):
                s.corner = corner
                self.mode = Mode.FOLLOW
            self._keep_next_leg_in_sight(pose)
        return self._handlers[self.mode](pose)

    # --- the modes ----------------------------------------------------
    def _first_sight(self, obs: list[LineObs], pose: Pose2) -> Decision:
        with_dir = [o for o in obs if o.direction is not None and not o.ambient]
        if not with_dir:
            if self.mode is Mode.SEARCH:
                return self._on_search(pose)  # the search at the start goes on
            return self._start_search(pose, note="no seam in sight at the start")
        # the most aligned line: the one to follow (a second one is a corner ahead)
        best = max(with_dir, key=lambda o: abs(float(o.direction @ pose.heading)))
        self.map.start(best, pose.heading, steady=False)  # lining up comes next: see _decide
        self.map.add([o for o in obs if o is not best], steady=False)
        self._s.seen_now = best
        self._s.search = None
        self.mode = Mode.ACQUIRE
        return self._on_acquire(pose)

    def _on_acquire(self, pose: Pose2) -> Decision:
        """Line up on the seam in place, creep on when nearly there, go when settled."""
        p = self.p
        st = self._steering(pose)
        settled = abs(st.y0) < p.settled_lateral_mm and abs(st.psi) < p.settled_heading
        if settled:
            speed = p.speed
        else:
            near = abs(st.y0) < p.approach_lateral_mm and abs(st.psi) < p.approach_heading
            speed = p.approach_speed if near else 0.0
        note = "follow"
        ended = self._leg_end(pose, st, speed)
        if isinstance(ended, Decision):
            return ended
        if ended is not None:
            speed, note = ended
        elif settled:
            self.mode = Mode.FOLLOW
        self._mark_start(pose, st)
        return self._drive(st, speed, note)

    def _on_follow(self, pose: Pose2) -> Decision:
        """Along the mapped seam at speed; up to a corner located ahead, and round it."""
        p, s = self.p, self._s
        if s.corner is not None and self._at(s.corner[0], pose):
            if self._back_at_start(pose, at_corner=True):
                return Decision((Drive(),), finished=True, note="back at the start after once round (its leg ends)")
            if s.corner_unseen < p.corner_unseen_at_turn:
                self.mode = Mode.TURN
                return self._on_turn(pose)
            self._drop_corner()  # its next leg, due, went unseen up to the turn: no leg of the seam
        st = self._steering(pose)
        self._learn_creep(pose, st)
        speed, note = p.speed, "follow"
        if s.corner is not None:
            c = s.corner[0]
            # run up until the stripes' centre is over the corner (then turn about it)
            ahead = float((c - pose.xy) @ st.direction) - p.pivot_x_mm
            # the fastest speed that still stops there (seen late, just past it: back up onto it)
            speed = math.copysign(min(speed, math.sqrt(2 * p.accel * abs(ahead)) + p.corner_creep_speed), ahead)
            note = f"corner in {ahead:.0f} mm, turn {math.degrees(s.corner[2]):+.0f} deg"
        else:
            ended = self._leg_end(pose, st, speed)
            if isinstance(ended, Decision):
                return ended
            if ended is not None:
                speed, note = ended
        self._mark_start(pose, st)
        return self._drive(st, speed, note)

    def _on_to_end(self, pose: Pose2) -> Decision:
        """Up to the last point seen of a leg that ended with no next leg in sight; back to
        following it where the stripes see it run on."""
        st = self._steering(pose)
        ended = self._leg_end(pose, st, self.p.speed)
        if isinstance(ended, Decision):
            return ended
        if ended is None and self._s.unseen == 0:
            self.mode = Mode.FOLLOW  # seen again where the stripes are: the leg runs on
            return self._on_follow(pose)
        speed, note = (self.p.speed, "follow") if ended is None else ended
        return self._drive(st, speed, note)

    def _on_turn(self, pose: Pose2) -> Decision:
        """Turn onto the next leg about the corner under the stripes' centre: the
        stripes stay on the seam through the turn, so no part of the next leg
        goes unmeasured, and O swings round onto the next leg's line."""
        p, s = self.p, self._s
        assert s.corner is not None
        c, travel, turn = s.corner
        if s.turn_plan is None or not np.array_equal(s.turn_plan[0], c):
            s.turn_plan = (np.array(c, float), np.array(travel, float))  # the turn begins: its plan
            s.runs_on = 0
            s.turn_start_yaw = pose.yaw
        planned = s.turn_plan[1]
        early = abs(float(wrap_angle(pose.yaw - s.turn_start_yaw))) <= min(0.5 * abs(turn), p.turn_runs_on_until)
        s.runs_on = s.runs_on + 1 if early and self._leg_runs_on_past(c, turn) else 0
        if s.runs_on >= p.turn_runs_on_pictures:
            return self._give_up_turn(pose)
        target = math.atan2(travel[1], travel[0])
        rem = float(wrap_angle(target - pose.yaw))
        # how far is left to turn by odometry alone, onto the leg as planned
        rem_planned = float(wrap_angle(math.atan2(planned[1], planned[0]) - pose.yaw))
        # once a stripe crosses the next leg nearly square, the picture says how far is left to
        # turn better than odometry does (its heading drifts with every turn in place)
        seen = None
        # the next leg runs through the corner held under the stripes; turning about O (the corner's
        # place far off, odometry adrift) there is no such point to hold a line to
        about_o = s.pivot_body is not None and not np.any(s.pivot_body)
        for o in s.frame_obs:
            if o.direction is None or o.ambient or float(o.direction @ travel) <= math.cos(p.next_leg_within):
                continue
            if not about_o and _distance_to_line(c, o.points.mean(axis=0), o.direction) > p.next_leg_through_mm:
                continue
            psi = self._errors(pose, o.points.mean(axis=0), o.direction)[1]
            if abs(psi) < p.next_leg_square and abs(psi - rem_planned) <= p.turn_drift(turn):
                seen, rem = o, psi
                travel = o.direction / np.linalg.norm(o.direction)  # within next_leg_within of it: the same way
                s.corner = (c, travel, turn)
                break
        if abs(rem) < p.turn_done:
            # the line the stripes cross now is the next leg: the map restarts it from there
            self.map.advance(c, travel, seen=seen)
            s.corners_turned += turn
            s.corner = None
            s.pivot_body = None
            s.turn_plan = None
            s.seen_now = None  # what this picture showed was sorted against the old leg
            self.mode = Mode.FOLLOW
            return self._on_follow(pose)
        omega = math.copysign(self._stopping_rate(abs(rem)), rem)
        pivot = pose.inverse().apply(c)  # the corner in the body frame
        if math.hypot(pivot[0] - p.pivot_x_mm, pivot[1]) > p.far_corner_factor * p.late_turn_mm:
            pivot = np.array([0.0, 0.0])  # a corner far off (odometry has drifted): turn about O
            s.pivot_body = pivot
        if s.pivot_body is None:
            # where the corner lies under the stripes as the turn begins: held there through it
            s.pivot_body = np.array([min(max(pivot[0], p.pivot_x_mm - p.late_turn_mm), p.pivot_x_mm), 0.0])
        # velocity of O that keeps the corner still while turning at omega, plus a pull of the
        # corner back to its place under the stripes
        vx = omega * pivot[1] + p.k_corner * (pivot[0] - s.pivot_body[0])
        vy = -omega * pivot[0] + p.k_corner * (pivot[1] - s.pivot_body[1])
        return Decision(
            (Drive(float(vx), float(vy), omega),), note=f"turning at the corner, {math.degrees(rem):+.1f} deg to go"
        )

    def _leg_runs_on_past(self, c: Vec, turn: float) -> bool:
        """Whether this picture's stripes cross the current leg's line past the corner ``c``
        (:attr:`ContinuousParams.turn_runs_on_mm`): a line along the leg (either way; within the
        map's same-line angle and a quarter of the turn: a line paired from one crossing on the
        leg and one on the next leg, the stripes straddling the vertex, runs at about half the
        turn) with a crossing more than that past ``c`` along it and near its line."""
        p = self.p
        leg = self.map.current
        assert leg is not None
        t1 = leg.direction
        n = np.array([-t1[1], t1[0]])
        within = min(self.map.same_line, 0.25 * abs(turn))
        for o in self._s.frame_obs:
            if o.direction is None or o.ambient or abs(float(o.direction @ t1)) < math.cos(within):
                continue
            rel = o.points - c
            if np.any((rel @ t1 > p.turn_runs_on_mm) & (np.abs(rel @ n) <= p.turn_runs_on_within_mm)):
                return True
        return False

    def _give_up_turn(self, pose: Pose2) -> Decision:
        """The current leg runs on past the corner being turned at: no corner. Back to following
        it, the line taken for the next leg forgotten."""
        s = self._s
        s.pivot_body, s.turn_plan, s.runs_on = None, None, 0
        self._drop_corner()
        self.mode = Mode.FOLLOW
        d = self._on_follow(pose)
        return dataclasses.replace(d, note=f"turn given up, the leg runs on past the corner; {d.note}")

    def _stopping_rate(self, rem: float) -> float:
        """The fastest turn rate (rad/s) that still stops within ``rem`` (rad): held for one
        picture (the next command comes a frame period later), then braked at the base's
        angular acceleration, ``w T + w^2 / (2 a) <= rem``; at least :attr:`turn_min_rate`."""
        p = self.p
        a, t = p.yaw_accel, p.frame_period_s
        w = a * (math.sqrt(t * t + 2.0 * rem / a) - t)
        return max(min(p.omega_max, w), p.turn_min_rate)

    def _start_search(self, pose: Pose2, note: str) -> Decision:
        # turn either way in widening sweeps (relative to the heading at the start of the search)
        p = self.p
        self._s.search = _Search(
            (p.search_first_turn, -p.search_first_turn, p.search_turn, -p.search_turn), pose.xy.copy(), pose.yaw
        )
        # corners located before the search and not taken then are no guide to what it finds
        self.map.forget_seen_corners()
        self.mode = Mode.SEARCH
        return self._on_search(pose, note)

    def _on_search(self, pose: Pose2, note: str = "searching") -> Decision:
        p, s = self.p, self._s
        sr = s.search
        assert sr is not None
        if self.map.next is not None:
            # the stripes sweep a circle 65-70 mm round O: a corner much further from where the
            # search began was not found by it (a line seen elsewhere, or two lines crossing far off);
            # and it must be a corner the leg can have (its turn, its length), as one ahead must be
            # (judged from where the search began: O is held there, and turning drifts it a little)
            corner = self.map.corner(near=sr.centre, reach_mm=p.search_reach_mm)
            if corner is not None and self._plausible(
                corner, Pose2(float(sr.centre[0]), float(sr.centre[1]), pose.yaw)
            ):
                s.corner = corner
                s.search = None
                self.mode = Mode.TURN
                return self._on_turn(pose)
        sr.turned += float(wrap_angle(pose.yaw - sr.yaw))
        sr.yaw = pose.yaw
        rem = sr.targets[sr.i] - sr.turned
        if abs(rem) < p.search_done:
            sr.i += 1
            if sr.i >= len(sr.targets):
                if p.closed_seam:
                    return Decision((Drive(),), lost=True, note="bounded search found no seam: lost")
                return Decision((Drive(),), finished=True, note="the seam has ended (bounded search found nothing)")
            rem = sr.targets[sr.i] - sr.turned
        # each sweep as fast as the base turns and still stops at its end (a blind sweep's time is
        # the time the run has nothing in sight: a start heading away from the seam sweeps the wrong
        # way first)
        omega = math.copysign(max(self._stopping_rate(abs(rem)), p.search_min_rate), rem)
        hold = pose.inverse().rotate(sr.centre - pose.xy) * p.k_corner
        return Decision((Drive(float(hold[0]), float(hold[1]), omega),), search=True, note=note)

    # --- steering -----------------------------------------------------
    def _target_line(self, pose: Pose2) -> tuple[Vec, Vec, bool]:
        """The seam line to steer O onto: fitted to the map round O, else the
        line ahead extrapolated back (at first sight)."""
        p = self.p
        leg = self.map.current
        assert leg is not None
        fit = leg.local_fit(pose.xy, p.window_mm)
        if fit is not None:
            return fit[0], fit[1], True
        pts = np.asarray((leg.points + leg.unsteady)[-p.extrapolate_points :]).reshape(-1, 2)
        d = leg.recent_direction() if leg.directions else None
        if d is None:
            d = leg.direction
        if len(pts) >= p.extrapolate_min_points:
            f = fit_line(pts)
            if f and np.ptp(pts @ d) > p.extrapolate_min_spread_mm:
                d2 = f.direction if f.direction @ d >= 0 else -f.direction
                if float(d2 @ d) >= math.cos(p.extrapolate_within):
                    return f.point, d2, False
        if len(pts) == 0:
            return pose.xy + p.pivot_x_mm * pose.heading, d, False
        return pts.mean(axis=0), d, False

    def _errors(self, pose: Pose2, point: Vec, direction: Vec) -> tuple[float, float]:
        """Lateral offset of the line at O (left +) and heading error (rad), body frame."""
        inv = pose.inverse()
        pb = inv.apply(point)
        db = inv.rotate(direction)
        psi = math.atan2(db[1], db[0])
        y0 = pb[1] - pb[0] * math.tan(psi) if abs(math.cos(psi)) > self.p.across_cos else pb[1]
        return y0, psi

    def _steering(self, pose: Pose2) -> _Steer:
        """The errors to steer on this picture."""
        point, direction, local = self._target_line(pose)
        y0, psi = self._errors(pose, point, direction)
        curvature = 0.0
        seen = False
        now = self._s.seen_now if self._s.corner is None else None
        if now is not None and (self.mode is Mode.ACQUIRE or self._straight_ahead(pose)):
            # the seam from O to the stripes is straight: steer on the line seen in this very
            # picture, with no odometry between seeing and steering
            y0, psi = self._errors(pose, now.points.mean(axis=0), self._picture_direction(now))
            local = seen = True
        else:
            # a bend between O and the stripes (or no line in this picture): steer on the map at O
            curvature = self._curvature(pose, direction)
        return _Steer(y0, psi, curvature, direction, local, seen)

    def _picture_direction(self, now: LineObs) -> Vec:
        """The seam's direction to steer on from this picture's line.

        The picture's own direction, with no odometry between seeing and
        steering, where the vision traced the seam over the image. Where it
        rests on two stripes' crossings a few mm apart (stripes alone) its
        noise is the worst the sensor gives, a few tenths of a degree: then the
        mean of the last :attr:`ContinuousParams.stripes_direction_pictures`
        directions seen on this straight leg, weighed by their stated
        uncertainties (:meth:`Leg.recent_weighted_direction`). Not the map's
        points: they carry the robot's sideways creep, which odometry does not
        see, and would bias the heading by the creep angle.
        """
        assert now.direction is not None  # seen_now is chosen among lines with a direction
        if not now.direction_u > 0:
            return now.direction
        leg = self.map.current
        assert leg is not None
        d = leg.recent_weighted_direction(self.p.stripes_direction_pictures)
        if d is None:
            return now.direction
        return d if d @ now.direction >= 0 else -d

    def _drive(self, st: _Steer, speed: float, note: str) -> Decision:
        """The velocity command: forward at ``speed`` (less as the heading error grows),
        sideways and in yaw on the errors, within the limits of the mode it ends in."""
        p = self.p
        vx = speed * max(math.cos(st.psi), 0.0) if speed >= 0 else speed
        # first sight: line up gently (the stripes must keep the seam in view)
        lining_up = self.mode is Mode.ACQUIRE
        vy_max = p.max_speed_lateral * (p.acquire_lateral_fraction if lining_up else 1.0)
        w_max = p.omega_max / p.acquire_turn_slowdown if lining_up else p.omega_max
        vy = float(np.clip(p.k_lateral * st.y0 + self._s.creep * vx, -vy_max, vy_max))
        omega = float(np.clip(p.k_heading * st.psi + vx * st.curvature, -w_max, w_max))
        return Decision((Drive(vx, vy, omega),), note=note, info={"lateral_mm": st.y0, "heading": st.psi})

    def _learn_creep(self, pose: Pose2, st: _Steer) -> None:
        """Learn the base's sideways creep from the lateral error, per mm driven forward since the
        last picture: only on a straight leg steered on this picture's line while driving steadily
        (turning, odometry lags the camera; on the map, its points carry the creep themselves), and
        only from an error a creep can make (within ``approach_lateral_mm``)."""
        p, s = self.p, self._s
        if s.last_xy is None or not st.seen_now or abs(s.last_omega) >= p.steady_turn_rate:
            return
        if abs(st.y0) > p.approach_lateral_mm:
            # a creep shows as a few tenths of a mm (3 %, the most believed, at full speed: under 1 mm);
            # more is lining up after a corner, or another line: no creep to learn from it
            return
        ds = float((pose.xy - s.last_xy) @ pose.heading)
        if ds <= 0.0:
            return
        s.creep = float(np.clip(s.creep + st.y0 * ds / p.creep_distance_mm**2, -p.creep_max, p.creep_max))

    def _leg_end(self, pose: Pose2, st: _Steer, speed: float) -> tuple[float, str] | Decision | None:
        """Whether the leg has ended ahead with no next leg known: then TO_END, and the
        (speed, note) that runs up to its last point, or the search once there; else None."""
        p = self.p
        leg = self.map.current
        assert leg is not None
        last = leg.last_point()
        if last is None:
            return None
        stripes_at = float((pose.xy - last) @ leg.direction) + p.stripe_x_mm
        if not (stripes_at > p.end_margin_mm and self._s.unseen >= p.end_unseen_pictures):
            return None
        # the stripes are past the last point seen on this leg and see nothing of it: it ends there
        if not p.closed_seam and self.map.next is None and leg.end_seen_near(last, p.end_within_mm):
            # and the ambient image showed the line stop there with nothing leaving it: the seam's end
            return Decision(
                (Drive(),),
                finished=True,
                note="the seam has ended: seen to stop, and the stripes past it cross nothing",
            )
        self.mode = Mode.TO_END
        ahead = float((last - pose.xy) @ st.direction)
        speed = min(speed, math.sqrt(2 * p.accel * max(ahead, 0.0)))
        if ahead < p.end_reached_mm:
            return self._start_search(pose, note="the leg ended with no next leg in sight")
        return speed, f"leg ends {ahead:.0f} mm ahead"

    def _straight_ahead(self, pose: Pose2) -> bool:
        """Whether the seam from just behind O to the stripes may be taken as
        straight: unless the map shows a coherent bend there (a parabola fits
        the steady points well and its curvature is that of a real bend)."""
        p = self.p
        leg = self.map.current
        assert leg is not None
        pts = np.asarray(leg.points[-400:])
        if len(pts) < p.bend_min_points:
            return True
        d = leg.direction
        rel = pts - pose.xy
        s = rel @ d
        sel = (s > p.bend_window_mm[0]) & (s < p.stripe_x_mm + p.bend_window_mm[1])
        if sel.sum() < p.bend_min_points or np.ptp(s[sel]) < p.bend_min_span_mm:
            return True
        u = s[sel]
        w = rel[sel] @ np.array([-d[1], d[0]])
        coef, res, *_ = np.polyfit(u, w, 2, full=True)
        rms = math.sqrt(float(res[0]) / sel.sum()) if len(res) else 0.0
        kappa = 2.0 * coef[0]
        return not (rms < p.bend_fit_rms_mm and abs(kappa) > p.bend_min_curvature)

    def _curvature(self, pose: Pose2, direction: Vec) -> float:
        """Signed curvature of the mapped seam just ahead of O (1/mm), 0 on a straight leg."""
        p = self.p
        leg = self.map.current
        assert leg is not None
        ahead = leg.local_fit(pose.xy + p.curvature_lookahead_mm * direction, p.window_mm)
        if ahead is None:
            return 0.0
        dpsi = math.atan2(direction[0] * ahead[1][1] - direction[1] * ahead[1][0], float(direction @ ahead[1]))
        kappa = dpsi / p.curvature_lookahead_mm
        return kappa if abs(kappa) > p.curvature_floor else 0.0

    # --- bookkeeping ----------------------------------------------------
    def _at(self, c: Vec, pose: Pose2) -> bool:
        """The stripes' centre has reached the corner (along the leg), or has just
        passed it (a corner seen late): turn about it from there."""
        leg = self.map.current
        assert leg is not None
        ahead = float((c - pose.xy) @ leg.direction) - self.p.pivot_x_mm
        return -self.p.late_turn_mm <= ahead <= self.p.at_corner_mm

    def _plausible(self, corner: Corner, pose: Pose2) -> bool:
        """A corner must lie ahead of O (or at it) and near the end of what was seen of the leg."""
        p = self.p
        c, travel, turn = corner
        leg = self.map.current
        assert leg is not None
        # never back the way we came
        if not p.corner_turns[0] <= abs(turn) <= p.corner_turns[1]:
            return False
        if leg.start is not None and float((c - leg.start) @ leg.direction) < p.min_leg_mm:
            return False  # the corner this leg began at, seen again round the stripes
        last = leg.last_point()
        ahead = float((c - pose.xy) @ leg.direction)
        past_last = float((c - last) @ leg.direction) if last is not None else 0.0
        nxt = self.map.next
        if nxt is not None and self.map.retraced(nxt, p.retrace_within, p.retrace_mm):
            return False  # the leg the robot came by, seen again the other way: no corner of the seam
        seen = max(self.map.corner_pictures(c), nxt.pictures if nxt is not None else 0)
        return ahead > -p.corner_behind_mm and past_last < p.corner_past_last_mm and seen >= p.corner_min_pictures

    def _keep_next_leg_in_sight(self, pose: Pose2) -> None:
        """Drop the corner run up to when its next leg, due under the stripes, has gone unseen for
        :attr:`ContinuousParams.corner_unseen_pictures` pictures running (see there): the line
        it came from was no leg of the seam. The map forgets that line and the corners located
        with it, so that the corner is not taken again from what was seen before."""
        p, s = self.p, self._s
        if s.corner is None:
            s.corner_unseen = 0
            return
        nxt = self.map.next
        if nxt is not None and nxt.last_seen >= self.t_s:
            s.corner_unseen = 0  # seen in this picture
            return
        if not self._next_leg_due(pose, s.corner):
            return
        s.corner_unseen += 1
        if s.corner_unseen >= p.corner_unseen_pictures:
            self._drop_corner()

    def _drop_corner(self) -> None:
        """Forget the corner run up to, the line taken for its next leg and the corners located
        with it: so that it is not taken again from what was seen before."""
        self._s.corner = None
        self._s.corner_unseen = 0
        self.map.forget_next()

    def _next_leg_due(self, pose: Pose2, corner: Corner) -> bool:
        """Whether the stripes must cross the corner's next leg in this picture: the leg, a ray
        from the corner along its travel, reaches the stripes' line (x = the stripes' centre,
        body frame) within their reach less a margin, and clear of where the current leg
        crosses them. A next leg that runs on ahead from a corner still ahead (an obtuse
        corner) does not reach the stripes: nothing is due."""
        p = self.p
        c, travel, _ = corner
        leg = self.map.current
        assert leg is not None
        inv = pose.inverse()
        cb, tb, db = inv.apply(c), inv.rotate(travel), inv.rotate(leg.direction)
        x = p.pivot_x_mm
        if abs(float(tb[0])) < 1e-9 or abs(float(db[0])) < 1e-9:
            return False  # a leg along the stripes' line: no crossing of it to expect
        t = (x - float(cb[0])) / float(tb[0])
        if t <= 0.0:
            return False
        y_next = float(cb[1]) + t * float(tb[1])
        y_current = float(cb[1]) + (x - float(cb[0])) / float(db[0]) * float(db[1])
        return (
            abs(y_next) <= p.stripe_half_length_mm - p.next_leg_reach_margin_mm
            and abs(y_next - y_current) >= p.next_leg_clear_mm
        )

    def _mark_start(self, pose: Pose2, st: _Steer) -> None:
        """The first point where O follows the seam closely: "once round" is measured from it."""
        s = self._s
        if self.mode is Mode.FOLLOW and s.start_xy is None and st.local and abs(st.y0) < self.p.start_lateral_mm:
            s.start_xy = pose.xy.copy()
            s.start_heading = pose.heading.copy()
            s.turned = 0.0
            s.corners_turned = 0.0

    def _track_heading(self, pose: Pose2) -> None:
        s = self._s
        if s.last_yaw is not None:
            s.turned += float(wrap_angle(pose.yaw - s.last_yaw))
        s.last_yaw = pose.yaw

    def _back_at_start(self, pose: Pose2, *, at_corner: bool = False) -> bool:
        """Once round a closed seam and past where the run began.

        Once the robot has turned once round and heads the way it did at the start, it is on
        the leg it began on (a simple closed seam turns once round in all). It is done when
        odometry puts it past the start by more than odometry drifts in a loop, or, at the
        latest, at that leg's end (``at_corner``) if the corners' turns as the map planned them
        also add up to once round, and odometry puts the start behind or no further ahead than
        it drifts: the start lies on the leg, so behind — past the corner, the robot would go
        round the next legs again. Odometry's heading drifts by tens of degrees in a harsh loop
        (each turn in place slips), so on a leg heading near the start's way it can read once
        round a leg early; the planned turns do not carry that drift."""
        p, s = self.p, self._s
        if not p.closed_seam or s.start_xy is None or self.mode is not Mode.FOLLOW:
            return False
        if abs(s.turned) < 2 * math.pi - p.close_turn_tol:
            return False
        h = s.start_heading
        assert h is not None
        if float(pose.heading @ h) < math.cos(p.close_turn_tol):
            return False
        ahead = float((s.start_xy - pose.xy) @ h)
        leg = self.map.current
        assert leg is not None
        d = leg.direction
        if abs(float((s.start_xy - pose.xy) @ np.array([-d[1], d[0]]))) > p.close_lateral_mm:
            return False  # the start lies far to the side of this leg: not the first leg
        if at_corner:
            return abs(s.corners_turned) >= 2 * math.pi - p.close_turn_tol and ahead <= p.close_overrun_mm
        # past the start by more than odometry drifts in a loop, so the readings close it
        return ahead <= -p.close_overrun_mm


def _distance_to_line(point: Vec, on_line: Vec, direction: Vec) -> float:
    """Perpendicular distance (mm) of ``point`` from the line through ``on_line`` along ``direction``."""
    d = direction / float(np.linalg.norm(direction))
    r = point - on_line
    return abs(float(r[0] * d[1] - r[1] * d[0]))
