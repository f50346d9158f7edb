"""Measure a run's logged images again and compare with what was logged.

A regression check for vision changes: the log keeps every camera frame
(lossless PNG) and the vision's full result for it (``/seam/raw``); replaying
runs the current vision on the same pixels with the calibration kept in the
log and reports every field that changed.

The log is read from the front (:mod:`seamtrack.records.mcap_read`), so a killed
run's log replays too: every image up to its last finished chunk, and the
result says what was cut (``complete``, ``cut``).

The vision and the sensor loader are passed in (``measure_fn``,
``load_head``): this module reads the log and compares plain data.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from seamtrack.messages.measurement import SeamHint
from seamtrack.records.mcap_log import LOG_SCHEMA

if TYPE_CHECKING:  # the reader imports mcap, an optional part: at run time only where used
    from seamtrack.records.mcap_read import Cut, LogFile

__all__ = ["replay", "read_log", "diff_json", "ReplayError", "LoggedFrames"]

#: Numbers in the logged results are rounded (to 1e-4 mm, 1e-3 degree): a
#: difference below this is no difference.
ABS_TOL = 1e-9


class ReplayError(RuntimeError):
    """The log cannot be replayed; the message says why."""


def diff_json(a: object, b: object, path: str = "") -> list[tuple[str, object, object]]:
    """Paths where two JSON values differ (numbers beyond ``ABS_TOL``)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            out += diff_json(a.get(k), b.get(k), f"{path}.{k}" if path else str(k))
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [(f"{path}[len]", len(a), len(b))]
        out = []
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            out += diff_json(x, y, f"{path}[{i}]")
        return out
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        if math.isclose(a, b, rel_tol=0.0, abs_tol=ABS_TOL):
            return []
        return [(path, a, b)]
    return [] if a == b else [(path, a, b)]


class LoggedFrames:
    """The frames of a log, read from the front (a killed run's log too): iterate for
    (index, image, logged measurement); afterwards :attr:`cut` says what was cut (None: the
    file is complete) and :attr:`unpaired` counts images or results whose partner was lost."""

    def __init__(self, log: LogFile, decode_image: Callable[[Any, Any, bytes, int], np.ndarray]) -> None:
        self._log = log
        self._decode_image = decode_image
        self.unpaired = 0

    @property
    def cut(self) -> Cut | None:
        return self._log.cut

    def __iter__(self) -> Iterator[tuple[int, np.ndarray, dict[str, Any]]]:
        from mcap.records import Channel, Message, Schema

        # an image and its raw result share a log time (one per image); pair them by it
        images: dict[int, np.ndarray] = {}
        raws: dict[int, dict[str, Any]] = {}
        schemas: dict[int, Schema] = {}
        topics: dict[int, Channel] = {}
        for rec in self._log.records():
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                topics[rec.id] = rec
            elif isinstance(rec, Message) and rec.channel_id in topics:
                ch = topics[rec.channel_id]
                t = rec.log_time
                if ch.topic == "/seam/raw":
                    raws[t] = json.loads(rec.data)
                elif ch.topic == "/camera/image":
                    images[t] = self._decode_image(ch, schemas.get(ch.schema_id), rec.data, t)
                else:
                    continue
                if t in images and t in raws:
                    raw = raws.pop(t)
                    # the image's index: ``image_idx`` from log schema 2, ``index`` before
                    idx = raw.pop("image_idx") if "image_idx" in raw else raw.pop("index")
                    yield idx, images.pop(t), raw
        self.unpaired = len(images) + len(raws)


def read_log(path: Path) -> tuple[dict[str, dict[str, str]], LoggedFrames]:
    """(metadata dict of name -> dict, :class:`LoggedFrames`), from a whole log or a killed run's
    (read from the front with the stream reader: everything up to the last finished chunk)."""
    try:
        from mcap_protobuf.decoder import DecoderFactory

        from seamtrack.records.mcap_read import LogFile, LogReadError
    except ImportError as exc:
        raise ReplayError(
            "replay needs the mcap and mcap-protobuf-support packages: "
            "pip install foxglove-sdk mcap mcap-protobuf-support"
        ) from exc
    import cv2
    from mcap.records import Metadata

    log = LogFile(path)
    try:  # first pass: the metadata (without decompressing the chunks)
        metadata = {m.name: dict(m.metadata) for m in log.records(break_chunks=False) if isinstance(m, Metadata)}
    except LogReadError as exc:
        raise ReplayError(f"{path} is not a readable MCAP log ({exc})") from None
    schema = metadata.get("seamtrack", {}).get("log_schema", "1")  # version 1 wrote none
    if not schema.isdigit() or int(schema) > LOG_SCHEMA:
        raise ReplayError(
            f"{path} has log schema {schema}, newer than this seamtrack reads ({LOG_SCHEMA}): upgrade seamtrack"
        )
    factory = DecoderFactory()
    decoders: dict[int, Callable[[bytes], Any]] = {}

    def decode_image(channel: Any, schema: Any, data: bytes, t: int) -> np.ndarray:
        if channel.id not in decoders:
            dec = factory.decoder_for(channel.message_encoding, schema) if schema is not None else None
            if dec is None:
                raise ReplayError(f"{path}: /camera/image is not a protobuf CompressedImage")
            decoders[channel.id] = dec
        img = cv2.imdecode(np.frombuffer(decoders[channel.id](data).data, np.uint8), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise ReplayError(f"{path}: the image logged at {t} ns cannot be decoded")
        return img

    return metadata, LoggedFrames(log, decode_image)


def replay(
    path: Path, *, measure_fn: Callable[..., Any], load_head: Callable[[str], object], limit: int | None = None
) -> dict[str, Any]:
    """Re-measure every logged image; a summary of the differences (JSON-able)."""
    metadata, frames = read_log(Path(path))
    sensor = metadata.get("seamtrack.sensor", {}).get("toml")
    if not sensor:
        raise ReplayError(f"{path} holds no sensor calibration (not a seamtrack run log)")
    head = load_head(sensor)
    # the part's edge break the run measured its gaps with, as its callout (older logs: none
    # declared, a sharp edge): measure_fn takes it as ``edge_break=`` when it is not sharp
    spec = (metadata.get("seamtrack", {}).get("edge_break") or "sharp").strip()
    extra = {"edge_break": spec} if spec.lower() != "sharp" else {}
    n = same = case_changes = 0
    max_abs: dict[str, float] = {"theta_deg": 0.0, "offset_mm": 0.0, "gap_mm": 0.0, "flush_mm": 0.0, "y_mm": 0.0}
    first: list[dict[str, Any]] = []
    stopped_early = False
    for idx, image, logged in frames:
        if limit is not None and n >= limit:
            stopped_early = True
            break
        # the run's own hint of where its map expected the seam (docs/readings.md), if it had one
        hint = logged.get("seam_hint") if isinstance(logged, dict) else None
        m = measure_fn(image, head, **extra, **({"seam_hint": SeamHint.from_json(hint)} if hint else {}))
        now = m.to_json()
        now.pop("timing_ms", None)
        diffs = diff_json(logged, now)
        n += 1
        if not diffs:
            same += 1
            continue
        if logged.get("case") != now.get("case"):
            case_changes += 1
        for p, a, b in diffs:
            leaf = p.rsplit(".", 1)[-1]
            if leaf in max_abs and isinstance(a, (int, float)) and isinstance(b, (int, float)):
                max_abs[leaf] = max(max_abs[leaf], abs(float(a) - float(b)))
        if len(first) < 20:
            first.append(
                {
                    "index": idx,
                    "fields": [p for p, _, _ in diffs],
                    "logged_case": logged.get("case"),
                    "case": now.get("case"),
                }
            )
    cut = None if stopped_early else frames.cut  # known only where the file was read to its end
    if n == 0:
        raise ReplayError(f"{path} holds no images to replay" + (f" ({cut.describe()})" if cut else ""))
    return {
        "log": str(path),
        "run": metadata.get("seamtrack", {}),
        "images": n,
        "identical": same,
        "different": n - same,
        "case_changes": case_changes,
        "max_abs_diff": max_abs,
        "first_differences": first,
        "complete": None if stopped_early else cut is None,
        "cut": None if cut is None else {**cut.to_json(), "describe": cut.describe(), "unpaired": frames.unpaired},
    }
