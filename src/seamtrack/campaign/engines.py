"""Where a campaign's runs execute: a local process pool, or a Ray cluster.

Both take the runs' parameters and yield each run's manifest line as it
finishes (in whatever order they finish); neither schedules beyond what the
library does (``concurrent.futures`` here, Ray's own scheduler there). A run
is determined by its parameters, so both give the same lines run for run
(but for the wall times and the host).

``start_s`` is the engine's start-up (worker processes up and the package
imported in them; Ray's connection or its local instance), reported apart
from the runs' time.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import time
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any, Protocol

from seamtrack.campaign.execute import execute, init_worker

__all__ = ["Engine", "EngineError", "LocalPool", "RayEngine", "default_workers"]


class Engine(Protocol):
    """What runs a campaign's runs: a local pool or a Ray cluster."""

    def describe(self) -> dict: ...

    def map_unordered(self, runs: list[dict], base_dir: Path) -> Iterator[dict]: ...

    def close(self, *, kill: bool = False) -> None: ...


class EngineError(Exception):
    """The engine cannot start (Ray missing, the cluster unreachable); one line for the user."""


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _pool_worker_init() -> None:
    # Ctrl-C goes to the whole process group: the campaign (the parent) decides what stops,
    # and terminates the workers itself; SIGTERM ends a worker (not the parent's orderly stop,
    # which a forked worker would otherwise inherit).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    init_worker()


def _warm(_: object = None) -> int:
    import seamtrack.assembly
    import seamtrack.vision.measure  # noqa: F401

    return os.getpid()


class LocalPool:
    """A process pool on this machine, ``workers`` processes (default: one per core)."""

    name = "local"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or default_workers()
        t0 = time.perf_counter()
        # forkserver, not fork: a process that has threads (Ray's, a live server's) must not be forked
        self._pool = ProcessPoolExecutor(
            max_workers=self.workers,
            initializer=_pool_worker_init,
            mp_context=multiprocessing.get_context("forkserver"),
        )
        # every worker up and the package imported: the engine's start-up, apart from the runs
        list(self._pool.map(_warm, range(self.workers)))
        self.start_s = time.perf_counter() - t0

    def describe(self) -> dict:
        return {"engine": self.name, "workers": self.workers, "start_s": round(self.start_s, 3)}

    def map_unordered(
        self, runs: list[dict], base_dir: Path, fn: Callable[[dict, str], dict] = execute
    ) -> Iterator[dict]:
        """Each run's line (``fn(params, base_dir)``: by default a campaign's manifest line) as it finishes;
        at most ``workers`` runs in flight (plus one queued each). ``fn`` must be a module-level function."""
        todo = iter(runs)
        pending = set()

        def feed() -> None:
            for params in todo:
                pending.add(self._pool.submit(fn, params, str(base_dir)))
                if len(pending) >= 2 * self.workers:
                    break

        feed()
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                pending.discard(f)
                yield f.result()
            feed()

    def close(self, *, kill: bool = False) -> None:
        """Shut the pool down; ``kill``: terminate the runs in flight (Ctrl-C, SIGTERM)."""
        if kill:
            # concurrent.futures has no public way to stop a running task in 3.11 (3.14 adds
            # terminate_workers): terminate the worker processes it holds
            for p in list(getattr(self._pool, "_processes", {}).values()):
                p.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)


def _ray_execute(params: dict, base_dir: str, fn: Callable[[dict, str], dict] = execute) -> dict:
    init_worker()
    return fn(params, base_dir)


class RayEngine:
    """Runs on a Ray cluster: ``address`` as ``ray.init`` takes it (``auto``: the running cluster),
    ``local``: a Ray instance started here with ``workers`` CPUs; an already initialised Ray is used as is."""

    name = "ray"

    def __init__(self, address: str | None, workers: int | None = None) -> None:
        try:
            import ray
        except ImportError:
            raise EngineError(
                'Ray is not installed: pip install -e ".[cluster]" (or pip install "seamtrack[cluster]")'
            ) from None
        self._ray = ray
        t0 = time.perf_counter()
        self._owned = False
        if not ray.is_initialized():
            kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
            src = str(Path(__file__).resolve().parents[2])
            # the workers import this copy of seamtrack (an editable install or PYTHONPATH alike)
            kwargs["runtime_env"] = {
                "env_vars": {"PYTHONPATH": os.pathsep.join(p for p in (src, os.environ.get("PYTHONPATH", "")) if p)}
            }
            try:
                if address in (None, "local"):
                    ray.init(num_cpus=workers or default_workers(), **kwargs)
                else:
                    ray.init(address=address, **kwargs)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                raise EngineError(f"cannot reach the Ray cluster at {address!r}: {exc}") from None
            self._owned = True
        self._remote = ray.remote(num_cpus=1)(_ray_execute)
        self.workers = int(ray.cluster_resources().get("CPU", 0))
        # one run's start on every CPU: workers up and the package imported
        warm = ray.remote(num_cpus=1)(_warm)
        ray.get([warm.remote() for _ in range(max(1, self.workers))])
        self.start_s = time.perf_counter() - t0

    def describe(self) -> dict:
        return {"engine": self.name, "workers": self.workers, "start_s": round(self.start_s, 3)}

    def map_unordered(
        self, runs: list[dict], base_dir: Path, fn: Callable[[dict, str], dict] = execute
    ) -> Iterator[dict]:
        ray = self._ray
        refs = [self._remote.remote(p, str(base_dir), fn) for p in runs]
        self._refs = refs
        while refs:
            done, refs = ray.wait(refs, num_returns=1)
            self._refs = refs
            yield ray.get(done[0])

    def close(self, *, kill: bool = False) -> None:
        ray = self._ray
        if kill:
            for r in getattr(self, "_refs", ()):
                ray.cancel(r, force=True)
        if self._owned:
            ray.shutdown()
