"""Numbers out of range on the command line are one-line errors (exit 2) before anything is written
(issue 11, item 9): no run folder, no database row, no traceback."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

SRC = str(Path(__file__).parents[2] / "src")
BIG = str(2**64)  # beyond SQLite's signed 64-bit integers
ID20 = "9" * 20  # a 20-digit run id


def _seamtrack(args, cwd):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([SRC, os.environ.get("PYTHONPATH", "")])}
    return subprocess.run(
        [sys.executable, "-m", "seamtrack", *args], capture_output=True, text=True, env=env, cwd=cwd, timeout=300
    )


def _tree(root: Path) -> dict:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.parametrize(
    "args",
    [
        ["run", "--world", "straight", "--seed", "-1"],
        ["run", "--world", "straight", "--seed", BIG],
        ["run", "--world", "straight", "--live", "--live-port", "99999"],
        ["run", "--world", "straight", "--log-every", "0"],
        ["render", "--world", "straight", "--out", "f.png", "--seed", "-1"],
        ["render", "--world", "straight", "--out", "f.png", "--seed", BIG],
        ["mcu", "--seed", "-1", "--duration", "0.1"],
        ["report", ID20, "--db", "runs.db"],
        ["export", ID20, "--db", "runs.db", "--csv", "x.csv"],
        ["report", "0", "--db", "runs.db"],
        ["replay", "run.mcap", "--limit", "0"],
    ],
    ids=lambda a: " ".join(a)[:60],
)
def test_an_out_of_range_number_is_one_line_and_writes_nothing(tmp_path, args):
    from seamtrack.records.store import Store

    with Store(tmp_path / "runs.db", create=True):  # a database for report/export to find
        pass
    (tmp_path / "run.mcap").write_bytes(b"\x89MCAP0\r\n")
    before = _tree(tmp_path)
    p = _seamtrack(args, tmp_path)
    assert p.returncode == 2, (p.stdout, p.stderr[-1500:])
    assert "Traceback" not in p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error:"), p.stderr
    assert _tree(tmp_path) == before  # no run folder, no row, no file
