"""Reading an MCAP log record by record, whole or cut short by a kill, and recovering what survives.

A run killed with SIGKILL (or a power cut) leaves its log without the chunk
that was being filled and without the summary section at the end: a reader
that starts from the summary (``mcap.reader.make_reader`` on a file) refuses
the whole file, although every chunk finished before the kill is in it. Here
the file is read from the front with the ``mcap`` library's stream reader,
one top-level record at a time; each finished chunk is checked (CRC) and
broken up; the first record that is cut short or does not check ends the
reading, and what was cut is said (:class:`Cut`). :func:`recover` writes what
was read into a new, complete MCAP file.

Only the ``mcap`` library (the log is plain MCAP); no seamtrack imports.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["LogFile", "Cut", "LogReadError", "recover", "RecoverResult"]


class LogReadError(RuntimeError):
    """The file is not an MCAP log at all (or cannot be opened); the message says why."""


@dataclass(frozen=True)
class Cut:
    """Where a log that was not finished stops being readable."""

    read_bytes: int  # end of the last whole record read (a chunk, checked)
    file_bytes: int
    why: str  # what stopped the reading

    @property
    def lost_bytes(self) -> int:
        return self.file_bytes - self.read_bytes

    def describe(self) -> str:
        tail = f"the rest ({self.lost_bytes} bytes: {self.why})" if self.lost_bytes else self.why
        return (
            f"the log is cut short (its run was killed, or it is still being written): read to byte "
            f"{self.read_bytes} of {self.file_bytes}; {tail}; what was still in the writer's open chunk "
            f"is lost"
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "read_bytes": self.read_bytes,
            "file_bytes": self.file_bytes,
            "lost_bytes": self.lost_bytes,
            "why": self.why,
        }


def _mcap() -> tuple[Any, Any, type[Exception]]:
    try:
        from mcap import records, stream_reader
        from mcap.exceptions import McapError
    except ImportError as exc:
        raise LogReadError("reading logs needs the mcap package: pip install mcap") from exc
    return records, stream_reader, McapError


class LogFile:
    """An MCAP file read from the front (:meth:`records`), whole or cut short.

    After :meth:`records` has been iterated to its end, :attr:`cut` is None for a
    complete file (its footer was read) and a :class:`Cut` otherwise;
    :attr:`chunks` counts the finished chunks read.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            self.file_bytes = self.path.stat().st_size
        except OSError as exc:
            raise LogReadError(f"cannot read {self.path}: {exc.strerror or exc}") from None
        self.cut: Cut | None = None
        self.complete = False
        self.chunks = 0

    def records(self, *, break_chunks: bool = True) -> Iterator[Any]:
        """Every readable record in file order (a chunk's records in its place, or the Chunk
        record itself if not ``break_chunks``); stops at the first that is cut short or corrupt.
        Raises :class:`LogReadError` if the file does not even begin as an MCAP file."""
        records, stream_reader, McapError = _mcap()
        try:
            import zstandard

            zstd_errors: tuple[type[Exception], ...] = (zstandard.ZstdError,)
        except ImportError:  # pragma: no cover - mcap requires it for zstd chunks
            zstd_errors = ()
        self.cut, self.complete, self.chunks = None, False, 0
        bad: tuple[type[Exception], ...] = (
            McapError,
            struct.error,
            ValueError,
            EOFError,
            UnicodeDecodeError,
            *zstd_errors,
        )
        try:
            fh = open(self.path, "rb")
        except OSError as exc:
            raise LogReadError(f"cannot read {self.path}: {exc.strerror or exc}") from None
        with fh:
            reader = stream_reader.StreamReader(
                fh, emit_chunks=True, validate_crcs=False, record_size_limit=max(self.file_bytes, 1)
            )
            end = 0
            seen_header = False
            it = iter(reader.records)
            while True:
                try:
                    rec = next(it)
                    inner = (
                        stream_reader.breakup_chunk(rec, validate_crc=True)
                        if isinstance(rec, records.Chunk) and break_chunks
                        else None
                    )
                except StopIteration:
                    break
                except bad as exc:
                    if not seen_header:
                        raise LogReadError(f"{self.path} is not an MCAP file ({type(exc).__name__}: {exc})") from None
                    self.cut = Cut(end, self.file_bytes, _why(exc, fh.tell(), end))
                    return
                if isinstance(rec, records.Header):
                    seen_header = True
                end = fh.tell()
                if isinstance(rec, records.Chunk):
                    self.chunks += 1
                if inner is not None:
                    yield from inner
                else:
                    yield rec
                if isinstance(rec, records.Footer):
                    self.complete = True
            if not self.complete:  # ended on a record boundary, but no footer: killed between records
                if not seen_header:
                    raise LogReadError(f"{self.path} is not an MCAP file (no header)")
                self.cut = Cut(end, self.file_bytes, "no summary section: the file ends before its footer")


def _why(exc: Exception, pos: int, end: int) -> str:
    name = type(exc).__name__
    if name == "EndOfFile" and pos == end:
        return "the file ends between records, before its footer (no summary section)"
    if name == "EndOfFile" or isinstance(exc, (struct.error, EOFError)):
        return "a record cut off by the end of the file"
    if name == "RecordLengthLimitExceeded":  # the writer streams a chunk out, its length patched at its end
        return "an unfinished chunk (its length runs past the end of the file)"
    if name == "CRCValidationError":
        return "a chunk that fails its CRC"
    return f"a record that cannot be read ({name}: {exc})"


@dataclass(frozen=True)
class RecoverResult:
    source: str
    out: str
    messages: int
    chunks_read: int
    cut: Cut | None

    def to_json(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "out": self.out,
            "messages": self.messages,
            "chunks_read": self.chunks_read,
            "complete": self.cut is None,
            "cut": None if self.cut is None else self.cut.to_json(),
        }


def recover(src: str | Path, dst: str | Path) -> RecoverResult:
    """Write every record that can be read from ``src`` (a killed run's log) into ``dst``, a
    complete MCAP file (chunked, zstd, with its summary and indexes). ``dst`` is written whole or
    not at all (a temporary file renamed into place); it must not be ``src``. Metadata
    ``seamtrack.recovered`` says where it came from and what was cut."""
    from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
    from mcap.writer import CompressionType, Writer

    src, dst = Path(src), Path(dst)
    if dst.exists() and src.exists() and os.path.samefile(src, dst):
        raise LogReadError(f"recovering {src} into itself: give another --out")
    log = LogFile(src)
    tmp = dst.with_name(f".{dst.name}.{os.getpid()}.tmp")
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    pending: dict[int, Channel] = {}
    n = 0
    done = False
    try:
        with open(tmp, "wb") as out:
            w = Writer(out, compression=CompressionType.ZSTD)
            started = False
            for rec in log.records():
                if isinstance(rec, Header):
                    w.start(profile=rec.profile, library=f"seamtrack log recover (from {rec.library})")
                    started = True
                    continue
                if not started:
                    w.start()
                    started = True
                if isinstance(rec, Schema):
                    if rec.id not in schema_ids:
                        schema_ids[rec.id] = w.register_schema(rec.name, rec.encoding, rec.data)
                elif isinstance(rec, Channel):
                    if rec.id not in channel_ids:
                        if rec.schema_id and rec.schema_id not in schema_ids:
                            pending[rec.id] = rec  # its schema comes later (not in our logs)
                            continue
                        channel_ids[rec.id] = w.register_channel(
                            rec.topic, rec.message_encoding, schema_ids.get(rec.schema_id, 0), rec.metadata
                        )
                elif isinstance(rec, Message):
                    if rec.channel_id not in channel_ids and rec.channel_id in pending:
                        ch = pending.pop(rec.channel_id)
                        channel_ids[ch.id] = w.register_channel(
                            ch.topic, ch.message_encoding, schema_ids.get(ch.schema_id, 0), ch.metadata
                        )
                    if rec.channel_id not in channel_ids:
                        continue  # a message of a channel never declared: nothing can read it
                    w.add_message(channel_ids[rec.channel_id], rec.log_time, rec.data, rec.publish_time, rec.sequence)
                    n += 1
                elif isinstance(rec, Metadata):
                    w.add_metadata(rec.name, rec.metadata)
                elif isinstance(rec, Attachment):
                    w.add_attachment(rec.create_time, rec.log_time, rec.name, rec.media_type, rec.data)
            if not started:
                raise LogReadError(f"{src} holds nothing to recover")
            note = {"source": str(src), "complete": "yes" if log.cut is None else "no"}
            if log.cut is not None:
                note.update({k: str(v) for k, v in log.cut.to_json().items()})
            w.add_metadata("seamtrack.recovered", note)
            w.finish()
        os.replace(tmp, dst)
        done = True
    finally:
        if not done:  # leave no half-written file, whatever stopped it (the exception goes on)
            tmp.unlink(missing_ok=True)
    return RecoverResult(str(src), str(dst), n, log.chunks, log.cut)
