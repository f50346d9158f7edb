"""From a mission's image records to database rows, one image at a time.

:class:`Recorder` is the mission's ``on_image`` hook: each record becomes an
images row and one readings row per stripe crossing, committed before the
mission moves on. The crossings are those that passed the vision's crossing
gate (``seamtrack.vision.gate``); what it refused is no reading and is never
judged, but is kept in the images row's ``measurement`` JSON (``refused``).
It reads the records by their attributes (what ``seamtrack.mission.ImageRecord``
and the vision's ``Measurement`` carry) and imports neither.

Where along the seam a reading lies, and on which leg:
- in simulation, ``locate`` (given by the caller, who may use the world) maps
  a world point to its arc length and leg on the true seam;
- without it, the position is the odometry distance travelled by O plus the
  crossing's distance ahead of O, and legs are told apart by the seam's
  heading in the odom frame (a change of more than ``corner_deg``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from seamtrack.records.store import Store
from seamtrack.records.travel import travel_signs

__all__ = ["Recorder", "image_row", "decision_json", "measurement_json", "uncertainty_columns"]

Locate = Callable[[np.ndarray], "list[tuple[float, int, int] | None]"]
Evaluate = Callable[[Any], dict[str, Any]]
# The mission's StepRecord and the vision's Measurement: the records are handed
# them and read their fields, but may not import the packages that make them
# (the layers of DESIGN.md section 5).
StepRecord = Any
Measurement = Any


# A located arc length further than this from the crossing's true one lies on the
# other leg of a corner (a point within a few mm of both legs): well above the
# crossings' position errors (tenths of a mm), well below a leg's length.
_NEAR_CORNER_MM = 5.0


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def decision_json(decision: Any) -> list[dict[str, Any]]:
    """The actions of a decision as plain data (mm, rad, mm/s, rad/s)."""
    out = []
    for a in decision.actions:
        if hasattr(a, "forward_mm"):
            out.append({"move": {"forward_mm": a.forward_mm, "left_mm": a.left_mm, "yaw_rad": a.yaw, "why": a.why}})
        else:
            out.append({"drive": {"vx_mm_s": a.vx, "vy_mm_s": a.vy, "omega_rad_s": a.omega}})
    return out


def measurement_json(m: Measurement) -> dict[str, Any]:
    """``Measurement.to_json()`` without its timing (which differs on every run)."""
    d: dict[str, Any] = m.to_json()
    d.pop("timing_ms", None)
    return d


def image_row(rec: StepRecord, path_mm: float, evaluation: dict[str, Any] | None = None) -> dict[str, Any]:
    """The images row of one record."""
    m, odo, d = rec.measurement, rec.odometry, rec.decision
    seams = m.seams
    first = seams[0] if seams else None
    quality = None
    if first is not None and first.crossings:
        quality = float(np.mean([c.quality.score for c in first.crossings]))
    row = {
        "image_idx": rec.index,
        "t_s": rec.t_s,
        "odom_x_mm": odo.pose.x,
        "odom_y_mm": odo.pose.y,
        "odom_yaw_rad": odo.pose.yaw,
        "odom_sigma_xy_mm": odo.sigma_xy_mm,
        "path_mm": path_mm,
        "case": m.case,
        "reason": m.reason or None,
        "n_seams": len(seams),
        "theta_rad": None if first is None else first.theta,
        "offset_mm": None if first is None else first.offset_mm,
        "offset_at_o_mm": None if first is None else first.offset_at_o_mm,
        "quality": quality,
        "command": json.dumps(decision_json(d)),
        "note": d.note,
        "search": int(d.search),
        "finished": int(d.finished),
        "lost": int(d.lost),
        "vision_ms": _finite(rec.vision_ms),
        "control_ms": _finite(rec.control_ms),
        "measurement": json.dumps(measurement_json(m), separators=(",", ":")),
    }
    if rec.truth is not None:
        truth = rec.truth
        pose = truth.pose
        row.update({"true_x_mm": pose.x, "true_y_mm": pose.y, "true_yaw_rad": pose.yaw, "true_case": truth.case})
        if truth.seams:
            ts = truth.seams[0]
            row.update(
                {"true_theta_rad": ts.theta, "true_offset_mm": ts.offset_mm, "true_offset_at_o_mm": ts.offset_at_o_mm}
            )
    if evaluation:
        row.update(evaluation)
    return row


def uncertainty_columns(c: Any) -> dict[str, float | None]:
    """The readings columns of a crossing's uncertainties (``gap_u`` / ``flush_u``: u, U, k
    and its systematic part, the Type B components the readings of one stretch share:
    calibration, edge break; None where not evaluated)."""
    out: dict[str, float | None] = {}
    for name, u in (("gap", c.gap_u), ("flush", c.flush_u)):
        out[f"{name}_u_mm"] = None if u is None else u.u_mm
        out[f"{name}_U95_mm"] = None if u is None else u.U_mm  # U: SQL names ignore case
        out[f"{name}_k"] = None if u is None else u.k
        out[f"{name}_u_sys_mm"] = None if u is None else u.part("B")
    return out


def _finite(v: float) -> float | None:
    return float(v) if v is not None and math.isfinite(v) else None


class Recorder:
    """The mission's ``on_image`` hook that writes every record to the database.

    Parameters
    ----------
    store : Store
    run_id : int
        From :meth:`Store.begin_run`.
    locate : callable, optional
        Simulation: world points (N, 2) mm -> for each, (arc length mm, seam, leg) on the
        true seam, or None (not near a seam). Called once per image.
    evaluate : callable, optional
        Simulation: true pose -> the truth-based columns of the images row
        (``position_error_mm``, ``position_error_at_o_mm``, ``angle_error_rad``,
        ``straight``, ``true_s_mm``, ``true_leg``).
    leg_of : callable, optional
        Simulation: (arc length, seam index) -> the leg there (with ``locate``).
    corner_deg : float
        Without ``locate``: a seam line whose odom heading differs from the
        current leg's by more than this starts the next leg.
    """

    def __init__(
        self,
        store: Store,
        run_id: int,
        *,
        locate: Locate | None = None,
        evaluate: Evaluate | None = None,
        corner_deg: float = 30.0,
        leg_of: Callable[[float, int], int] | None = None,
    ) -> None:
        self.store = store
        self.leg_of = leg_of
        self.run_id = run_id
        self.locate = locate
        self.evaluate = evaluate
        self.corner = math.radians(corner_deg)
        self.images = 0
        self.readings = 0
        self._path_mm = 0.0
        self._last_xy: np.ndarray | None = None
        self._leg = 0
        self._leg_heading: float | None = None

    def __call__(self, rec: StepRecord) -> None:
        xy = rec.odometry.pose.xy
        if self._last_xy is not None:
            self._path_mm += float(np.hypot(*(xy - self._last_xy)))
        self._last_xy = xy
        evaluation = self.evaluate(rec.truth.pose) if (self.evaluate is not None and rec.truth is not None) else None
        row = image_row(rec, self._path_mm, evaluation)
        readings = self._readings(rec)
        self.store.add_image(self.run_id, row, readings)
        self.images += 1
        self.readings += len(readings)

    # --- readings ----------------------------------------------------------
    def _odom_legs(self, rec: StepRecord, seams: Any) -> list[int]:
        """Leg of each seam line from its heading in the odom frame (no truth)."""
        yaw = rec.odometry.pose.yaw
        headings = [None if s.theta is None else _wrap(yaw + math.pi / 2 - s.theta) for s in seams]
        legs = []
        for k, h in enumerate(headings):
            if h is None or self._leg_heading is None:
                if h is not None and self._leg_heading is None:
                    self._leg_heading = h
                legs.append(self._leg)
                continue
            dev = _wrap(h - self._leg_heading)
            if abs(dev) <= self.corner:
                legs.append(self._leg)
                self._leg_heading = _wrap(self._leg_heading + 0.2 * dev)
            elif k == 0 and rec.measurement.case == "single":
                # the only line seen now runs another way: the robot is on the next leg
                self._leg += 1
                self._leg_heading = h
                legs.append(self._leg)
            else:
                legs.append(self._leg + 1)
        return legs

    def _readings(self, rec: StepRecord) -> list[dict[str, Any]]:
        seams = rec.measurement.seams
        if not seams:
            return []
        pose = rec.odometry.pose
        c_, s_ = math.cos(pose.yaw), math.sin(pose.yaw)
        truth = rec.truth
        true_pose = truth.pose if truth is not None else None
        odom_legs = self._odom_legs(rec, seams) if self.locate is None or true_pose is None else None
        signs = travel_signs(rec.measurement, rec.decision.travel_headings_at(pose))
        out = []
        truth_s: list[float | None] = []
        for k, line in enumerate(seams):
            sign = signs[k]
            for c in line.crossings:
                ox = pose.x + c_ * c.x_mm - s_ * c.y_mm
                oy = pose.y + s_ * c.x_mm + c_ * c.y_mm
                r = {
                    "image_idx": rec.index,
                    "line": k,
                    "stripe": c.stripe,
                    "x_mm": c.x_mm,
                    "y_mm": c.y_mm,
                    "z_mm": c.z_mm,
                    "odom_x_mm": ox,
                    "odom_y_mm": oy,
                    "gap_mm": c.gap_mm,
                    "gap_source": c.gap_source,
                    # relative to the seam's direction of travel (records.travel)
                    "flush_mm": sign * c.flush_mm,
                    "width_along_mm": c.width_along_mm,
                    "quality": c.quality.score,
                    "s_mm": self._path_mm + c.x_mm,
                    "s_frame": "odom",
                    **uncertainty_columns(c),
                }
                if true_pose is not None:
                    w = true_pose.apply([c.x_mm, c.y_mm])
                    r["world_x_mm"], r["world_y_mm"] = float(w[0]), float(w[1])
                    t = None if truth is None else truth.crossing_near(c.stripe, c.y_mm)
                    if t is not None:
                        r["true_gap_mm"] = t.gap_mm
                        r["true_flush_mm"] = t.travel_flush_mm if t.travel_flush_mm is not None else t.flush_mm
                    truth_s.append(None if t is None else t.s_mm)
                if odom_legs is None:
                    r["leg"], r["leg_source"] = None, "world"  # unless located below
                else:
                    r["leg"], r["leg_source"] = odom_legs[k], "odom"
                out.append(r)
        if odom_legs is None and out and self.locate is not None:
            located = self.locate(np.array([[r["world_x_mm"], r["world_y_mm"]] for r in out]))
            for r, loc, ts in zip(out, located, truth_s, strict=True):
                if loc is not None:
                    r["s_mm"], r["seam"], r["leg"] = float(loc[0]), int(loc[1]), int(loc[2])
                    r["s_frame"] = "world"
                    if ts is not None and abs(ts - loc[0]) > _NEAR_CORNER_MM:
                        # near a corner the nearest seam point can lie on the other leg: the
                        # crossing's own arc length (the truth's) says where on the seam it is
                        r["s_mm"] = float(ts)
                        r["leg"] = int(self.leg_of(ts, int(loc[1]))) if self.leg_of is not None else r["leg"]
        return out
