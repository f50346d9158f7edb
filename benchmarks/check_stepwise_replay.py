"""The stepwise controller against an earlier version of itself, on the same pictures.

Runs the reference method (``stepwise``) once round a world in simulation and,
at every picture, also hands that picture's Measurement and odometry pose to
the controller as it was at an earlier commit (its source taken from git and
loaded beside today's). Both see exactly the same inputs, so any difference in
what they decide is the controller's own, not the vision's or the world's:
the check that the typed-messages refactor kept the reference method's
behaviour (its moves and its corner events: the double-seam adjustments, the
searches, the finish), whatever the vision has learnt since.

Prints JSON: pictures compared, the decisions that agree (moves to 1e-9 mm /
rad, the search / finished / lost flags), the corner events of each, and the
first disagreement with both decisions, if any.

    python benchmarks/check_stepwise_replay.py [--commit e2043e1] [--seed 1] [--noise realistic]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _old_module(commit: str):
    src = subprocess.run(
        ["git", "-C", str(REPO), "show", f"{commit}:src/seamtrack/control/stepwise.py"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    path = Path(tempfile.mkdtemp()) / f"stepwise_{commit}.py"
    path.write_text(src, encoding="utf-8")
    spec = importlib.util.spec_from_file_location(f"stepwise_{commit}", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def _moves(d) -> list[tuple]:
    return [
        (type(a).__name__, *(round(float(getattr(a, f)), 9) for f in ("forward_mm", "left_mm", "yaw") if hasattr(a, f)))
        for a in d.actions
    ]


def _same(a, b) -> bool:
    return _moves(a) == _moves(b) and (a.search, a.finished, a.lost) == (b.search, b.finished, b.lost)


def _event(d) -> str | None:
    """A corner event: a double-seam adjustment, a search turn, the end."""
    if d.finished or d.lost:
        return "finished" if d.finished else "lost"
    if d.search:
        return "search"
    if d.note.startswith("double") and "read as single" not in d.note:
        return "double"
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--commit", default="e2043e1", help="the earlier version (default: before the typed messages)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--noise", default="realistic")
    ap.add_argument("--world", default="paper-sawtooth")
    args = ap.parse_args()

    from seamtrack import assembly
    from seamtrack.control import stepwise

    old_mod = _old_module(args.commit)
    old = old_mod.StepwiseController(old_mod.StepwiseParams())
    rows: list[dict] = []
    first: dict | None = None
    today_decide = stepwise.StepwiseController.decide

    def decide(self, m, pose):
        nonlocal first
        d = today_decide(self, m, pose)
        e = old.decide(m, pose)
        same = _same(d, e)
        rows.append({"same": same, "today": _event(d), "earlier": _event(e)})
        if not same and first is None:
            first = {
                "picture": len(rows) - 1,
                "case": m.case,
                "today": {"moves": _moves(d), "note": d.note},
                "earlier": {"moves": _moves(e), "note": e.note},
            }
        return d

    stepwise.StepwiseController.decide = decide  # type: ignore[method-assign]
    spec = assembly.RunSpec(
        world=args.world,
        controller="stepwise",
        noise=args.noise,
        seed=args.seed,
        record=False,
        write_log=False,
        write_folder=False,
    )
    outcome = assembly.run(spec)
    summary = outcome.summary_json()
    events_today = [(i, r["today"]) for i, r in enumerate(rows) if r["today"]]
    events_earlier = [(i, r["earlier"]) for i, r in enumerate(rows) if r["earlier"]]
    print(
        json.dumps(
            {
                "check": "stepwise_replay",
                "earlier_commit": args.commit,
                "world": args.world,
                "noise": args.noise,
                "seed": args.seed,
                "pictures": len(rows),
                "decisions_agree": sum(r["same"] for r in rows),
                "corner_events_today": len(events_today),
                "corner_events_earlier": len(events_earlier),
                "corner_events_agree": events_today == events_earlier,
                "events_today": events_today,
                "first_disagreement": first,
                "run": {k: summary.get(k) for k in ("ended", "corners", "images")},
            },
            indent=2,
            default=lambda o: o if not isinstance(o, float) or math.isfinite(o) else None,
        )
    )


if __name__ == "__main__":
    main()
