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

Modes: ``acquire`` (first sight: steer onto the seam line), ``follow``,
``turn`` (in place at a corner), ``to_end`` (the leg ended ahead with no next
leg known: run up to its last point), ``search``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from seamtrack.messages import Decision, Drive, Measurement
from seamtrack.control.seam_map import LineObs, SeamMap, corners_of, observations_of
from seamtrack.geometry import Pose2, fit_line, wrap_angle

__all__ = ["ContinuousParams", "ContinuousController"]


@dataclass(frozen=True)
class ContinuousParams:
    """Gains and limits of the continuous tracker (mm, rad, s)."""

    speed: float = 120.0  # forward speed on straight runs (mm/s)
    approach_speed: float = 30.0  # forward speed while closing in on the seam at first sight
    accel: float = 250.0  # deceleration planned into a corner (mm/s^2)
    omega_max: float = math.radians(60.0)  # turn rate at corners (rad/s)
    yaw_accel: float = math.radians(180.0)  # angular deceleration planned into a turn (rad/s^2)
    k_lateral: float = 4.0  # 1/s: sideways speed per mm of lateral error
    k_heading: float = 4.0  # 1/s: yaw rate per rad of heading error
    k_corner: float = 3.0  # 1/s: holding O on the corner while turning
    window_mm: float = 35.0  # half-length of the map window fitted round O
    stripe_x_mm: float = 65.0  # the rear stripe's distance ahead of O
    pivot_x_mm: float = 67.5  # the stripes' centre: what turns about a corner
    late_turn_mm: float = 30.0  # a corner seen this far behind the stripes' centre is turned about from there
    min_leg_mm: float = 20.0  # a corner closer than this to the last one is the last one seen again
    search_reach_mm: float = 110.0  # a corner found by a search lies within this of where it began
    end_margin_mm: float = 8.0  # stripes this far past the last seen point: the leg has ended
    search_turn: float = math.radians(150.0)  # bounded search: this far each way
    closed_seam: bool = True
    close_turn_tol: float = math.radians(30.0)
    close_overrun_mm: float = 60.0
    max_speed_lateral: float = 80.0

    def __post_init__(self) -> None:
        if not (self.speed > 0 and self.accel > 0 and self.omega_max > 0):
            raise ValueError("speed, accel and omega_max must be positive")


class ContinuousController:
    """Velocity commands at every frame from the picture and the odometry."""

    name = "continuous"
    continuous = True

    def __init__(self, params: ContinuousParams = ContinuousParams()) -> None:
        self.p = params
        self.map = SeamMap()
        self.mode = "acquire"
        self._corner = None  # (point, travel, turn) being run up to / turned at
        self._search = None  # (target angles, index, centre point)
        self._last_yaw = None
        self._turned = 0.0
        self._start_xy = None
        self._start_heading = None
        self._unseen = 0
        self._seen_now = None
        self._pivot_body = None
        self._frame_obs = []
        self._last_omega = 0.0
        self._t = 0.0  # the map's clock: pictures seen (25 a second at the reference frame rate)

    # ------------------------------------------------------------------
    def decide(self, m: Measurement, pose: Pose2) -> Decision:
        d = self._decide(m, pose)
        drive = d.drive
        self._last_omega = drive.omega if drive is not None else 0.0
        return d

    def _decide(self, m: Measurement, pose: Pose2) -> Decision:
        p = self.p
        self._t += 1.0
        self._track_heading(pose)
        obs = observations_of(m, pose, self._t)
        self._frame_obs = obs
        if self.map.current is None:
            return self._first_sight(obs, pose)
        # points seen while turning in place (at a corner, searching) or lining up at first
        # sight (sideways and turning, where Mecanum odometry is at its worst) go apart:
        # odometry lags the camera then, and they would bend the map; following a bend is
        # steady driving
        steady = self.mode in ("follow", "to_end") or (self.mode != "acquire"
                                                         and abs(self._last_omega) < math.radians(8.0))
        assigned = self.map.add(obs, steady=steady, now=self._t)
        if self.mode != "turn":
            self.map.observe_corners(corners_of(m, pose))
        self._unseen = 0 if any(not o.ambient for o in assigned["on_current"]) else self._unseen + 1
        seen = [o for o in assigned["on_current"] if o.direction is not None and not o.ambient]
        self._seen_now = max(seen, key=lambda o: o.weight) if seen else None
        if self._back_at_start(pose):
            return Decision((Drive(),), finished=True, note="back at the start after once round")
        if self.mode == "search":
            return self._searching(pose)
        # once turning, the corner stays as it was when the turn began (the picture then says
        # when the turn is done, see _turning): lines seen mid-turn, with the stripes across both
        # legs at once, are the least sure of all
        corner = self.map.corner() if self.mode != "turn" else None
        if corner is not None and self._plausible(corner, pose):
            self._corner = corner
            if self.mode in ("follow", "to_end", "acquire"):
                self.mode = "follow"
        if self.mode == "turn" or (self._corner is not None and self._at(self._corner[0], pose)):
            return self._turning(pose)
        return self._following(pose)

    # --- the modes ----------------------------------------------------
    def _first_sight(self, obs: list[LineObs], pose: Pose2) -> Decision:
        with_dir = [o for o in obs if o.direction is not None and not o.ambient]
        if not with_dir:
            return self._start_search(pose, note="no seam in sight at the start")
        # the most aligned line: the one to follow (a second one is a corner ahead)
        best = max(with_dir, key=lambda o: abs(float(o.direction @ pose.heading)))
        self.map.start(best, pose.heading, steady=False)  # lining up comes next: see _decide
        self.map.add([o for o in obs if o is not best], steady=False)
        self._seen_now = best
        return self._following(pose)

    def _target_line(self, pose: Pose2):
        """The seam line to steer O onto: fitted to the map round O, else the
        line ahead extrapolated back (at first sight)."""
        leg = self.map.current
        fit = leg.local_fit(pose.xy, self.p.window_mm)
        if fit is not None:
            return fit[0], fit[1], True
        pts = np.asarray((leg.points + leg.unsteady)[-40:]).reshape(-1, 2)
        d = leg.recent_direction() if leg.directions else leg.direction
        if len(pts) >= 4:
            f = fit_line(pts)
            if f and np.ptp(pts @ d) > 8.0:
                d2 = f.direction if f.direction @ d >= 0 else -f.direction
                return f.point, d2, False
        if len(pts) == 0:
            return pose.xy + self.p.pivot_x_mm * pose.heading, d, False
        return pts.mean(axis=0), d, False

    def _errors(self, pose: Pose2, point, direction):
        """Lateral offset of the line at O (left +) and heading error (rad), body frame."""
        inv = pose.inverse()
        pb = inv.apply(point)
        db = inv.rotate(direction)
        psi = math.atan2(db[1], db[0])
        y0 = pb[1] - pb[0] * math.tan(psi) if abs(math.cos(psi)) > 0.2 else pb[1]
        return y0, psi

    def _following(self, pose: Pose2) -> Decision:
        p = self.p
        leg = self.map.current
        point, direction, local = self._target_line(pose)
        y0, psi = self._errors(pose, point, direction)
        curvature = 0.0
        now = self._seen_now if self._corner is None else None
        if now is not None and (self.mode == "acquire" or self._straight_ahead(pose)):
            # the seam from O to the stripes is straight: steer on the line seen in this very
            # picture, with no odometry between seeing and steering
            y0, psi = self._errors(pose, now.points.mean(axis=0), now.direction)
            local = True
        else:
            # a bend between O and the stripes (or no line in this picture): steer on the map at O
            curvature = self._curvature(pose, direction)
        # on first sight, line up on the seam in place (sideways and turning), then go
        settled = abs(y0) < 0.3 and abs(psi) < math.radians(0.3)
        if self.mode != "acquire" or settled:
            speed = p.speed
        else:
            speed = p.approach_speed if (abs(y0) < 1.0 and abs(psi) < math.radians(1.0)) else 0.0
        note = "follow"
        last = leg.last_point()
        stripes_at = float((pose.xy - last) @ leg.direction) + p.stripe_x_mm if last is not None else 0.0
        if self._corner is not None:
            c = self._corner[0]
            # run up until the stripes' centre is over the corner (then turn about it)
            ahead = float((c - pose.xy) @ direction) - p.pivot_x_mm
            # the fastest speed that still stops there (seen late, just past it: back up onto it)
            speed = math.copysign(min(speed, math.sqrt(2 * p.accel * abs(ahead)) + 2.0), ahead)
            note = f"corner in {ahead:.0f} mm, turn {math.degrees(self._corner[2]):+.0f} deg"
        elif last is not None and stripes_at > p.end_margin_mm and self._unseen > 1:
            # the stripes are past the last point seen on this leg and see nothing of it: it ends there
            self.mode = "to_end"
            ahead = float((last - pose.xy) @ direction)
            speed = min(speed, math.sqrt(2 * p.accel * max(ahead, 0.0)))
            note = f"leg ends {ahead:.0f} mm ahead"
            if ahead < 1.0:
                return self._start_search(pose, note="the leg ended with no next leg in sight")
        elif self.mode == "acquire" and settled:
            self.mode = "follow"
        if self.mode == "follow" and self._start_xy is None and local and abs(y0) < 1.0:
            self._start_xy = pose.xy.copy()
            self._start_heading = pose.heading.copy()
            self._turned = 0.0
        vx = speed * max(math.cos(psi), 0.0) if speed >= 0 else speed
        # first sight: line up gently (the stripes must keep the seam in view)
        vy_max = p.max_speed_lateral if self.mode != "acquire" else 0.5 * p.max_speed_lateral
        w_max = p.omega_max if self.mode != "acquire" else p.omega_max / 3
        vy = float(np.clip(p.k_lateral * y0, -vy_max, vy_max))
        omega = float(np.clip(p.k_heading * psi + vx * curvature, -w_max, w_max))
        return Decision((Drive(vx, vy, omega),), note=note, info={"lateral_mm": y0, "heading": psi})

    def _straight_ahead(self, pose: Pose2) -> bool:
        """Whether the seam from just behind O to the stripes may be taken as
        straight: unless the map shows a coherent bend there (a parabola fits
        the steady points well and its curvature is that of a real bend)."""
        leg = self.map.current
        pts = np.asarray(leg.points[-400:])
        if len(pts) < 12:
            return True
        d = leg.direction
        rel = pts - pose.xy
        s = rel @ d
        sel = (s > -20.0) & (s < self.p.stripe_x_mm + 10.0)
        if sel.sum() < 12 or np.ptp(s[sel]) < 40.0:
            return True
        u = s[sel]
        w = rel[sel] @ np.array([-d[1], d[0]])
        coef, res, *_ = np.polyfit(u, w, 2, full=True)
        rms = math.sqrt(float(res[0]) / sel.sum()) if len(res) else 0.0
        kappa = 2.0 * coef[0]
        return not (rms < 0.3 and abs(kappa) > 1.0 / 2000.0)

    def _curvature(self, pose: Pose2, direction) -> float:
        """Signed curvature of the mapped seam just ahead of O (1/mm), 0 on a straight leg."""
        leg = self.map.current
        ahead = leg.local_fit(pose.xy + 30.0 * direction, self.p.window_mm)
        if ahead is None:
            return 0.0
        dpsi = math.atan2(direction[0] * ahead[1][1] - direction[1] * ahead[1][0], float(direction @ ahead[1]))
        kappa = dpsi / 30.0
        return kappa if abs(kappa) > 1.0 / 5000.0 else 0.0

    def _at(self, c, pose: Pose2) -> bool:
        """The stripes' centre has reached the corner (along the leg), or has just
        passed it (a corner seen late): turn about it from there."""
        leg = self.map.current
        ahead = float((c - pose.xy) @ leg.direction) - self.p.pivot_x_mm
        return -self.p.late_turn_mm <= ahead <= 0.5

    def _turning(self, pose: Pose2) -> Decision:
        """Turn onto the next leg about the corner under the stripes' centre: the
        stripes stay on the seam through the turn, so no part of the next leg
        goes unmeasured, and O swings round onto the next leg's line."""
        p = self.p
        self.mode = "turn"
        c, travel, turn = self._corner
        target = math.atan2(travel[1], travel[0])
        rem = float(wrap_angle(target - pose.yaw))
        # once a stripe crosses the next leg nearly square, the picture says how far is left to
        # turn better than odometry does (its heading drifts with every turn in place)
        seen = None
        for o in self._frame_obs:
            if o.direction is None or o.ambient or float(o.direction @ travel) <= math.cos(math.radians(30.0)):
                continue
            psi = self._errors(pose, o.points.mean(axis=0), o.direction)[1]
            if abs(psi) < math.radians(15.0):
                seen, rem = o, psi
                travel = o.direction / np.linalg.norm(o.direction)  # within 30° of it: the same way
                self._corner = (c, travel, turn)
                break
        if abs(rem) < math.radians(0.5):
            # the line the stripes cross now is the next leg: the map restarts it from there
            self.map.advance(c, travel, seen=seen)
            self._corner = None
            self._pivot_body = None
            self._seen_now = None  # what this picture showed was sorted against the old leg
            self.mode = "follow"
            return self._following(pose)
        # the fastest turn rate that still stops on the new heading
        omega = math.copysign(min(p.omega_max, math.sqrt(2 * p.yaw_accel * abs(rem)), 4.0 * abs(rem) + 0.02), rem)
        pivot = pose.inverse().apply(c)  # the corner in the body frame
        if math.hypot(pivot[0] - p.pivot_x_mm, pivot[1]) > 3 * p.late_turn_mm:
            pivot = np.array([0.0, 0.0])  # a corner far off (odometry has drifted): turn about O
            self._pivot_body = pivot
        if self._pivot_body is None:
            # where the corner lies under the stripes as the turn begins: held there through it
            self._pivot_body = np.array([min(max(pivot[0], p.pivot_x_mm - p.late_turn_mm), p.pivot_x_mm), 0.0])
        # velocity of O that keeps the corner still while turning at omega, plus a pull of the
        # corner back to its place under the stripes
        vx = omega * pivot[1] + p.k_corner * (pivot[0] - self._pivot_body[0])
        vy = -omega * pivot[0] + p.k_corner * (pivot[1] - self._pivot_body[1])
        return Decision((Drive(float(vx), float(vy), omega),),
                        note=f"turning at the corner, {math.degrees(rem):+.1f} deg to go")

    def _start_search(self, pose: Pose2, note: str) -> Decision:
        # turn either way in widening sweeps (relative to the heading at the start of the
        # search): the stripes, 65 mm out, see a leg leaving O within about 45° of the heading
        wide = self.p.search_turn
        self._search = {"targets": [math.radians(90.0), -math.radians(90.0), wide, -wide], "i": 0,
                        "turned": 0.0, "yaw": pose.yaw, "centre": pose.xy.copy()}
        self.mode = "search"
        return self._searching(pose, note)

    def _searching(self, pose: Pose2, note: str = "searching") -> Decision:
        p = self.p
        if self.map.next is not None:
            corner = self.map.corner()
            # the stripes sweep a circle 65-70 mm round O: a corner much further from where the
            # search began was not found by it (a line seen elsewhere, or two lines crossing far off)
            if corner is not None and math.dist(corner[0], self._search["centre"]) <= p.search_reach_mm:
                self._corner = corner
                self.mode = "turn"
                self._search = None
                return self._turning(pose)
        sr = self._search
        sr["turned"] += float(wrap_angle(pose.yaw - sr["yaw"]))
        sr["yaw"] = pose.yaw
        rem = sr["targets"][sr["i"]] - sr["turned"]
        if abs(rem) < math.radians(2.0):
            sr["i"] += 1
            if sr["i"] >= len(sr["targets"]):
                if p.closed_seam:
                    return Decision((Drive(),), lost=True, note="bounded search found no seam: lost")
                return Decision((Drive(),), finished=True, note="the seam has ended (bounded search found nothing)")
            rem = sr["targets"][sr["i"]] - sr["turned"]
        omega = float(np.clip(2.0 * rem, -p.omega_max, p.omega_max))
        if abs(omega) < 0.15:
            omega = math.copysign(0.15, rem)
        hold = pose.inverse().rotate(sr["centre"] - pose.xy) * p.k_corner
        return Decision((Drive(float(hold[0]), float(hold[1]), omega),), search=True, note=note)

    # --- bookkeeping ----------------------------------------------------
    def _plausible(self, corner, pose: Pose2) -> bool:
        """A corner must lie ahead of O (or at it) and near the end of what was seen of the leg."""
        c, travel, turn = corner
        leg = self.map.current
        # corners from about 30° to 170° (turns of 10° to 150°, with margin); never back the way we came
        if not math.radians(10.0) <= abs(turn) <= math.radians(160.0):
            return False
        if leg.start is not None and float((c - leg.start) @ leg.direction) < self.p.min_leg_mm:
            return False  # the corner this leg began at, seen again round the stripes
        last = leg.last_point()
        ahead = float((c - pose.xy) @ leg.direction)
        past_last = float((c - last) @ leg.direction) if last is not None else 0.0
        # two pictures at least: one odd line (a stripe lying along a gap, say) is no corner
        seen = max(len(self.map.corner_seen), len(self.map.next.directions) if self.map.next is not None else 0)
        return ahead > -5.0 and past_last < 90.0 and seen >= 2

    def _track_heading(self, pose: Pose2) -> None:
        if self._last_yaw is not None:
            self._turned += float(wrap_angle(pose.yaw - self._last_yaw))
        self._last_yaw = pose.yaw

    def _back_at_start(self, pose: Pose2) -> bool:
        p = self.p
        if not p.closed_seam or self._start_xy is None or self.mode != "follow":
            return False
        if abs(self._turned) < 2 * math.pi - p.close_turn_tol:
            return False
        h = self._start_heading
        if float(pose.heading @ h) < math.cos(p.close_turn_tol):
            return False
        ahead = float((self._start_xy - pose.xy) @ h)
        # past the start by more than odometry drifts in a loop, so the readings close it
        return ahead <= -p.close_overrun_mm
