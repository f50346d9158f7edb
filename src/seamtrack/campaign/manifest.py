"""``DIR/manifest.jsonl``: one JSON line per finished run, appended as it finishes.

Each line is written with one ``write`` on a file opened for appending and
flushed to the disk before the next run's result is taken, so a campaign
killed at any moment leaves whole lines, and at most one torn line at the
end (a kill inside the write), which :func:`read_manifest` ignores and the
next append cuts away.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

__all__ = ["Manifest", "read_manifest"]


def read_manifest(path: Path) -> list[dict]:
    """The complete lines of a manifest, in order (none if there is no file)."""
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        return []
    lines = data.split(b"\n")
    out = []
    for raw in lines[:-1]:  # the part after the last newline is torn or empty
        if raw.strip():
            out.append(json.loads(raw))
    return out


def _finite(obj):
    """JSON has no NaN or infinity: they are written as null."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


class Manifest:
    """Appends run lines to a manifest file, whole or not at all."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._cut_torn_tail()
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)

    def _cut_torn_tail(self) -> None:
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            with self.path.open("r+b") as fh:
                fh.truncate(data.rfind(b"\n") + 1)

    def append(self, line: dict) -> None:
        data = (json.dumps(_finite(line), separators=(",", ":"), allow_nan=False) + "\n").encode("utf-8")
        n = os.write(self._fd, data)
        if n != len(data):  # a full disk: cut what was written, say so
            os.ftruncate(self._fd, os.lseek(self._fd, 0, os.SEEK_END) - n)
            raise OSError(f"{self.path}: short write ({n} of {len(data)} bytes)")
        os.fsync(self._fd)

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
