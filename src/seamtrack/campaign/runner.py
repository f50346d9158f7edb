"""Running a campaign: the runs its manifest lacks, on an engine, each line appended as it finishes."""

from __future__ import annotations

import os
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from seamtrack.campaign.engines import Engine
from seamtrack.campaign.manifest import Manifest, read_manifest
from seamtrack.campaign.spec import CampaignSpec, run_key

__all__ = ["CampaignError", "CampaignRun", "plan", "run_campaign"]


class CampaignError(Exception):
    """The campaign cannot go on as asked (one line, for the user)."""


@dataclass
class CampaignRun:
    """What one invocation did: how many runs the spec has, were done before, ran now."""

    total: int
    done_before: int
    ran: int = 0
    errors: int = 0
    wall_s: float = 0.0
    engine: dict = field(default_factory=dict)
    run_wall_s: float = 0.0  # the sum of the runs' own wall times (as each worker timed it)


def plan(spec: CampaignSpec, out_dir: Path, *, resume: bool) -> tuple[list[dict], list[dict]]:
    """(every run of the spec, the runs still to do). Refuses to mix campaigns in one folder."""
    runs = spec.runs()
    lines = read_manifest(out_dir / "manifest.jsonl")
    if lines and not resume:
        raise CampaignError(
            f"{out_dir} already holds a campaign ({len(lines)} runs in manifest.jsonl): "
            "--resume to go on with it, or --out another folder"
        )
    done = {ln["key"] for ln in lines}
    return runs, [p for p in runs if run_key(p) not in done]


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


class _Terminated(KeyboardInterrupt):
    """SIGTERM, turned into the same orderly stop as Ctrl-C (``signum``: the entry point exits
    128 + it, 143, as the shell's convention for a process ended by SIGTERM has it)."""

    signum = int(signal.SIGTERM)


def run_campaign(
    spec: CampaignSpec,
    out_dir: Path,
    engine_factory: Callable[[], Engine],
    *,
    resume: bool = False,
    on_line: Callable[[dict, int, int], None] | None = None,
) -> CampaignRun:
    """Run what the manifest in ``out_dir`` lacks of ``spec`` on the engine ``engine_factory`` makes.

    ``on_line(line, finished, to_do)`` is called after each line is on the disk. Ctrl-C or SIGTERM
    stops the engine (the runs in flight are lost, nothing else) and raises KeyboardInterrupt.
    """
    out_dir = Path(out_dir)
    runs, todo = plan(spec, out_dir, resume=resume)
    out_dir.mkdir(parents=True, exist_ok=True)
    _write_atomic(out_dir / "spec.toml", spec.text)
    status = CampaignRun(total=len(runs), done_before=len(runs) - len(todo))
    if not todo:
        return status
    # started in a shuffled but fixed order: a campaign stopped early has sampled all of its space,
    # and long and short runs share the workers evenly
    order = np.random.default_rng(len(runs)).permutation(len(todo))
    todo = [todo[i] for i in order]
    t0 = time.perf_counter()

    def on_term(signum, frame):
        raise _Terminated()

    old = signal.signal(signal.SIGTERM, on_term) if _main_thread() else None
    engine: Engine | None = None
    try:
        engine = engine_factory()
        status.engine = engine.describe()
        with Manifest(out_dir / "manifest.jsonl") as manifest:
            for line in engine.map_unordered(todo, spec.base_dir):
                manifest.append(line)
                status.ran += 1
                status.errors += "error" in line
                status.run_wall_s += float(line.get("wall_s") or 0.0)
                if on_line is not None:
                    on_line(line, status.ran, len(todo))
    finally:
        if engine is not None:
            # a Ctrl-C ends the runs in flight at once (they are not in the manifest: --resume runs them)
            engine.close(kill=isinstance(sys.exc_info()[1], KeyboardInterrupt))
        if old is not None:
            signal.signal(signal.SIGTERM, old)
        status.wall_s = time.perf_counter() - t0
    return status


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()
