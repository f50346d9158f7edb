"""The codec over a real pseudo-terminal: bytes through the kernel's tty layer, not just in memory."""

import os
import random

import pytest

from seamtrack.robot import protocol as P


def read_all(port, n_expected_bytes, timeout_s=2.0):
    """Read until n bytes arrived or the time-out passed."""
    import time

    end = time.monotonic() + timeout_s
    data = b""
    while len(data) < n_expected_bytes and time.monotonic() < end:
        data += port.read(max(1, min(port.in_waiting, n_expected_bytes - len(data))))
    return data


def write_all(fd, data):
    """Write to the master side from a thread (a pty buffers only a few KB, so a
    large write would block until the reader drains it); returns the thread."""
    import threading

    def run():
        view = memoryview(data)
        while view:
            n = os.write(fd, view[:1024])
            view = view[n:]

    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t


ONE_OF_EACH = [
    P.Heartbeat(seq=1),
    P.Velocity(120.5, -40.25, 0.3, seq=2),
    P.Move(500.0, -12.5, 1.5707963, seq=3),
    P.Stop(seq=4),
    P.ClearFault(seq=5),
    P.SetLimits(150, 300, 1.0, 3.0, 12.5, seq=6),
    P.SimStep(10_000, seq=7),
    P.Ack(ack_seq=3, ack_type=3, seq=8),
    P.Nack(nack_seq=4, nack_type=2, reason=3, seq=9),
    P.Odometry(t_us=4_000_000_000, counts=(2**31 - 1, -(2**31), 0, 17), wheel_speed=(1.5, -1.5, 0, 3), seq=10),
    P.Status(t_us=5, state=2, faults=int(P.Fault.WATCHDOG | P.Fault.STALL), move_seq=3, seq=11),
    P.Battery(t_us=6, voltage_v=12.3, current_a=0.75, seq=12),
    P.UnknownMessage(type_byte=0x99, data=b"\x00\x01\x02", seq=13),
]


def test_the_list_covers_every_message_type():
    assert {type(m) for m in ONE_OF_EACH} == set(P.HOST_TO_MCU + P.MCU_TO_HOST) | {P.UnknownMessage}


@pytest.mark.timeout(10)
@pytest.mark.parametrize("m", ONE_OF_EACH, ids=lambda m: type(m).__name__)
def test_every_message_type_round_trips_host_to_mcu_side(pty_pair, m):
    master, port = pty_pair
    frame = P.encode(m)
    write_all(master, frame)
    assert P.Decoder().feed(read_all(port, len(frame))) == [m]


@pytest.mark.timeout(10)
@pytest.mark.parametrize("m", ONE_OF_EACH, ids=lambda m: type(m).__name__)
def test_every_message_type_round_trips_mcu_to_host_side(pty_pair, m):
    master, port = pty_pair
    port.write(P.encode(m))
    port.flush()
    data = b""
    while len(data) < len(P.encode(m)):
        data += os.read(master, 4096)
    assert P.Decoder().feed(data) == [m]


def _hostile_stream(rng: random.Random, n: int):
    """Valid frames with garbage, corrupted copies, truncated copies and duplicates between them.

    Returns (stream bytes, the valid messages in the order sent).
    """
    valid, out = [], bytearray()
    for i in range(n):
        m = P.Odometry(
            t_us=i * 10_000, counts=(i, -i, 2 * i, 3 * i), wheel_speed=(0.1 * i, 0.2, 0.3, -0.4), seq=i & 0xFFFF
        )
        frame = P.encode(m)
        kind = rng.randrange(5)
        if kind == 0:  # random garbage, zeros included
            out += bytes(rng.randrange(256) for _ in range(rng.randrange(1, 60)))
        elif kind == 1:  # a copy with 1-3 flipped bits
            bad = bytearray(frame)
            for _ in range(rng.randrange(1, 4)):
                bad[rng.randrange(1, len(bad) - 1)] ^= 1 << rng.randrange(8)
            out += bad
        elif kind == 2:  # a truncated copy (its end never comes)
            out += frame[: rng.randrange(2, len(frame) - 1)]
        elif kind == 3:  # the frame twice: both are valid frames
            out += frame
            valid.append(m)
        out += frame
        valid.append(m)
    return bytes(out), valid


@pytest.mark.timeout(20)
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_hostile_stream_loses_no_valid_frame_and_accepts_no_corrupt_one(pty_pair, seed):
    master, port = pty_pair
    stream, valid = _hostile_stream(random.Random(seed), 300)
    write_all(master, stream)
    data = read_all(port, len(stream), timeout_s=10)
    assert len(data) == len(stream)
    d = P.Decoder()
    got = d.feed(data)
    # Every valid frame, in order, duplicates included; nothing else (a corrupt
    # frame decoding to some other message would show up as an extra or a mismatch).
    assert got == valid
    assert d.stats.dropped > 0  # the stream really did carry corrupt frames


@pytest.mark.timeout(20)
def test_hostile_stream_fed_in_random_pieces_decodes_the_same(pty_pair):
    master, port = pty_pair
    rng = random.Random(7)
    stream, valid = _hostile_stream(rng, 200)
    write_all(master, stream)
    data = read_all(port, len(stream), timeout_s=10)
    d, got, i = P.Decoder(), [], 0
    while i < len(data):
        j = i + rng.randrange(1, 64)
        got += d.feed(data[i:j])
        i = j
    assert got == valid
