"""Fused readings from a run's stored raw readings: what the verdict and the report judge.

docs/readings.md decides it: the verdict and the report use the fused readings
where there are any, the raw ones where a stretch has none. The stored
readings are fused with the vision's own fusion (:func:`seamtrack.vision.fuse_readings`,
the same that writes ``fused.csv``), each leg on its own (a corner's next leg
never joins a stretch of this one), in image order, placed by odometry. A
fused reading's U: Type A (u less its systematic part, as stored) averages
down over the stretch, the systematic part (calibration, edge break) does not.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from seamtrack.uncertainty import Component, ReadingUncertainty, combine
from seamtrack.vision import RawReading, fuse_readings

__all__ = ["judged_readings"]

Row = dict[str, Any]


def _budget(r: Row, q: str) -> ReadingUncertainty | None:
    u, sys_ = r.get(f"{q}_u_mm"), r.get(f"{q}_u_sys_mm")
    if u is None or sys_ is None:
        return None
    return combine(
        [Component("single", "A", math.sqrt(max(u * u - sys_ * sys_, 0.0))), Component("systematic", "B", sys_)]
    )


def judged_readings(readings: list[Row]) -> list[Row]:
    """The readings to judge: one row per fused stretch (``kind`` ``"fused"``, its
    ``members`` the raw rows' indices into ``readings``) and the raw rows no stretch took
    (``kind`` ``"raw"``: a gap unknown, say)."""
    groups: dict[tuple[Any, Any], list[int]] = {}
    for i, r in enumerate(readings):
        groups.setdefault((r.get("seam"), r.get("leg")), []).append(i)
    out: list[Row] = []
    taken: set[int] = set()
    for (seam, leg), idx in groups.items():
        raw = [
            RawReading(
                int(readings[i]["image_idx"]),
                str(readings[i]["stripe"]),
                float(readings[i]["odom_x_mm"]),
                float(readings[i]["odom_y_mm"]),
                readings[i]["gap_mm"],
                readings[i]["flush_mm"],
                None,
                _budget(readings[i], "gap"),
                _budget(readings[i], "flush"),
            )
            for i in idx
        ]
        for f in fuse_readings(raw):
            members = [idx[j] for j in f.members]
            taken.update(members)
            rows = [readings[i] for i in members]
            first = rows[0]
            row: Row = {
                "kind": "fused",
                "members": members,
                "n": f.n,
                "seam": seam,
                "leg": leg,
                "leg_source": first.get("leg_source"),
                "image_idx": first["image_idx"],
                "stripe": "+".join(sorted({r["stripe"] for r in rows})),
                "s_mm": float(np.mean([r["s_mm"] for r in rows])),
                "gap_mm": f.gap_mm,
                "flush_mm": f.flush_mm,
                "quality": float(np.mean([float(r["quality"] or 0.0) for r in rows])),
                "gap_U95_mm": None if f.gap_U is None else f.gap_U.U_mm,
                "flush_U95_mm": None if f.flush_U is None else f.flush_U.U_mm,
            }
            for key in ("odom_x_mm", "odom_y_mm", "world_x_mm", "world_y_mm", "true_gap_mm", "true_flush_mm"):
                vals = [float(r[key]) for r in rows if r.get(key) is not None]
                row[key] = float(np.mean(vals)) if vals else None
            out.append(row)
    for i, r in enumerate(readings):
        if i not in taken:
            out.append({**r, "kind": "raw", "members": [i], "n": 1})
    out.sort(key=lambda r: (r["image_idx"], r["s_mm"]))
    return out
