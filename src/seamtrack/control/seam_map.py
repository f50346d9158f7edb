"""A local map of the seam in the odom frame, built from what the stripes see.

Each picture's seam lines (a direction, where known, and the stripe
crossings) are placed in the odom frame with the odometry pose of the moment
the picture was taken. Crossings of the leg being followed extend its path;
a line of another direction is a candidate for the next leg. The corner is
where the two legs' lines meet, and the next leg's direction of travel points
from the corner towards where its crossings were seen — known before O gets
there, since the stripes run 65–70 mm ahead of O.

Pure data and geometry: no image, no simulator.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TypedDict

import numpy as np
from numpy.typing import NDArray

from seamtrack.geometry import Pose2, fit_line, wrap_angle
from seamtrack.messages import Measurement, SeamLine

__all__ = ["LineObs", "Leg", "SeamMap", "Assigned", "Corner", "observations_of", "corners_of", "line_weight"]

Vec = NDArray[np.float64]  # a point or a direction in the odom frame (mm), shape (2,)

#: A corner located on the map (odom frame): its point, the next leg's direction of travel, the turn (rad).
Corner = tuple[Vec, Vec, float]

#: A corner the vision located in one picture (odom frame): (point, travel in, travel out).
SeenCorner = tuple[Vec, Vec, Vec]


@dataclass(frozen=True)
class LineObs:
    """One seam line seen in one picture, in the odom frame.

    ``direction`` is a unit vector (forward-pointing as the robot saw it) or
    None when the picture gave no direction; ``points`` are the line's
    stripe crossings (odom, mm), at least one. ``t_s`` is the picture's time
    on the controller's clock (s). ``weight`` is the stripe evidence for the
    line (:func:`line_weight`).
    """

    direction: Vec | None
    points: NDArray[np.float64]
    t_s: float
    weight: float = 1.0
    ambient: bool = False  # seen in the ambient image only (no stripe crosses it): points less sure
    #: where the ambient image showed the line stop ahead (odom), with no corner there: the seam's end, or None
    end: Vec | None = None
    #: the standard uncertainty of ``direction`` (rad) where the vision gave one (a line through two
    #: stripes' crossings a few mm apart), else NaN
    direction_u: float = math.nan
    #: where the ambient image showed the line stop inside the picture (odom), each with the unit
    #: vector pointing on past that end, away from the stretch seen: (point, outward) pairs
    stops: tuple[tuple[Vec, Vec], ...] = ()
    #: the two ends of the stretch of the line seen (odom), shape (2, 2): the traced dark line's where the
    #: ambient image showed one, else the crossings'; None for a single crossing
    stretch: NDArray[np.float64] | None = None


def line_weight(line: SeamLine) -> float:
    """How much one picture's seam line counts: the stripe evidence for it.

    The sum of its crossings' quality scores (each in [0, 1], the vision's
    own figure for how cleanly a stripe showed the gap: the break's contrast,
    both panels seen, the fit's residuals at a good stripe's noise). A line
    both stripes cross cleanly weighs 2, a line one stripe crosses cleanly 1,
    a crossing on a dim or half-seen stripe less. A line seen only in the
    ambient image (the next leg ahead, the last one behind) has no crossing to
    vouch for where it lies and weighs 0: it may show where the seam goes, but
    where the stripes measure it, it is always preferred.
    """
    return float(sum(c.quality.score for c in line.crossings))


def observations_of(m: Measurement, pose: Pose2, t_s: float) -> list[LineObs]:
    """The seam lines of a Measurement, placed in the odom frame through ``pose``.

    A line a stripe crosses gives its crossings as points; a line seen only
    in the ambient image (the next leg of a corner ahead, say) gives the ends
    of the stretch seen, and is marked ``ambient``. A line the ambient image
    shows stopping ahead (its forward end inside the image) that no corner of
    the picture continues carries that end (``end``): where the seam ends.
    """
    out = []
    cornered = {c.incoming for c in m.corners}
    for i, line in enumerate(m.seams):
        d = None
        if line.theta is not None:
            phi = math.pi / 2 - line.theta
            d = pose.rotate(np.array([math.cos(phi), math.sin(phi)]))
        pts_b: list[tuple[float, float]] = [(c.x_mm, c.y_mm) for c in line.crossings]
        ambient = not pts_b
        if ambient:
            if d is None:
                continue
            ext = line.extent
            pts_b = list(ext) if ext else [line.point]
        pts = pose.apply(np.array(pts_b, dtype=float))
        fwd = line.ends[1]
        end = pose.apply(np.array(fwd, dtype=float)) if fwd is not None and i not in cornered else None
        ext = line.extent
        stretch = pose.apply(np.array(ext, dtype=float)) if ext else None
        out.append(LineObs(d, pts, t_s, line_weight(line), ambient, end, line.theta_u, _stops(line, pose, d), stretch))
    return out


def _stops(line: SeamLine, pose: Pose2, d: Vec | None) -> tuple[tuple[Vec, Vec], ...]:
    """The line's visible ends (odom), each with the direction on past it (away from the stretch seen)."""
    if d is None:
        return ()
    return tuple(
        (pose.apply(np.array(e, dtype=float)), sign * d)
        for e, sign in zip(line.ends, (-1.0, 1.0), strict=True)
        if e is not None
    )


def corners_of(m: Measurement, pose: Pose2) -> list[SeenCorner]:
    """The corners a Measurement located, in the odom frame: (point, travel in, travel out)."""
    out = []
    for c in m.corners:
        out.append(
            (
                pose.apply(np.array(c.point, dtype=float)),
                pose.rotate(np.array(c.travel_in, dtype=float)),
                pose.rotate(np.array(c.travel_out, dtype=float)),
            )
        )
    return out


class Assigned(TypedDict):
    """Where a picture's lines went (:meth:`SeamMap.add`): how many onto the current leg,
    the next one, or neither, and the lines on the current leg themselves."""

    current: int
    next: int
    other: int
    on_current: list[LineObs]
    #: lines on the current leg past where it was seen to end, held for a later picture
    held: int


def _angle_between_lines(a: Vec, b: Vec) -> float:
    """Unsigned angle between two undirected lines, in [0, pi/2]."""
    c = abs(float(a @ b))
    return math.acos(min(1.0, c))


@dataclass
class Leg:
    """A leg of the seam: its travel direction and the points seen on it (odom)."""

    direction: Vec  # unit, direction of travel
    points: list[tuple[float, float]] = field(default_factory=list)  # (x, y) odom, seen while driving steadily
    unsteady: list[tuple[float, float]] = field(default_factory=list)  # (x, y) odom, seen while turning fast
    directions: list[Vec] = field(default_factory=list)  # unit vectors seen, oriented to `direction`
    # ... each one's stated uncertainty (rad; NaN: none stated, or seen while turning fast)
    direction_us: list[float] = field(default_factory=list)
    start: Vec | None = None  # the corner it was entered at (None: the first leg)
    ends_seen: list[tuple[float, float]] = field(default_factory=list)  # where the ambient image showed it end (odom)
    stops: list[tuple[Vec, Vec]] = field(default_factory=list)  # visible ends, both ways ((point, outward), odom)
    # (x, y, picture time) of the stripes' crossings of lines seen running the leg's way, driving steadily,
    # and of the ends of the stretch of them the ambient image showed
    run_points: list[tuple[float, float, float]] = field(default_factory=list)
    # (x, y, picture time) of every line of it seen driving steadily, the ambient image's alone
    # included: its crossings and the ends of the stretch seen
    seen_points: list[tuple[float, float, float]] = field(default_factory=list)
    #: the times (the observations' clock) of the pictures it was seen in, each once
    seen_at: list[float] = field(default_factory=list)

    @property
    def last_seen(self) -> float:
        """When it was last seen (the observations' clock; -inf: never)."""
        return max(self.seen_at, default=-math.inf)

    @property
    def pictures(self) -> int:
        """How many pictures saw it (two lines of one picture on it count once: the
        vision split one line, or paired two breaks of one frame; no second sighting)."""
        return len(self.seen_at)

    def add(self, obs: LineObs, steady: bool = True) -> None:
        """Add a picture's line. Points seen while turning fast go apart: odometry
        lags the camera then, and they would bend the map."""
        if obs.t_s not in self.seen_at:
            self.seen_at.append(obs.t_s)
            del self.seen_at[:-200]
        target = self.points if (steady and not obs.ambient) else self.unsteady
        for p in obs.points:
            target.append((float(p[0]), float(p[1])))
        if steady and obs.direction is not None:
            seen = obs.points if obs.stretch is None else np.vstack([obs.points, obs.stretch])
            self.seen_points.extend((float(p[0]), float(p[1]), obs.t_s) for p in seen)
            del self.seen_points[:-400]
            if not obs.ambient:
                self.run_points.extend((float(p[0]), float(p[1]), obs.t_s) for p in seen)
                del self.run_points[:-400]
        if obs.end is not None:
            self.note_end(obs.end)
        if obs.stops:
            self.stops.extend(obs.stops)
            del self.stops[:-20]
        if len(self.unsteady) > 400:
            del self.unsteady[:-400]
        if obs.direction is not None:
            d = obs.direction if obs.direction @ self.direction >= 0 else -obs.direction
            self.directions.append(d)
            # seen while turning fast, odometry's heading lagged the camera's: no stated uncertainty
            self.direction_us.append(obs.direction_u if steady else math.nan)
            if len(self.directions) > 200:
                del self.directions[:-200]
                del self.direction_us[:-200]
            recent = self.recent_direction(8)
            if steady and not obs.ambient and len(self.directions) >= 8 and recent is not None:
                # the leg's direction follows what was seen lately: a gentle bend stays one leg
                self.direction = recent
        if len(self.points) > 4000:
            del self.points[:-4000]

    def note_end(self, point: Vec) -> None:
        """Keep where the ambient image showed this leg's line stop ahead (odom; the last 20)."""
        self.ends_seen.append((float(point[0]), float(point[1])))
        del self.ends_seen[:-20]

    def along(self, p: Vec, origin: Vec) -> float:
        return float((p - origin) @ self.direction)

    def window_points(self, centre: Vec, half_window_mm: float) -> NDArray[np.float64]:
        """The points seen within ``half_window_mm`` (along the leg) of ``centre``'s
        projection, shape (N, 2)."""
        pts: NDArray[np.float64] = np.asarray(self.points, dtype=float).reshape(-1, 2)
        near: NDArray[np.float64] = pts[np.abs((pts - centre) @ self.direction) <= half_window_mm]
        return near

    def local_fit(self, centre: Vec, half_window_mm: float, min_points: int = 6) -> tuple[Vec, Vec, float, int] | None:
        """Line through the points within ``half_window_mm`` (along the leg) of
        ``centre``'s projection: (point, direction) or None."""
        if len(self.points) < min_points:
            return None
        pts = self.window_points(centre, half_window_mm)
        if len(pts) < min_points:
            return None
        fit = fit_line(pts)
        if not fit:
            return None
        d = fit.direction if fit.direction @ self.direction >= 0 else -fit.direction
        return fit.point, d, fit.rms, len(pts)

    def recent_weighted_direction(self, n: int) -> Vec | None:
        """The mean of the last ``n`` directions seen, weighed by the inverse of their stated
        variances; None unless all ``n`` state one.

        Each direction was seen in its picture's body frame and turned into odom by the
        odometry's heading alone: over a few tenths of a second that heading holds to far
        better than a picture's direction does, and the robot's sideways creep, which bends
        the points the map holds, does not enter at all."""
        if len(self.directions) < n:
            return None
        us = np.asarray(self.direction_us[-n:], dtype=float)
        if not np.all(us > 0):  # NaN compares False: a direction without a stated uncertainty
            return None
        w = us**-2
        d: Vec = (w[:, None] * np.asarray(self.directions[-n:])).sum(axis=0)
        return d / float(np.linalg.norm(d))

    def recent_direction(self, n: int = 15) -> Vec | None:
        if not self.directions:
            return None
        d: Vec = np.mean(self.directions[-n:], axis=0)
        return d / float(np.linalg.norm(d))

    def last_point(self) -> Vec | None:
        """The point seen furthest along the leg."""
        if not self.points and not self.unsteady:
            return None
        pts = np.asarray(self.points + self.unsteady, dtype=float)
        last: Vec = pts[int(np.argmax(pts @ self.direction))]
        return last

    def stops_short_of(self, point: Vec, by_mm: float) -> bool:
        """Whether the ambient image showed this leg's line stop more than ``by_mm`` short of
        ``point`` (a point on its line), in more of its pictures than it showed the line reach
        that far: the line does not run to ``point``.

        Each visible end counts once: one lying more than ``by_mm`` before ``point`` (``point``
        beyond it, past the stretch seen) says the line stops short; one within ``by_mm`` of it,
        that the line reaches it. Ends beyond ``point`` say nothing about it."""
        if not self.stops:
            return False
        beyond = np.array([float((point - e) @ out) for e, out in self.stops])
        return int(np.count_nonzero(beyond > by_mm)) > int(np.count_nonzero(np.abs(beyond) <= by_mm))

    def runs_on_past(self, point: Vec, by_mm: float, pictures: int = 2) -> bool:
        """Whether this leg, seen as a line running its way that the stripes cross, was seen
        more than ``by_mm`` past ``point`` (along the leg) in at least ``pictures`` pictures —
        where the stripes cross it, or where the ambient image traced it on ahead of them: the
        leg does not end at ``point``."""
        return _pictures_beyond(self.run_points, point, self.direction, by_mm) >= pictures

    def seen_behind(self, point: Vec, travel: Vec, by_mm: float, within_mm: float, pictures: int = 2) -> bool:
        """Whether this leg's line was seen more than ``by_mm`` behind ``point`` against
        ``travel``, within ``within_mm`` of the line through ``point`` along it (its
        crossings or the stretch the ambient image showed), in at least ``pictures``
        pictures: a line running on through ``point`` both ways, not a leg that starts
        there. (A line elsewhere, taken for the next leg, says nothing of a corner at
        ``point``.)"""
        return _pictures_beyond(self.seen_points, point, -travel, by_mm, within_mm) >= pictures

    def runs_back_along(self, other: Leg, within: float, within_mm: float, window_mm: float) -> bool:
        """Whether this leg runs back along ``other``, a leg already followed: its direction
        of travel within ``within`` (rad) of the other's reversed, and every point seen of it
        (at least two) within ``within_mm`` of the other's line as fitted within ``window_mm``
        either way of them, where the other was seen (nowhere seen there: no overlap). A
        simple closed seam never runs back over itself; a line that does is a leg the robot
        came by, found again by a turn or a search that overshot."""
        if float(self.direction @ other.direction) > -math.cos(within):
            return False
        mine = np.asarray(self.points + self.unsteady, dtype=float).reshape(-1, 2)
        if len(mine) < 2:
            return False
        fit = other.local_fit(mine.mean(axis=0), window_mm)
        if fit is None:
            return False
        p0, d, _, _ = fit
        return bool(np.all(np.abs((mine - p0) @ np.array([-d[1], d[0]])) <= within_mm))

    def end_seen_near(self, point: Vec, within_mm: float) -> bool:
        """Whether the ambient image showed this leg end within ``within_mm`` (along the
        leg) of ``point``: the line ahead known to stop there."""
        if not self.ends_seen:
            return False
        along = (np.asarray(self.ends_seen) - point) @ self.direction
        return bool(np.any(np.abs(along) <= within_mm))


def _pictures_beyond(
    seen: list[tuple[float, float, float]], point: Vec, direction: Vec, by_mm: float, within_mm: float = math.inf
) -> int:
    """How many pictures (by their times) saw one of ``seen``'s (x, y, time) points more than
    ``by_mm`` beyond ``point`` along ``direction`` (unit), within ``within_mm`` of the line
    through ``point`` along it."""
    if not seen:
        return 0
    pts = np.asarray(seen)
    rel = pts[:, :2] - point
    off = np.abs(rel @ np.array([-direction[1], direction[0]]))
    beyond = (rel @ direction > by_mm) & (off <= within_mm)
    return len(np.unique(pts[beyond, 2]))


@dataclass(frozen=True)
class PastEnd:
    """The tracker's judgement that the current leg has ended (its stripes went past its
    last point and crossed nothing of it), for :meth:`SeamMap.add`: how a line past that
    end is told from the seam running on."""

    #: a line reaching more than this (mm) past the leg's last point is held
    margin_mm: float
    #: the fastest the stripes move along the leg (mm/s): how far on a later picture's line
    #: can lie and still be the seam they have followed on to
    speed_mm_s: float
    #: how far apart along the leg the stripes cross it (mm): a picture's line reaches up to
    #: that much beyond where the stripes' centre has come to
    stripes_spread_mm: float
    #: the camera's frame period (s)
    frame_period_s: float
    #: a line held this many pictures with no later one on the way on from it is dropped: the
    #: seam running on is seen again within a picture or two of the stripes' passing (the vision
    #: misses a picture or two running under full speckle), two dropouts far apart in time are
    #: not one seam
    hold_pictures: int = 3
    #: two places closer than this (mm) along the leg are one (a mark seen by one stripe, then the
    #: other), and the seam run on lies within this of the held line across the leg (dropouts
    #: spread over the map's +-6 mm band): a crossing's place scatters by tenths of a mm
    same_place_mm: float = 2.0


@dataclass(frozen=True)
class HeldLine:
    """A line on the current leg past where it was seen to end (:meth:`SeamMap.add`)."""

    obs: LineObs
    steady: bool
    #: its point furthest along the leg (odom)
    tip: Vec


def _shows_the_seam(obs: LineObs) -> bool:
    """Whether a line past a leg's seen end shows the seam there by itself: a line the stripes
    cross with a direction of its own (the two stripes' crossings 5 mm apart on one line, or
    the ambient image's dark line traced through the crossing). A lone crossing, with no
    direction, is one point where a speckle dropout or a mark makes one too; a line the
    ambient image alone shows is held as well (a mark's dark line is as dark)."""
    return not obs.ambient and obs.direction is not None


def _runs_on_to(held: HeldLine, obs: LineObs, tip: Vec, direction: Vec, past_end: PastEnd) -> bool:
    """Whether the seam, seen at ``held``, may run on to ``obs`` (of a later picture, its point
    furthest along the leg ``tip``, the leg running along ``direction``): both crossed by the
    stripes, further on than ``held`` by more than one place and no further than the stripes
    can have come since (with their spread, and one place for the crossings' scatter), on
    ``held``'s line across the leg. An ambient line's points are its traced stretch's ends,
    which move with the picture where the frame's edge cuts the line: they say nothing about
    where the stripes have come to."""
    dt = obs.t_s - held.obs.t_s
    if dt <= 0.0 or held.obs.ambient or obs.ambient:
        return False
    rel = tip - held.tip
    ahead = float(rel @ direction)
    across = abs(float(rel @ np.array([-direction[1], direction[0]])))
    reach = past_end.speed_mm_s * dt + past_end.stripes_spread_mm + past_end.same_place_mm
    return across <= past_end.same_place_mm and past_end.same_place_mm < ahead <= reach


class SeamMap:
    """The legs the robot has seen: the one it follows, and the next one ahead."""

    def __init__(
        self,
        *,
        same_line_deg: float = 12.0,
        same_line_mm: float = 6.0,
        next_fades: float = 25.0,
        stops_short_mm: float = 15.0,
        runs_past_mm: float = 10.0,
        retrace_window_mm: float = 40.0,
    ) -> None:
        self.same_line = math.radians(same_line_deg)
        self.same_line_mm = same_line_mm
        # a next leg the ambient image shows stopping further than this short of where it would
        # meet the current leg does not meet it (a scratch, an ink line, another seam's stretch):
        # a leg's traced line stops about 5 mm short of its corner (the groove's rounding, the
        # other leg's half width), and its direction, a degree off, moves the meeting point by
        # 1-2 mm at 60 mm; twice that margin
        self.stops_short_mm = stops_short_mm
        # nor is a point the current leg was seen to run on past by more than this a corner of it
        # (a scratch or a seam meeting or crossing it there): at its corner a leg's crossings and its
        # traced dark line stop, but for the two stripes 5 mm apart and the groove's rounding round
        # the vertex; nor one the next leg's line was seen to run on through by as much (a marker
        # line crossing the seam under the stripes: an X, where a corner is an L, its next leg
        # starting at the vertex)
        self.runs_past_mm = runs_past_mm
        # a leg already followed is fitted this far (mm) either way of where another line lies, to
        # tell whether that line runs back along it: the stretch a next leg's points span (its
        # crossings under the stripes, 5 mm apart, over a few pictures' travel)
        self.retrace_window_mm = retrace_window_mm
        # a next leg not seen again for this long (the observations' clock) is forgotten: a
        # line glimpsed while turning at one corner is no guide to the next one
        self.next_fades = next_fades
        self.current: Leg | None = None
        self.next: Leg | None = None
        self.done_legs: list[Leg] = []
        # (point, travel out, the picture's time on the observations' clock), odom
        self.corner_seen: list[tuple[Vec, Vec, float]] = []
        # lines on the current leg past where it was seen to end: held until a later picture
        # shows the leg running on to them (:meth:`add`'s ``past_end``)
        self.held: list[HeldLine] = []

    def start(self, obs: LineObs, heading: Vec, *, steady: bool = True) -> None:
        d = obs.direction if obs.direction is not None else heading
        if d @ heading < 0:
            d = -d
        self.current = Leg(d / float(np.linalg.norm(d)))
        self.current.add(obs, steady)
        self.held = []

    def forget_next(self) -> None:
        """Drop the next leg and the corners the vision located: the line taken for the next
        leg did not stay in sight where a leg of the seam must (the tracker's judgement)."""
        self.next = None
        self.corner_seen = []

    def forget_seen_corners(self) -> None:
        """Drop the corners the vision located so far: a search starts afresh (what was seen
        before it, and not taken then, is no guide to what the search finds)."""
        self.corner_seen = []

    def retraced(self, leg: Leg, within: float, within_mm: float, *, but_the_last: bool = False) -> bool:
        """Whether ``leg`` runs back along one of the legs already followed
        (:meth:`Leg.runs_back_along`, their lines fitted over :attr:`retrace_window_mm`); with
        ``but_the_last``, the leg just left aside (the current leg runs from its end: at a
        sharp corner the two run side by side, parting slowly)."""
        done = self.done_legs[:-1] if but_the_last else self.done_legs
        return any(leg.runs_back_along(d, within, within_mm, self.retrace_window_mm) for d in done)

    def _on_leg(self, leg: Leg, obs: LineObs) -> bool:
        ang = _angle_between_lines(obs.direction, leg.direction) if obs.direction is not None else None
        if ang is not None and ang > self.same_line:
            return False
        # a line running the leg's way within a few degrees may lie further off it: the leg's
        # line is odometry's, and a turn in place at a corner drifts it by millimetres
        tol = self.same_line_mm * (2.5 if ang is not None and ang < math.radians(6.0) else 1.0)
        ref = leg.last_point()
        if ref is None:
            return True
        # perpendicular distance of the observed points from the leg's line through its last point
        n = np.array([-leg.direction[1], leg.direction[0]])
        fit = leg.local_fit(ref, 40.0)
        if fit is not None:
            ref, d, _, _ = fit
            n = np.array([-d[1], d[0]])
        return bool(np.all(np.abs((obs.points - ref) @ n) <= tol))

    def add(
        self,
        observations: list[LineObs],
        *,
        steady: bool = True,
        now: float | None = None,
        past_end: PastEnd | None = None,
    ) -> Assigned:
        """Place a picture's lines; returns how many went where, and the
        picture's lines on the current leg (``"on_current"``). ``now`` is the
        picture's time on the observations' clock (default: theirs).

        ``past_end``, where the tracker has seen the current leg end (its stripes went past
        its last point and crossed nothing of it): a line on the leg's line reaching more than
        ``past_end.margin_mm`` past that point that does not show the seam by itself (a lone
        crossing, or a line the ambient image alone shows: :func:`_shows_the_seam`) is held
        (``"held"``), not added, until a later picture's line on it lies further along
        (:func:`_runs_on_to`), or a line that does show it lies beyond it: a seam runs on under the
        moving stripes, so each picture sees it where the stripes have come to, while a speckle
        dropout lying on the leg's line is one picture's, and a mark there stays where it is
        (stripe b, then stripe a a picture later, see it at one place). Taken alone, one such
        dropout moved the leg's end 50 mm on past its corner (`randomized` seed 5: the robot
        then searched 118 mm past the corner and lost the seam). Then the held lines short of
        that later line are added with it (the seam runs through them to it); the others stay
        held. Without ``past_end`` what was held is dropped: the leg runs on, or the tracker
        has left it."""
        assigned: Assigned = {"current": 0, "next": 0, "other": 0, "on_current": [], "held": 0}
        if past_end is None:
            self.held = []
        if self.current is None:
            return assigned
        # where the leg ends as this picture finds it (its lines do not move it for each other)
        end = self.current.last_point() if past_end is not None else None
        beyond: list[tuple[LineObs, Vec]] = []
        previous = self.done_legs[-1] if self.done_legs else None
        if now is None:
            now = max((o.t_s for o in observations), default=None)
        if past_end is not None and now is not None:
            keep = (past_end.hold_pictures + 0.5) * past_end.frame_period_s
            self.held = [h for h in self.held if now - h.obs.t_s <= keep]
        if self.next is not None and now is not None and now - self.next.last_seen > self.next_fades:
            self.next = None
        for obs in observations:
            if self._on_leg(self.current, obs):
                if past_end is not None and end is not None:
                    tip = obs.points[int(np.argmax(obs.points @ self.current.direction))]
                    if float((tip - end) @ self.current.direction) > past_end.margin_mm:
                        beyond.append((obs, tip))
                        continue
                self.current.add(obs, steady)
                assigned["current"] += 1
                assigned["on_current"].append(obs)
            elif previous is not None and self._on_leg(previous, obs):
                assigned["other"] += 1  # the leg just left behind, still in view round the corner
            elif obs.direction is not None:
                if self.next is not None and self._on_leg(self.next, obs):
                    self.next.add(obs, steady)
                else:
                    self.next = self._new_leg(obs)
                assigned["next"] += 1
            else:
                assigned["other"] += 1
        if beyond:
            assert past_end is not None
            d = self.current.direction
            runs_on = [
                t for o, t in beyond if _shows_the_seam(o) or any(_runs_on_to(h, o, t, d, past_end) for h in self.held)
            ]
            to = max(runs_on, key=lambda t: float(t @ d)) if runs_on else None
            if to is not None:
                # the held lines the seam ran through to this picture's, in the order they were seen
                short = [float((h.tip - to) @ d) < 0.0 for h in self.held]
                for h in sorted((h for h, sh in zip(self.held, short, strict=True) if sh), key=lambda h: h.obs.t_s):
                    self.current.add(h.obs, h.steady)
                self.held = [h for h, sh in zip(self.held, short, strict=True) if not sh]
            for o, t in beyond:
                if to is not None and float((t - to) @ d) <= 0.0:
                    # this picture's lines up to the furthest the seam was seen run on to
                    self.current.add(o, steady)
                    assigned["current"] += 1
                    assigned["on_current"].append(o)
                    continue
                self.held.append(HeldLine(o, steady, t))
                assigned["held"] += 1
                if o.end is not None:
                    # where the ambient image showed the line stop is kept, held or not: the
                    # seam's end (Leg.end_seen_near) may lie a little past its last crossing
                    self.current.note_end(o.end)
        return assigned

    def _new_leg(self, obs: LineObs) -> Leg:
        assert obs.direction is not None  # only lines with a direction start a leg
        leg = Leg(obs.direction / float(np.linalg.norm(obs.direction)))
        leg.add(obs, True)
        return leg

    def corner_pictures(self, point: Vec, agree_mm: float = 15.0) -> int:
        """How many pictures located a corner within ``agree_mm`` of ``point``, among the last
        ten corners kept (those :meth:`corner` reads; two of one picture count once)."""
        return len({t for p, _, t in self.corner_seen[-10:] if math.dist(p, point) <= agree_mm})

    def observe_corners(self, corners: Iterable[SeenCorner], *, t_s: float) -> None:
        """Corners the vision located in the picture taken at ``t_s`` (the observations'
        clock): kept when they end the current leg and turn off it (a next leg within the
        same-line angle of this one is this leg seen twice: no corner)."""
        if self.current is None:
            return
        for point, t_in, t_out in corners:
            out = t_out / float(np.linalg.norm(t_out))
            if (
                float(t_in @ self.current.direction) > math.cos(self.same_line)
                and _angle_between_lines(out, self.current.direction) > self.same_line
            ):
                self.corner_seen.append((point, out, t_s))
        if len(self.corner_seen) > 50:
            del self.corner_seen[:-50]

    def _turn_of(self, travel: Vec) -> float:
        assert self.current is not None
        d1 = self.current.direction
        return float(wrap_angle(math.atan2(travel[1], travel[0]) - math.atan2(d1[1], d1[0])))

    def _intersection(self) -> Corner | None:
        """Where the current leg's line meets the next leg's, and the next leg's travel
        (from the corner towards where it was seen); None without a next leg, when the
        two lines run within the same-line angle of each other (the same leg seen twice,
        odometry having drifted between: such lines meet far off, or nowhere), when the
        ambient image showed the next leg's line stop short of the meeting point, or when the
        current leg was seen to run on past it (:meth:`Leg.runs_on_past`)."""
        if self.current is None or self.next is None or not (self.next.points or self.next.unsteady):
            return None
        cur = self.current
        ref = cur.last_point()
        fit = cur.local_fit(ref, 60.0) if ref is not None else None
        if fit is not None:
            p1, d1 = fit[0], fit[1]
        elif ref is not None:
            p1, d1 = ref, cur.direction
        else:
            return None
        nxt = np.asarray(self.next.points + self.next.unsteady, dtype=float)
        d2 = self.next.recent_direction()
        if d2 is None:
            return None
        if len(nxt) >= 4:
            f2 = fit_line(nxt)
            if f2 and f2.rms < 2.0 and np.ptp(nxt @ d2) > 8.0:
                d2 = f2.direction
        if _angle_between_lines(d1, d2) <= self.same_line:
            return None
        p2: Vec = nxt.mean(axis=0)
        t = np.linalg.solve(np.column_stack([d1, -d2]), p2 - p1)
        c: Vec = p1 + t[0] * d1
        if self.next.stops_short_of(c, self.stops_short_mm):
            return None  # the next leg's line was seen to stop before it reaches the current one
        if cur.runs_on_past(c, self.runs_past_mm):
            return None  # ... or the current leg was seen to run on through the meeting point
        travel: Vec = d2 if (p2 - c) @ d2 >= 0 else -d2
        if self.next.seen_behind(c, travel, self.runs_past_mm, self.same_line_mm):
            return None  # ... or the next leg's line was seen to run on through it: it crosses the seam
        return c, travel, self._turn_of(travel)

    def corner(self, *, near: Vec | None = None, reach_mm: float = math.inf, agree_mm: float = 15.0) -> Corner | None:
        """(corner point, next leg's travel direction, turn angle) once a next
        leg is known, else None. The travel direction points from the corner
        towards where the next leg was seen.

        Two sources: the corners the vision located in the ambient image (each
        picture's two traced lines, the most precise where they agree) and the
        intersection of the map's two legs (many pictures' stripes). The
        vision's are used when at least two of them lie within ``agree_mm`` of
        the intersection (or of each other, with no intersection known) — a
        line's direction off by a degree or two moves an intersection 60 mm
        away by 1–2 mm, so entries further off than that are another pair of
        lines crossing elsewhere, and the intersection is used instead. With
        ``near``, only corners within ``reach_mm`` of it count (a search's own
        reach round where it began). Neither is a corner where the current leg
        was seen to run on past it (:meth:`Leg.runs_on_past`).
        """
        if self.current is None:
            return None
        ix = self._intersection()
        if ix is not None and near is not None and math.dist(ix[0], near) > reach_mm:
            ix = None
        seen = [(p, t) for p, t, _ in self.corner_seen[-10:] if near is None or math.dist(p, near) <= reach_mm]
        if seen:
            pts = np.array([p for p, _ in seen])
            centre = ix[0] if ix is not None else np.median(pts, axis=0)
            keep = np.linalg.norm(pts - centre, axis=1) <= agree_mm
            if int(keep.sum()) >= 2:
                point: Vec = np.median(pts[keep], axis=0)
                if not self.current.runs_on_past(point, self.runs_past_mm):
                    travel: Vec = np.array([t for (_, t), k in zip(seen, keep, strict=True) if k]).mean(axis=0)
                    travel = travel / float(np.linalg.norm(travel))
                    if self.next is None or not self.next.seen_behind(
                        point, travel, self.runs_past_mm, self.same_line_mm
                    ):
                        return point, travel, self._turn_of(travel)
        return ix

    def advance(self, corner_point: Vec, travel: Vec, seen: LineObs | None = None) -> None:
        """The robot turned onto the next leg at the corner.

        ``seen`` is the next leg as the stripes cross it at the end of the
        turn, when there is such a line: the leg then starts afresh from it.
        What was seen of the next leg before the turn (and the corner point)
        was placed with the odometry of then, and a turn about the corner
        drives O sideways, where the wheels slip most: under slip those points
        lie several millimetres off the leg as it is seen now, which is where
        the tracker must steer and what later pictures are matched against.
        """
        if self.current is not None:
            self.done_legs.append(self.current)
        travel = travel / np.linalg.norm(travel)
        if seen is not None:
            leg = Leg(travel)
            leg.add(seen, True)
        else:
            # the next leg as seen is kept if it runs the way the robot turned to; otherwise it was
            # some other line, and the new leg starts afresh from the corner
            nxt = self.next
            leg = (
                nxt
                if nxt is not None and _angle_between_lines(nxt.direction, travel) <= self.same_line
                else Leg(travel)
            )
            leg.unsteady.append((float(corner_point[0]), float(corner_point[1])))
        leg.direction = travel
        leg.start = np.array(corner_point, dtype=float)
        leg.directions = [d if d @ leg.direction >= 0 else -d for d in leg.directions]
        self.current = leg
        self.next = None
        self.corner_seen = []
        self.held = []
