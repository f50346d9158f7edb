"""Fuzzing the two doors hostile input comes in by: camera frames and the serial link.

Usage::

    python benchmarks/bench_fuzz.py [--frames N] [--decoder-frames M] [--seed S]

Prints one JSON object.

**Vision** (``vision``): ``--frames`` (default 2000) seeded clutter frames of
seamless skin (``plain``, with its rivet rows), each at a random place and
heading with 1-6 marks through the stripes (``seamtrack.sim.clutter``), in
equal parts:

- ``reflection-no-laser``: the lasers off, bright lines (reflections) through
  the stripes' bands;
- ``reflection``: bright lines across and along the real stripes;
- ``scratch``: thin bright (bare metal) or dark (scuffed) lines;
- ``ink``: marker lines taking 20-50 % of the light.

Any seam line crossed by a stripe, or a case other than ``none``, is an
invented seam (bound: 0). ``dark-ink`` (marker lines taking 50-95 % of both
lights: a gap with no flush, to a single frame) is reported apart, as the
limit it is, not against the bound. The renderer is made anew every 50
frames (a new calibration residual each time); noise ``realistic``.

**Serial decoder** (``decoder``): ``--decoder-frames`` (default 10**6)
frames of every message type with random fields, each fed to
``robot.protocol.Decoder`` on its own after one of these, in equal parts:

- ``intact``: the frame as encoded (all must be accepted, equal to what was sent);
- ``bitflip``: 1-8 random bits flipped inside the frame;
- ``burst``: a burst of up to 16 bits randomised;
- ``insert-delete``: bytes inserted, deleted or duplicated;
- ``truncate-splice``: cut short, or the head of one frame joined to the tail of another;
- ``random``: random bytes, with or without zero bytes in them;
- ``crc-valid-bad-values``: a well-framed frame with a good CRC whose payload
  has the wrong length for its type or a NaN / infinite float.

A corrupt frame is accepted if the decoder returns a message that differs
from the one sent (bound: 0). The frame's CRC-32 leaves about 1 in 2**32
random corruptions undetected (and none of up to five bits, nor any burst of
up to 32): the expected number of such acceptances among all the corrupt
frames, were the CRC the only check, is printed beside the count.
A last check streams 10**5 frames, intact and corrupt mixed (half the
corrupt ones without their closing delimiter), through one decoder in
chunks: every message out must be one that was sent, and no intact frame
may be lost.

Run time on a quiet 2-core machine: a few minutes (about 2 for the frames,
1 for the decoder).
"""

from __future__ import annotations

import argparse
import json
import math
import struct
import sys
import time

import numpy as np

from seamtrack.robot import protocol as P
from seamtrack.sensor import reference_head
from seamtrack.sim.clutter import fuzz_frame, fuzz_renderer
from seamtrack.sim.world_file import load_world
from seamtrack.vision import measure

VISION_KINDS = ("reflection-no-laser", "reflection", "scratch", "ink")
_BLOCK = 50  # frames per renderer (one calibration residual)


def fuzz_vision(n_frames: int, seed: int, n_dark: int) -> dict:
    head = reference_head()
    world = load_world("plain")
    out = {}
    plan = [(k, n_frames // len(VISION_KINDS) + (i < n_frames % len(VISION_KINDS))) for i, k in enumerate(VISION_KINDS)]
    plan.append(("dark-ink", n_dark))
    for kind, n in plan:
        t0 = time.perf_counter()
        invented, refused, why = [], 0, {}
        renderer = None
        for i in range(n):
            if i % _BLOCK == 0:
                renderer = fuzz_renderer(kind, seed * 100_003 + i // _BLOCK, world, head)
            frame_seed = seed * 1_000_003 + i
            m = measure(fuzz_frame(kind, frame_seed, renderer), head)
            refused += len(m.refused)
            for _, w in m.refused:
                key = w.split(":")[0]
                why[key] = why.get(key, 0) + 1
            if m.case != "none" or m.crossed_seams:
                invented.append(
                    {
                        "frame_seed": frame_seed,
                        "case": m.case,
                        "flush_mm": [round(c.flush_mm, 3) for s in m.crossed_seams for c in s.crossings],
                    }
                )
        out[kind] = {
            "frames": n,
            "invented": len(invented),
            "refused_crossings": refused,
            "refused_by_reason": why,
            "examples": invented[:5],
            "seconds": round(time.perf_counter() - t0, 1),
        }
    main = [out[k] for k in VISION_KINDS]
    out["total"] = {
        "frames": sum(d["frames"] for d in main),
        "invented": sum(d["invented"] for d in main),
        "bound": 0,
        "note": "dark-ink reported apart: a mark darker than the gap test is a gap to one frame",
    }
    return out


# --- the serial decoder ------------------------------------------------------------
_MESSAGES = P.HOST_TO_MCU + P.MCU_TO_HOST


def _random_message(rng: np.random.Generator) -> P.Message:
    cls = _MESSAGES[rng.integers(len(_MESSAGES))]
    kwargs = {}
    for name, kind, count in cls._SPEC:

        def one(kind=kind):  # called at once, in this iteration
            if kind == "f":
                return float(np.float32(rng.normal(0.0, 10.0 ** rng.uniform(-3, 4))))
            lo, hi = kind
            return int(rng.integers(lo, hi + 1))

        kwargs[name] = one() if count == 1 else tuple(one() for _ in range(count))
    return cls(**kwargs, seq=int(rng.integers(0, 1 << 16)))


def _body(frame: bytes) -> bytearray:
    return bytearray(frame[1:-1])


def _mutate(rng: np.random.Generator, kind: str, frame: bytes, other: bytes) -> bytes:
    """A corrupted copy of an encoded frame (0x00 + COBS + 0x00)."""
    b = _body(frame)
    if kind == "bitflip":
        for _ in range(int(rng.integers(1, 9))):
            i = int(rng.integers(len(b) * 8))
            b[i // 8] ^= 1 << (i % 8)
    elif kind == "burst":
        n = int(rng.integers(2, 17))
        start = int(rng.integers(0, max(len(b) * 8 - n, 1)))
        for i in range(start, min(start + n, len(b) * 8)):
            if rng.random() < 0.5:
                b[i // 8] ^= 1 << (i % 8)
    elif kind == "insert-delete":
        for _ in range(int(rng.integers(1, 4))):
            i = int(rng.integers(len(b) + 1))
            op = rng.integers(3)
            if op == 0 and len(b) > 1:
                del b[min(i, len(b) - 1)]
            elif op == 1:
                b.insert(i, int(rng.integers(1, 256)))
            else:
                j = min(i, len(b) - 1)
                b.insert(j, b[j])
    elif kind == "truncate-splice":
        o = _body(other)
        if rng.random() < 0.5 or len(o) < 2:
            b = b[: int(rng.integers(0, len(b)))]
        else:
            b = b[: int(rng.integers(1, len(b)))] + o[int(rng.integers(1, len(o))) :]
    elif kind == "random":
        n = int(rng.integers(1, P.MAX_ENCODED_FRAME + 8))
        lo = 0 if rng.random() < 0.3 else 1
        b = bytearray(rng.integers(lo, 256, n, dtype=np.uint8).tobytes())
    elif kind == "crc-valid-bad-values":
        return _bad_values(rng, frame)
    else:
        raise ValueError(kind)
    return b"\x00" + bytes(b) + b"\x00"


def _bad_values(rng: np.random.Generator, frame: bytes) -> bytes:
    """A frame re-made with a good CRC whose payload is the wrong length, or holds a NaN / inf float."""
    from cobs import cobs

    body = bytearray(cobs.decode(bytes(frame[1:-1])))
    header, payload = body[: P.HEADER_SIZE], body[P.HEADER_SIZE : -P.CRC_SIZE]
    cls = P._TYPES[header[1]]
    values = list(struct.unpack("<" + cls.LAYOUT, bytes(payload)))
    floats = [k for k, v in enumerate(values) if isinstance(v, float)]
    if floats and rng.random() < 0.6:
        values[floats[int(rng.integers(len(floats)))]] = (math.nan, math.inf, -math.inf)[int(rng.integers(3))]
        payload = bytearray(struct.pack("<" + cls.LAYOUT, *values))
    else:
        if rng.random() < 0.5 and len(payload):
            payload = payload[: int(rng.integers(0, len(payload)))]
        else:
            payload = payload + bytes(rng.integers(0, 256, int(rng.integers(1, 5)), dtype=np.uint8))
    new = bytes(header) + bytes(payload)
    new += struct.pack("<I", P.frame_crc(new))
    return b"\x00" + cobs.encode(new) + b"\x00"


DECODER_KINDS = ("intact", "bitflip", "burst", "insert-delete", "truncate-splice", "random", "crc-valid-bad-values")


def fuzz_decoder(n_frames: int, seed: int, n_stream: int) -> dict:
    rng = np.random.default_rng([seed, 0xDEC0])
    res = {
        k: {"frames": 0, "accepted_corrupt": 0, "accepted_as_sent": 0, "unknown_type_returned": 0}
        for k in DECODER_KINDS
    }
    prev_msg = _random_message(rng)
    prev = P.encode(prev_msg)
    examples = []
    for i in range(n_frames):
        kind = DECODER_KINDS[i % len(DECODER_KINDS)]
        msg = _random_message(rng)
        frame = P.encode(msg)
        data = frame if kind == "intact" else _mutate(rng, kind, frame, prev)
        dec = P.Decoder()
        got = dec.feed(data)
        r = res[kind]
        r["frames"] += 1
        for g in got:
            # a splice can rebuild the other frame byte for byte: a frame that was sent, not a corrupt one
            if g == msg or g == prev_msg:
                r["accepted_as_sent"] += 1
            else:
                r["accepted_corrupt"] += 1
                r["unknown_type_returned"] += isinstance(g, P.UnknownMessage)
                if len(examples) < 5:
                    examples.append({"kind": kind, "sent": repr(msg), "got": repr(g), "bytes": data.hex()})
        prev, prev_msg = frame, msg
    intact = res["intact"]
    # were the CRC the only check: a corrupt frame passes a 32-bit CRC with probability ~2**-32
    # (bit flips of 6-8 bits and the byte-level kinds; 1-5 flipped bits and bursts up to 32 always fail it)
    corrupt = sum(r["frames"] for k, r in res.items() if k not in ("intact", "crc-valid-bad-values"))
    crc_only = corrupt / 2.0**32
    stream = _stream_check(rng, n_stream)
    return {
        "by_kind": res,
        "total": {
            "frames": n_frames,
            "accepted_corrupt": sum(r["accepted_corrupt"] for r in res.values()),
            "bound": 0,
            "intact_all_accepted": intact["accepted_as_sent"] == intact["frames"],
            "expected_if_crc_were_the_only_check": crc_only,
        },
        "stream": stream,
        "examples": examples,
    }


def _stream_check(rng: np.random.Generator, n: int) -> dict:
    """One decoder, one long stream: intact frames between corrupt ones (some of them without
    their closing delimiter), fed in chunks as a port delivers them. Every message out must be
    one that was sent (a splice may rebuild a sent frame byte for byte), and every intact
    frame must come out."""
    encoded, intact, parts, prev = set(), [], [], P.encode(_random_message(rng))
    for _ in range(n):
        msg = _random_message(rng)
        frame = P.encode(msg)
        encoded.add(frame)
        kind = DECODER_KINDS[int(rng.integers(len(DECODER_KINDS)))]
        if kind == "intact":
            intact.append(frame)
            parts.append(frame)
        else:
            bad = _mutate(rng, kind, frame, prev)
            parts.append(bad[:-1] if rng.random() < 0.5 else bad)
        encoded.add(prev)
        prev = frame
    dec = P.Decoder()
    got = []
    data = b"".join(parts) + b"\x00"
    for k in range(0, len(data), 997):
        got.extend(dec.feed(data[k : k + 997]))
    out = [P.encode(g) for g in got]
    not_sent = sum(f not in encoded for f in out)
    seen = set(out)
    return {
        "frames": n,
        "intact_sent": len(intact),
        "messages_out": len(got),
        "not_sent": not_sent,
        "intact_lost": sum(f not in seen for f in intact),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=2000, help="clutter frames (default 2000)")
    ap.add_argument("--dark-ink-frames", type=int, default=200, help="dark-ink frames, reported apart (default 200)")
    ap.add_argument("--decoder-frames", type=int, default=10**6, help="frames fed to the decoder (default 10**6)")
    ap.add_argument("--stream-frames", type=int, default=10**5, help="frames of the stream check (default 10**5)")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    if min(args.frames, args.decoder_frames, args.stream_frames, args.dark_ink_frames) < 0 or args.seed < 0:
        print("bench_fuzz: counts and seed must not be negative", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    vision = fuzz_vision(args.frames, args.seed, args.dark_ink_frames)
    t1 = time.perf_counter()
    decoder = fuzz_decoder(args.decoder_frames, args.seed, args.stream_frames)
    t2 = time.perf_counter()
    out = {
        "vision": vision,
        "decoder": decoder,
        "seconds": {"vision": round(t1 - t0, 1), "decoder": round(t2 - t1, 1), "total": round(t2 - t0, 1)},
        "args": vars(args),
    }
    print(json.dumps(out, indent=1))
    ok = (
        vision["total"]["invented"] == 0
        and decoder["total"]["accepted_corrupt"] == 0
        and decoder["stream"]["not_sent"] == 0
        and decoder["stream"]["intact_lost"] == 0
        and decoder["total"]["intact_all_accepted"]
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
