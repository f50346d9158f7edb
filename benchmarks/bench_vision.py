"""Accuracy and speed of `seamtrack.vision.measure` against the renderer's ground truth.

Usage::

    python benchmarks/bench_vision.py [--per-world N] [--seed S] [--repeat R] [--per-corner C]
    python benchmarks/bench_vision.py --corners-only [--per-corner C]
    python benchmarks/bench_vision.py --speed-only [--speed-per-world N] [--repeat R] [--profile]

Prints one JSON object. Accuracy is measured on frames rendered with the
``realistic`` profile (each frame its own seed: its own noise and its own
calibration residuals) at seeded random poses on the built-in worlds:

- single-seam poses on ``straight``, ``curve``, ``curved-skin`` and the legs of
  ``paper-sawtooth``: the seam at a random arc length, the robot 2–40° askew
  either way, the seam crossing stripe b within ±55 mm of the centre line;
- double-case poses at the two acute (50°) corners of ``paper-sawtooth``: the
  robot along the incoming leg (±15°) with the corner just ahead of or
  between the stripes, kept when the truth is "double" and each stripe's
  crossings are at least 3 mm apart (two gaps the stripe can tell apart);
- seamless frames of ``plain`` (rivet rows), anywhere, any heading.

Corners (``corners``): at every corner of ``paper-sawtooth`` (100°, 50° and 90°),
``--per-corner`` poses on the incoming leg (within 2 mm and 2° of it), stripe b
from 20 mm before the corner to 15 mm past it: the fraction of frames where
the NEXT leg is reported (a seam line within 3° and 1.5 mm of it, crossed by
the stripes or seen in the ambient image only), overall and by distance, its
direction error, how often the corner itself is located (Measurement.corners)
and how well, and the lines that match no leg at all (false lines).

Every frame of a world is measured with the edge break that world's file
declares for its panels (``edge``, ``edge_mm``), as a user gives the part's
from its drawing (``measure(..., edge_break=EdgeBreak("round", 0.1))``): the
gap is then read wall to wall, as the truth's is (`gap_mm_by_world` shows it
world by world).

The stripe-centre figure is measured on the ``ideal`` profile against the
sheet projected through the (then exact) sensor model on the true surface,
away from gaps and rivet heads. A diagnostic repeats a quarter of the
single-seam frames with no calibration residuals (true head = calibrated
head), to show how much of the offset error the calibration leaves.

Speed (``speed_one_core``; alone with ``--speed-only [--speed-per-world N]
[--profile]``): the time of one ``measure`` call per frame on one core (the
process pinned to one CPU, OpenCV to one thread), each frame's least over
``--repeat`` calls, as the thread's CPU time and as wall time, p50 / p95 / max
over ``realistic`` and ``randomized`` frames of each kind (single seam, double
case, seamless), with the load average: the machine is shared, and the CPU time
holds far less of the others' load than the wall time. ``cpu_first_ms`` is the
first pass's CPU time (the caches a run fills still cold).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import sys
import time

import cv2
import numpy as np

from bench_frame import cpu_profile  # the benchmarks' one CPU profile table (run as scripts)
from seamtrack import assembly
from seamtrack.geometry import Pose2
from seamtrack.sensor import reference_head
from seamtrack.sim.render import Renderer
from seamtrack.sim.truth import stripe_trace, truth_at
from seamtrack.sim.world_file import load_world
from seamtrack.vision import EdgeBreak, measure
from seamtrack.vision.calib import vision_geometry
from seamtrack.vision.stripes import extract_stripe

B_MM = 70.0


def declared_edge_break(world) -> EdgeBreak:
    """The panels' edge break as a user declares it from the part's drawing: here the
    world file's nominal finish, as ``seamtrack run`` takes it, the same for every frame
    of the world, never anything fitted to what the renderer draws."""
    edge = assembly.declared_edge_break(world)
    if edge is None:
        raise ValueError(f"world {world.name}: seams with different edge finishes need one measure() setting each")
    return edge


def pose_from_seam_point(p, heading, askew_deg, offset_mm, x_mm=B_MM) -> Pose2:
    yaw = math.atan2(heading[1], heading[0]) + math.radians(askew_deg)
    h = np.array([math.cos(yaw), math.sin(yaw)])
    left = np.array([-h[1], h[0]])
    o = np.asarray(p) - x_mm * h - offset_mm * left
    return Pose2(float(o[0]), float(o[1]), yaw)


def single_poses(world, rng, n, askew_deg=(2.0, 40.0), offset_mm=55.0):
    """``n`` single-seam poses clear of the seam's ends and corners: the robot turned
    ``askew_deg`` (a range, either way) from the seam, the seam within ``offset_mm``."""
    seam = world.seams[0]
    corners = [c[0] for c in seam.corners]
    out = []
    while len(out) < n:
        s = rng.uniform(0, seam.length)
        if not seam.closed and (s < 100 or s > seam.length - 100):
            continue
        if any(min(abs(s - c), seam.length - abs(s - c)) < 120 for c in corners):
            continue
        askew = rng.uniform(*askew_deg) * rng.choice([-1, 1])
        lateral = rng.uniform(-offset_mm, offset_mm)
        out.append(pose_from_seam_point(seam.point_at(s), seam.tangent_at(s), askew, lateral))
    return out


def double_poses(world, head, rng, n):
    seam = world.seams[0]
    acute = [c for c in seam.corners if abs(c[2]) > math.radians(100)]
    out = []
    tries = 0
    while len(out) < n and tries < 50 * n:
        tries += 1
        s_c, vertex, _ = acute[rng.integers(len(acute))]
        t_in = seam.tangent_at(s_c - 1.0)
        yaw = math.atan2(t_in[1], t_in[0]) + math.radians(rng.uniform(-15, 15))
        h = np.array([math.cos(yaw), math.sin(yaw)])
        left = np.array([-h[1], h[0]])
        vx, vy = rng.uniform(64.0, 90.0), rng.uniform(-30.0, 30.0)  # the corner in the base frame
        o = vertex - vx * h - vy * left
        pose = Pose2(float(o[0]), float(o[1]), yaw)
        tr = truth_at(world, head, pose)
        if tr.case != "double":
            continue
        ok = True
        for stripe in head.laser_names:
            ys = sorted(c.y_mm for sm in tr.seams for c in sm.crossings if c.stripe == stripe)
            if any(abs(y) > 62 for y in ys) or any(b - a < 3.0 for a, b in itertools.pairwise(ys)):
                ok = False
        if ok:
            out.append(pose)
    return out


def plain_poses(rng, n):
    return [
        Pose2(float(rng.uniform(-300, 1300)), float(rng.uniform(-60, 60)), float(rng.uniform(-math.pi, math.pi)))
        for _ in range(n)
    ]


def match(measured, truth_seam):
    """The measured seam with a crossing on the same stripe within 1.5 mm of the truth's."""
    best, dist = None, 1.5
    for s in measured.seams:
        for c in s.crossings:
            for t in truth_seam.crossings:
                if c.stripe == t.stripe and abs(c.y_mm - t.y_mm) < dist:
                    best, dist = s, abs(c.y_mm - t.y_mm)
    return best


def crossing_pairs(measured, truth):
    """(true crossing, measured crossing) for each true crossing of ``truth``'s seams
    whose seam :func:`match` finds and whose stripe it crosses: the measured
    crossing of that stripe nearest the true one along the stripe."""
    for ts in truth.seams:
        ms = match(measured, ts)
        if ms is None:
            continue
        for tc in ts.crossings:
            cs = [c for c in ms.crossings if c.stripe == tc.stripe]
            if cs:
                yield tc, min(cs, key=lambda c: abs(c.y_mm - tc.y_mm))


def p95(a):
    a = np.abs(np.asarray(a, float))
    return None if len(a) == 0 else round(float(np.percentile(a, 95)), 4)


def stats(a, nd=4):
    a = np.asarray(a, float)
    if len(a) == 0:
        return {"n": 0}
    return {
        "n": int(len(a)),
        "mean": round(float(a.mean()), nd),
        "std": round(float(a.std()), nd),
        "p95_abs": round(float(np.percentile(np.abs(a), 95)), nd),
        "max_abs": round(float(np.abs(a).max()), nd),
    }


def true_stripe_rows(world, renderer, pose, laser_name, columns):
    """Rows where the true sheet meets the true surface (skin plus each panel's flush
    half-step), at the given columns, and a mask of columns clear of gaps and rivets."""
    th = renderer.true_head
    las = th.laser(laser_name)
    T_wb = world.skin.base_frame(pose)
    T_bw = T_wb.inverse()
    pw = stripe_trace(world, T_wb, las, step_mm=0.1)
    pb = T_bw.apply(pw)
    clear = np.ones(len(pb), bool)
    if world.seams:
        for _ in range(3):
            pwx = T_wb.apply(pb)
            fld = world.seam_field(pwx[:, 0].astype(np.float32), pwx[:, 1].astype(np.float32))
            h = np.zeros(len(pb))
            for k, seam in enumerate(world.seams):
                sel = fld.seam == k
                f = seam.flush(fld.s[sel])
                h[sel] = np.where(fld.distance[sel] < 0, 0.5 * f, -0.5 * f)
            base_z = T_bw.apply(np.column_stack([pw[:, :2], world.skin.height(pw[:, 0], pw[:, 1])]))[:, 2]
            n = las.normal
            z = base_z + h
            pb = np.column_stack([(las.offset - n[1] * pb[:, 1] - n[2] * z) / n[0], pb[:, 1], z])
        clear &= np.abs(fld.distance) > 0.5 * max(s.gap.max for s in world.seams) + 1.5
    if len(world.rivet_centres):
        pwx = T_wb.apply(pb)[:, :2]
        d = np.min(np.linalg.norm(pwx[:, None, :] - world.rivet_centres[None, :, :], axis=-1), axis=1)
        clear &= d > world.rivet_radius.max() + 0.5
    uv = th.project_base(pb)
    order = np.argsort(uv[:, 0])
    v = np.interp(columns, uv[order, 0], uv[order, 1])
    ok = np.interp(columns, uv[order, 0], clear[order].astype(float)) > 0.999
    ok &= (columns > uv[:, 0].min() + 3) & (columns < uv[:, 0].max() - 3)
    return v, ok


# --- corners -----------------------------------------------------------------
# A measured line is taken for a true leg when its direction is within this of
# the leg's (deg) and its point lies this close to the leg's segment (mm): far
# above the vision's errors (tenths of a degree and of a mm), far below the
# 40°+ and the tens of mm that separate two legs of the test piece.
MATCH_DEG = 3.0
MATCH_MM = 1.5


# stripe b's distance before the corner (mm; negative: past it)
DIST_BINS = (
    ("b 20..10 mm before", 10.0, 20.01),
    ("10..0 before", 0.0, 10.0),
    ("0..8 past", -8.0, 0.0),
    ("8..15 past", -15.01, -8.0),
)


def corner_kind(turn: float) -> str:
    a = abs(math.degrees(turn))
    return {80: "100deg", 90: "90deg", 130: "50deg"}.get(int(round(a / 10.0) * 10), f"{180 - a:.0f}deg")


def corner_poses(world, rng, per_corner):
    """Poses on the leg into each corner, stripe b from 20 mm before the corner to
    15 mm past it (the robot tracking: within 2 mm and 2° of the leg)."""
    seam = world.seams[0]
    out = []
    for k, (s_c, vertex, _turn) in enumerate(seam.corners):
        t_in = seam.tangent_at(s_c - 5.0)
        for _ in range(per_corner):
            d = rng.uniform(-15.0, 20.0)
            out.append((k, d, pose_from_seam_point(vertex - d * t_in, t_in, rng.uniform(-2, 2), rng.uniform(-2, 2))))
    return out


def legs_around(seam, k):
    """(incoming, outgoing) legs of corner k as world segments (a, b) in travel order."""
    corners = seam.corners
    n = len(corners)
    v_prev = corners[(k - 1) % n][1]
    v = corners[k][1]
    v_next = corners[(k + 1) % n][1]
    return (np.asarray(v_prev), np.asarray(v)), (np.asarray(v), np.asarray(v_next))


def line_theta(d):
    d = np.asarray(d, float)
    if d[0] < 0 or (d[0] == 0 and d[1] < 0):
        d = -d
    return math.atan2(d[0], d[1])


def line_angle_error_deg(theta_m, theta_t):
    """Difference of two undirected line angles (deg), in (-90, 90]."""
    e = math.degrees(theta_m - theta_t)
    return (e + 90.0) % 180.0 - 90.0


def segment_distance(p, a, b):
    ab = b - a
    t = min(max(float((p - a) @ ab) / float(ab @ ab), 0.0), 1.0)
    return float(np.linalg.norm(p - (a + t * ab)))


def matches_leg(line, seg_b):
    """Whether a measured SeamLine is the leg seg_b (base frame segment)."""
    if line.theta is None:
        return False, None
    a, b = seg_b
    th = line_theta(b - a)
    err = line_angle_error_deg(line.theta, th)
    p = np.array(line.point)
    # a line with crossings: its crossing nearest the leg; else its point
    cands = [p] + [np.array([c.x_mm, c.y_mm]) for c in line.crossings]
    dist = min(segment_distance(q, a, b) for q in cands)
    return abs(err) <= MATCH_DEG and dist <= MATCH_MM, err


def corner_section(head, seed, per_corner):
    world = load_world("paper-sawtooth")
    edge = declared_edge_break(world)
    seam = world.seams[0]
    rng = np.random.default_rng(seed + 7)
    by_kind: dict[str, dict] = {}
    false_lines = 0
    n_frames = 0
    for i, (k, d, pose) in enumerate(corner_poses(world, rng, per_corner)):
        kind = corner_kind(seam.corners[k][2])
        r = Renderer(world, head, "realistic", seed=seed * 7919 + i)
        img = r.render(pose)
        m = measure(img, head, edge_break=edge)
        n_frames += 1
        inv = pose.inverse()
        (a_in, b_in), (a_out, b_out) = legs_around(seam, k)
        seg_in = (inv.apply(a_in), inv.apply(b_in))
        seg_out = (inv.apply(a_out), inv.apply(b_out))
        st = by_kind.setdefault(
            kind,
            {
                "frames": 0,
                "next_reported": 0,
                "next_by_stripes": 0,
                "next_ambient_only": 0,
                "theta_err": [],
                "corner_found": 0,
                "corner_err_mm": [],
                "turn_err_deg": [],
                "case": {},
                "bins": {},
            },
        )
        st["frames"] += 1
        b = next(lab for lab, lo, hi in DIST_BINS if lo <= d < hi)
        bin_st = st["bins"].setdefault(b, [0, 0])
        bin_st[0] += 1
        st["case"][m.case] = st["case"].get(m.case, 0) + 1
        next_line = None
        for line in m.seams:
            ok_out, err_out = matches_leg(line, seg_out)
            ok_in, _ = matches_leg(line, seg_in)
            if ok_out and next_line is None:
                next_line = line
                st["theta_err"].append(err_out)
            if not (ok_out or ok_in):
                false_lines += 1
        if next_line is not None:
            st["next_reported"] += 1
            bin_st[1] += 1
            st["next_by_stripes" if next_line.crossings else "next_ambient_only"] += 1
        vertex_b = inv.apply(np.asarray(seam.corners[k][1]))
        if m.corners:
            c = min(m.corners, key=lambda c: np.linalg.norm(np.array(c.point) - vertex_b))
            err = float(np.linalg.norm(np.array(c.point) - vertex_b))
            if err <= 5.0:
                st["corner_found"] += 1
                st["corner_err_mm"].append(err)
                st["turn_err_deg"].append(math.degrees(c.turn - seam.corners[k][2]))
    out = {}
    for kind, st in sorted(by_kind.items()):
        f = st["frames"]
        out[kind] = {
            "frames": f,
            "cases": st["case"],
            "next_leg_reported": round(st["next_reported"] / f, 3),
            "next_leg_reported_by_distance": {
                lab: round(st["bins"][lab][1] / st["bins"][lab][0], 3) for lab, _, _ in DIST_BINS if lab in st["bins"]
            },
            "next_leg_by_stripes": round(st["next_by_stripes"] / f, 3),
            "next_leg_ambient_only": round(st["next_ambient_only"] / f, 3),
            "next_leg_theta_deg": stats(st["theta_err"], 3),
            "corner_located": round(st["corner_found"] / f, 3),
            "corner_point_mm": stats(st["corner_err_mm"], 3),
            "corner_turn_deg": stats(st["turn_err_deg"], 3),
        }
    return {
        "frames": n_frames,
        "window": "stripe b from 20 mm before to 15 mm past the corner, within 2 mm and 2 deg of the incoming leg",
        "lines_matching_no_leg": false_lines,
        "by_corner": out,
    }


def ideal_centres(head, rng, per_world):
    geo = vision_geometry(head)
    errs = []
    for wname in ("plain", "straight", "curved-skin"):
        world = load_world(wname)
        poses = plain_poses(rng, per_world) if wname == "plain" else single_poses(world, rng, per_world)
        for i, pose in enumerate(poses):
            r = Renderer(world, head, "ideal", seed=i)
            img = r.render(pose)
            for band in geo.bands:
                sp = extract_stripe(
                    img, band, max_value=head.camera.max_value, min_peak=0.04 * head.camera.max_value, read_noise=1.0
                )
                v, ok = true_stripe_rows(world, r, pose, band.name, sp.u)
                ok &= sp.valid
                errs.append(sp.v[ok] - v[ok])
    e = np.concatenate(errs)
    return {
        "n_points": int(len(e)),
        "median_abs_px": round(float(np.median(np.abs(e))), 4),
        "p95_abs_px": round(float(np.percentile(np.abs(e), 95)), 4),
        "max_abs_px": round(float(np.abs(e).max()), 4),
    }


def make_jobs(head, rng, n):
    """(world, kind, pose) of the accuracy frames: single-seam poses on four
    worlds, double-case poses at the acute corners, seamless frames of ``plain``."""
    jobs = []
    for wname in ("straight", "curve", "curved-skin", "paper-sawtooth"):
        jobs += [(wname, "single", p) for p in single_poses(load_world(wname), rng, n)]
    saw = load_world("paper-sawtooth")
    jobs += [("paper-sawtooth", "double", p) for p in double_poses(saw, head, rng, max(n // 2, 10))]
    jobs += [("plain", "seamless", p) for p in plain_poses(rng, n)]
    return jobs


# Ambient light below this (DN on the paint, 10-bit) is "the stripes alone" (a
# shrouded head or a band-pass filter): the bound for gap is looser there.
STRIPES_ALONE_DN = 5.0


def accuracy(head, jobs, noise_of, seed: int) -> dict:
    """Single-frame figures of ``measure`` on ``jobs``; frame k rendered with the
    profile ``noise_of(k)`` (a NoiseProfile: a family's draw per frame, each frame
    its own run) and seed ``seed * 1000 + k``."""
    worlds = {name: load_world(name) for name in {j[0] for j in jobs}}
    edges = {name: declared_edge_break(w) for name, w in worlds.items()}
    case_ok, confusion = 0, {}
    theta, off = [], []
    # theta by light as well: on the stripes alone it rests on two break centres 5 mm
    # apart (the same edges whose scatter gives the gap's), with ambient light on the
    # seam's dark line traced over the image
    theta_by_light: dict[str, list[float]] = {"ambient": [], "stripes_alone": []}
    theta_stripes_u: list[tuple[float, float]] = []  # (|error|, stated u) of theta from the stripes
    gap = {"ambient": [], "stripes_alone": []}
    flush = {"ambient": [], "stripes_alone": []}
    false_seams, unreadable, reasons, missed = 0, 0, {}, 0
    times = {"single": [], "double": [], "seamless": []}
    for k, (wname, kind, pose) in enumerate(jobs):
        world = worlds[wname]
        prof = noise_of(k)
        r = Renderer(world, head, prof, seed=seed * 1000 + k)
        img = r.render(pose)
        tr = truth_at(world, r.true_head, pose)
        m = measure(img, head, edge_break=edges[wname])
        times[kind].append(m.timing.total * 1000.0)
        amb_dn = r.noise.ambient * world.skin.albedo * r.noise.paint * head.camera.max_value
        light = "stripes_alone" if amb_dn <= STRIPES_ALONE_DN else "ambient"
        if m.case == tr.case:
            case_ok += 1
        else:
            key = f"{tr.case}->{m.case}"
            confusion[key] = confusion.get(key, 0) + 1
            if m.case == "none" and m.reason:
                reasons[m.reason.split(":")[0][:60]] = reasons.get(m.reason.split(":")[0][:60], 0) + 1
        if kind == "seamless" and (m.case != "none" or m.seams):
            false_seams += 1
        if m.case == "none" and tr.case != "none":
            unreadable += 1
        b_true = r.true_head.image_centre_x_mm
        for ts in tr.seams:
            ms = match(m, ts)
            if ms is None:
                missed += 1
                continue
            both = len({c.stripe for c in ts.crossings}) == len(head.lasers) and tr.case == "single"
            if both and ms.theta is not None and len(tr.seams) == 1:
                theta.append(math.degrees(ms.theta - ts.theta))
                theta_by_light[light].append(theta[-1])
                if ms.theta_source == "stripes" and math.isfinite(ms.theta_u):
                    theta_stripes_u.append((abs(theta[-1]), math.degrees(ms.theta_u)))
                off.append(ms.offset_at(b_true) - ts.offset_mm)
            for tc in ts.crossings:
                cs = [c for c in ms.crossings if c.stripe == tc.stripe]
                if not cs:
                    continue
                c = min(cs, key=lambda c: abs(c.y_mm - tc.y_mm))
                if c.flush_mm is not None:
                    flush[light].append(c.flush_mm - tc.flush_mm)
                if c.gap_mm is not None:
                    gap[light].append(c.gap_mm - tc.gap_mm)
    n = len(jobs)
    return {
        "frames": n,
        "case_accuracy": round(case_ok / n, 4),
        "case_errors": confusion,
        "frames_unread_with_reason": unreadable,
        "unread_reasons": reasons,
        "legs_not_matched": missed,
        "theta_deg": stats(theta),
        "theta_deg_by_light": {k: stats(v) for k, v in theta_by_light.items()},
        # where theta comes from the two stripes' break centres: what their edges'
        # scatter says it is (the line's theta_u) against what it is
        "theta_from_stripes": {
            "n": len(theta_stripes_u),
            "median_u_deg": round(float(np.median([u for _, u in theta_stripes_u])), 4) if theta_stripes_u else None,
            "within_2u": (
                round(float(np.mean([e <= 2.0 * u for e, u in theta_stripes_u])), 4) if theta_stripes_u else None
            ),
        },
        "offset_mm": stats(off),
        "gap_mm": {k: stats(v) for k, v in gap.items()},
        "flush_mm": {k: stats(v) for k, v in flush.items()},
        "false_seams_on_seamless": false_seams,
        "vision_ms_one_call_shared_machine": {
            k: {"median": round(float(np.median(v)), 2), "p95": round(float(np.percentile(v, 95)), 2)}
            for k, v in times.items()
            if v
        },
    }


SWEEPS = {  # one factor at a time on `realistic` (issue 13's ranges and beyond)
    "speckle": [0.1, 0.25, 0.45, 0.7, 1.0],
    "ambient_dn": [0.0, 5.0, 30.0, 100.0, 300.0],
    "floor_reflectance": [0.0, 0.1, 0.2, 0.3],
    "stripe_width_mm": [0.2, 0.35, 0.5, 0.7],
}


def family_section(
    head, seed: int, per_world: int, sweep_per_world: int, *, randomized: bool = True, sweeps: bool = True
) -> dict:
    """Single-frame figures on `randomized` (every frame its own run: its own
    scene, head and noise) and one-factor sweeps on `realistic`."""
    from seamtrack.sim.noise import realize

    out = {}
    if randomized:
        jobs = make_jobs(head, np.random.default_rng(seed + 11), per_world)
        out["randomized"] = accuracy(head, jobs, lambda k: realize("randomized", seed * 1000 + k), seed)
        out["targets_issue13"] = _targets(out["randomized"])
    if sweeps:
        out["sweeps_on_realistic"] = _sweeps(head, seed, sweep_per_world)
    return out


def _sweeps(head, seed: int, sweep_per_world: int) -> dict:
    from dataclasses import replace

    from seamtrack.sim.noise import realize

    sweep_jobs = make_jobs(head, np.random.default_rng(seed + 13), sweep_per_world)
    base = realize("realistic", 0)
    sweeps = {}
    for factor, values in SWEEPS.items():
        rows = []
        for v in values:
            if factor == "ambient_dn":
                prof = replace(base, ambient=v / (0.55 * head.camera.max_value))
            else:
                prof = replace(base, **{factor: v})
            a = accuracy(head, sweep_jobs, lambda k, p=prof: p, seed + 17)
            rows.append(
                {
                    "value": v,
                    "case_accuracy": a["case_accuracy"],
                    "theta_p95_deg": a["theta_deg"].get("p95_abs"),
                    "offset_p95_mm": a["offset_mm"].get("p95_abs"),
                    "gap_p95_mm": {k: g.get("p95_abs") for k, g in a["gap_mm"].items()},
                    "flush_p95_mm": {k: g.get("p95_abs") for k, g in a["flush_mm"].items()},
                    "false_seams_on_seamless": a["false_seams_on_seamless"],
                }
            )
        sweeps[factor] = rows
    return sweeps


def _targets(r: dict) -> dict:
    amb, alone = r["gap_mm"]["ambient"], r["gap_mm"]["stripes_alone"]
    famb, falone = r["flush_mm"]["ambient"], r["flush_mm"]["stripes_alone"]
    big = math.inf
    return {
        "frames>=500": r["frames"] >= 500,
        "case>=0.99": r["case_accuracy"] >= 0.99,
        "theta_p95<=0.1deg": r["theta_deg"].get("p95_abs", big) <= 0.1,
        "offset_p95<=0.2mm": r["offset_mm"].get("p95_abs", big) <= 0.2,
        "gap_p95_ambient<=0.08mm": amb.get("p95_abs", big) <= 0.08,
        "flush_p95_ambient<=0.05mm": famb.get("p95_abs", big) <= 0.05,
        "gap_p95_stripes_alone<=0.15mm": alone.get("p95_abs", big) <= 0.15,
        "flush_p95_stripes_alone<=0.05mm": falone.get("p95_abs", big) <= 0.05,
        "false_seams_on_seamless==0": r["false_seams_on_seamless"] == 0,
    }


SPEED_KINDS = ("single", "double", "seamless")


def speed_frames(head, seed: int, per_world: int, noise: str) -> list[tuple[str, np.ndarray, EdgeBreak]]:
    """(kind, image, declared edge break) of the speed frames on profile ``noise``:
    ``per_world`` single-seam poses on each of the four worlds with seams, twice as
    many double-case poses at the acute corners and ``per_world`` seamless ones, each
    frame its own seed (on ``randomized`` its own draw of scene and head)."""
    from seamtrack.sim.noise import realize

    rng = np.random.default_rng(seed + 19)
    jobs = []
    for wname in ("straight", "curve", "curved-skin", "paper-sawtooth"):
        jobs += [(wname, "single", p) for p in single_poses(load_world(wname), rng, per_world)]
    jobs += [
        ("paper-sawtooth", "double", p) for p in double_poses(load_world("paper-sawtooth"), head, rng, 2 * per_world)
    ]
    jobs += [("plain", "seamless", p) for p in plain_poses(rng, per_world)]
    worlds = {name: load_world(name) for name in {j[0] for j in jobs}}
    out = []
    for k, (wname, kind, pose) in enumerate(jobs):
        prof = realize(noise, seed * 1000 + k)
        img = Renderer(worlds[wname], head, prof, seed=seed * 1000 + k).render(pose)
        out.append((kind, img, declared_edge_break(worlds[wname])))
    return out


def time_frames(frames, head, repeat: int) -> dict[str, np.ndarray]:
    """Each frame's ``measure`` time (ms), the least over ``repeat`` calls (what the
    code costs, the machine's other load taken out as far as it can be): the
    thread's CPU time (``cpu``) and wall time (``wall``); and the CPU time of the
    first pass over the frames (``cpu_first``: with the caches a run fills as it
    goes still cold, as on the robot's first frames)."""
    cpu = np.full(len(frames), np.inf)
    wall = np.full(len(frames), np.inf)
    first = np.zeros(len(frames))
    for r in range(repeat):
        for k, (_kind, img, edge) in enumerate(frames):
            c0, t0 = time.thread_time(), time.perf_counter()
            measure(img, head, edge_break=edge)
            c1, t1 = time.thread_time(), time.perf_counter()
            cpu[k] = min(cpu[k], (c1 - c0) * 1e3)
            wall[k] = min(wall[k], (t1 - t0) * 1e3)
            if r == 0:
                first[k] = (c1 - c0) * 1e3
    return {"cpu": cpu, "wall": wall, "cpu_first": first}


def _quantiles(v: np.ndarray) -> dict:
    return {
        "p50": round(float(np.percentile(v, 50)), 3),
        "p95": round(float(np.percentile(v, 95)), 3),
        "max": round(float(v.max()), 3),
    }


def speed_section(head, seed: int, per_world: int, repeat: int, *, profile: bool = False) -> dict:
    """Vision time per frame on one core (the process pinned to one CPU, OpenCV to
    one thread) on ``realistic`` and ``randomized`` frames, by kind: p50, p95 and
    max over the frames of each frame's least time over ``repeat`` calls, CPU and
    wall; the load average before and after (the machine is shared: the CPU time
    holds far less of the others' load than the wall time). With ``profile``, the
    functions that take the most CPU time over one more pass (cProfile)."""
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    cv2.setNumThreads(1)
    out: dict = {"repeat": repeat, "cpu": sorted(os.sched_getaffinity(0)), "load_before": os.getloadavg()}
    frames = {noise: speed_frames(head, seed, per_world, noise) for noise in ("realistic", "randomized")}
    out["profiles"] = {}
    for noise, fr in frames.items():
        t = time_frames(fr, head, repeat)
        kinds = np.array([f[0] for f in fr])
        out["profiles"][noise] = {
            kind: {"frames": int(np.count_nonzero(kinds == kind))}
            | {f"{clock}_ms": _quantiles(t[clock][kinds == kind]) for clock in ("cpu", "wall", "cpu_first")}
            for kind in SPEED_KINDS
            if np.any(kinds == kind)
        }
    out["load_after"] = os.getloadavg()
    if profile:
        every = [f for fr in frames.values() for f in fr]
        out["profile_cpu_ms_per_frame"] = cpu_profile(time_frames, every, head, 1, frames_run=len(every), top=45)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--per-world", type=int, default=60, help="poses per world and kind (default 60)")
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--repeat", type=int, default=3, help="timed calls per speed frame (the least is kept)")
    ap.add_argument("--per-corner", type=int, default=16, help="poses per corner of paper-sawtooth (default 16)")
    ap.add_argument("--corners-only", action="store_true", help="only the corner section")
    ap.add_argument(
        "--family-only", action="store_true", help="only the issue 13 section: randomized figures and one-factor sweeps"
    )
    ap.add_argument(
        "--family-per-world",
        type=int,
        default=100,
        help="randomized frames per world and kind (default 100: 500+ frames)",
    )
    ap.add_argument("--sweep-per-world", type=int, default=8, help="frames per world and kind in each sweep step")
    ap.add_argument(
        "--family-part",
        choices=["all", "randomized", "sweeps"],
        default="all",
        help="with --family-only: both parts, or one (to run them in two processes)",
    )
    ap.add_argument(
        "--speed-only",
        action="store_true",
        help="only the time per frame (realistic and randomized, single, double, seamless; CPU and wall)",
    )
    ap.add_argument("--speed-per-world", type=int, default=12, help="with --speed-only: poses per world and kind")
    ap.add_argument("--profile", action="store_true", help="with --speed-only: where the CPU time goes (cProfile)")
    args = ap.parse_args(argv)
    if args.speed_only:
        head = reference_head()
        speed = speed_section(head, args.seed, args.speed_per_world, args.repeat, profile=args.profile)
        json.dump({"benchmark": "vision-speed", "head": head.name, "speed_one_core": speed}, sys.stdout, indent=1)
        print()
        return 0
    if args.family_only:
        cv2.setNumThreads(1)
        head = reference_head()
        json.dump(
            {
                "benchmark": "vision-family",
                "head": head.name,
                "family": family_section(
                    head,
                    args.seed,
                    args.family_per_world,
                    args.sweep_per_world,
                    randomized=args.family_part != "sweeps",
                    sweeps=args.family_part != "randomized",
                ),
            },
            sys.stdout,
            indent=1,
        )
        print()
        return 0
    if args.corners_only:
        cv2.setNumThreads(1)
        json.dump(
            {
                "benchmark": "vision-corners",
                "head": reference_head().name,
                "noise": "realistic",
                "corners": corner_section(reference_head(), args.seed, args.per_corner),
            },
            sys.stdout,
            indent=1,
        )
        print()
        return 0
    cv2.setNumThreads(1)
    head = reference_head()
    rng = np.random.default_rng(args.seed)
    n = args.per_world

    jobs = []  # (world name, kind, pose)
    for wname in ("straight", "curve", "curved-skin", "paper-sawtooth"):
        w = load_world(wname)
        jobs += [(wname, "single", p) for p in single_poses(w, rng, n)]
    saw = load_world("paper-sawtooth")
    jobs += [("paper-sawtooth", "double", p) for p in double_poses(saw, head, rng, max(n // 2, 10))]
    jobs += [("plain", "seamless", p) for p in plain_poses(rng, n)]

    worlds = {name: load_world(name) for name in {j[0] for j in jobs}}
    edges = {name: declared_edge_break(w) for name, w in worlds.items()}
    case_ok = 0
    case_confusion: dict[str, int] = {}
    theta_err, off_err, off_err_nominal, theta_src = [], [], [], {}
    gap_err, flush_err, y_err = [], [], []
    gap_by_world: dict[str, list] = {}  # "world/kind" -> gap errors: where the error comes from
    double_theta_err, double_order_ok, double_n = [], 0, 0
    false_seams = 0
    extra_ambient_lines = 0
    missed_legs = 0
    for k, (wname, kind, pose) in enumerate(jobs):
        world = worlds[wname]
        r = Renderer(world, head, "realistic", seed=args.seed * 1000 + k)
        img = r.render(pose)
        tr = truth_at(world, r.true_head, pose)
        m = measure(img, head, edge_break=edges[wname])
        if m.case == tr.case:
            case_ok += 1
        else:
            key = f"{tr.case}->{m.case}"
            case_confusion[key] = case_confusion.get(key, 0) + 1
        if kind == "seamless" and (m.case != "none" or m.seams):
            false_seams += 1
        if kind == "single":
            # one leg in view, crossed by the stripes: any line besides it is false
            extra_ambient_lines += len(m.ambient_only_seams)
        b_true = r.true_head.image_centre_x_mm
        for i_t, ts in enumerate(tr.seams):
            ms = match(m, ts)
            if ms is None:
                missed_legs += 1
                continue
            stripes_t = {c.stripe for c in ts.crossings}
            both = len(stripes_t) == len(head.lasers) and tr.case == "single" and len(tr.seams) == 1
            if both and ms.theta is not None:
                theta_err.append(math.degrees(ms.theta - ts.theta))
                theta_src[ms.theta_source] = theta_src.get(ms.theta_source, 0) + 1
                off_err.append(ms.offset_at(b_true) - ts.offset_mm)
                off_err_nominal.append(ms.offset_mm - ts.offset_mm)
            if tr.case == "double" and i_t == 0:
                double_n += 1
                if ms.theta is not None:
                    double_theta_err.append(math.degrees(ms.theta - ts.theta))
                if m.seams and m.seams[0] is ms:
                    double_order_ok += 1
            for tc in ts.crossings:
                cs = [c for c in ms.crossings if c.stripe == tc.stripe]
                if not cs:
                    continue
                c = min(cs, key=lambda c: abs(c.y_mm - tc.y_mm))
                y_err.append(c.y_mm - tc.y_mm)
                flush_err.append(c.flush_mm - tc.flush_mm)
                if c.gap_mm is not None:
                    gap_err.append(c.gap_mm - tc.gap_mm)
                    gap_by_world.setdefault(f"{wname}/{kind}", []).append(c.gap_mm - tc.gap_mm)

    timing = speed_section(head, args.seed, max(n // 6, 4), args.repeat)

    # diagnostic: the same kind of single-seam frames with no calibration residuals
    # (true head = calibrated head), to separate the vision's own offset error from
    # what the calibration leaves
    diag_off, diag_theta = [], []
    for k, (wname, _kind, pose) in enumerate(j for j in jobs if j[1] == "single"):
        if k % 4:
            continue
        world = worlds[wname]
        r = Renderer(world, head, "realistic", seed=args.seed * 1000 + k, true_head=head)
        tr = truth_at(world, head, pose)
        m = measure(r.render(pose), head, edge_break=edges[wname])
        if tr.case == "single" and len(tr.seams) == 1 and (ms := match(m, tr.seams[0])) and ms.theta is not None:
            diag_off.append(ms.offset_mm - tr.seams[0].offset_mm)
            diag_theta.append(math.degrees(ms.theta - tr.seams[0].theta))

    n_img = len(jobs)
    ideal = ideal_centres(head, np.random.default_rng(args.seed + 1), max(n // 6, 4))
    corners = corner_section(head, args.seed, args.per_corner)
    out = {
        "benchmark": "vision",
        "head": head.name,
        "noise": "realistic",
        "images": n_img,
        "images_by_kind": {k: sum(1 for j in jobs if j[1] == k) for k in ("single", "double", "seamless")},
        "case_accuracy": round(case_ok / n_img, 4),
        "case_errors": case_confusion,
        "legs_not_found": missed_legs,
        "single_both_stripes": {
            "theta_deg": stats(theta_err),
            "theta_source": theta_src,
            "offset_mm_at_true_b": stats(off_err),
            "offset_mm_nominal_b": stats(off_err_nominal),
        },
        "diagnostic_no_calibration_error": {"offset_mm": stats(diag_off), "theta_deg": stats(diag_theta)},
        "double_first_seam": {"n": double_n, "order_correct": double_order_ok, "theta_deg": stats(double_theta_err)},
        "edge_break_declared": {
            name: f"{e.kind} {e.size_mm:g} mm" for name, e in sorted(edges.items()) if name != "plain"
        },
        "crossings": {
            "y_mm": stats(y_err),
            "gap_mm": stats(gap_err),
            "flush_mm": stats(flush_err),
            "gap_mm_by_world": {k: stats(v) for k, v in sorted(gap_by_world.items())},
        },
        "false_seams_on_seamless": false_seams,
        "ambient_only_lines_on_single_frames": extra_ambient_lines,
        "corners": corners,
        "ideal_stripe_centre_error": ideal,
        "speed_one_core": timing,
        "targets": {
            "case_accuracy>=0.99": case_ok / n_img >= 0.99,
            "theta_p95<=0.5deg": (p95(theta_err) or math.inf) <= 0.5,
            "offset_p95<=0.2mm": (p95(off_err) or math.inf) <= 0.2,
            "gap_p95<=0.05mm": (p95(gap_err) or math.inf) <= 0.05,
            "flush_p95<=0.03mm": (p95(flush_err) or math.inf) <= 0.03,
            "false_seams==0": false_seams == 0 and extra_ambient_lines == 0 and corners["lines_matching_no_leg"] == 0,
            "ideal_centre_p95<=0.05px": ideal["p95_abs_px"] <= 0.05,
            "vision_cpu_p95<=5ms": all(
                k["cpu_ms"]["p95"] <= 5.0 for prof in timing["profiles"].values() for k in prof.values()
            ),
        },
    }
    json.dump(out, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
