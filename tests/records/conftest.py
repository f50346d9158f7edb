"""A short recorded simulated run, shared by the records tests (module scope keeps them fast)."""

from __future__ import annotations

from pathlib import Path

import pytest


def record_short_run(
    tmp: Path, *, images: int = 24, world_name: str = "paper-sawtooth", log: bool = True, controller: str = "stepwise"
):
    """Run a mission of ``images`` images through the library's run assembly, as `seamtrack run` does.

    Returns (db path, mcap path or None, run id, RunResult).
    """
    from seamtrack.assembly import RunSpec, run

    db = tmp / "runs.db"
    mcap = tmp / "run.mcap" if log else None
    out = run(
        RunSpec(
            world=world_name,
            controller=controller,
            noise="realistic",
            seed=1,
            max_images=images,
            write_folder=False,
            record=True,
            db_path=db,
            write_log=log,
            mcap_path=mcap,
        )
    )
    assert out.warning is None
    return db, mcap, out.recording.run_id, out.result


@pytest.fixture(scope="package")
def short_run(tmp_path_factory):
    return record_short_run(tmp_path_factory.mktemp("short-run"))
