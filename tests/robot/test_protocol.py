"""The sans-I/O codec (seamtrack.robot.protocol), bytes only — no port."""

import struct

import pytest
from cobs import cobs
from hypothesis import given, settings
from hypothesis import strategies as st

from seamtrack.robot import protocol as P

seqs = st.integers(0, 0xFFFF)
f32 = st.floats(width=32, allow_nan=False, allow_infinity=False)
u8 = st.integers(0, 255)
u16 = st.integers(0, 0xFFFF)
u32 = st.integers(0, 0xFFFFFFFF)
i32 = st.integers(-(1 << 31), (1 << 31) - 1)
four = lambda s: st.tuples(s, s, s, s)  # noqa: E731

MESSAGES = st.one_of(
    st.builds(P.Heartbeat, seq=seqs),
    st.builds(P.Velocity, f32, f32, f32, seq=seqs),
    st.builds(P.Move, f32, f32, f32, seq=seqs),
    st.builds(P.Stop, seq=seqs),
    st.builds(P.ClearFault, seq=seqs),
    st.builds(P.SetLimits, f32, f32, f32, f32, f32, seq=seqs),
    st.builds(P.SimStep, u32, seq=seqs),
    st.builds(P.Ack, u16, u8, seq=seqs),
    st.builds(P.Nack, u16, u8, u8, seq=seqs),
    st.builds(P.Odometry, u32, four(i32), four(f32), seq=seqs),
    st.builds(P.Status, u32, u8, u16, u16, seq=seqs),
    st.builds(P.Battery, u32, f32, f32, seq=seqs),
    st.builds(
        P.UnknownMessage,
        type_byte=u8.filter(lambda t: t not in {c.TYPE for c in P.HOST_TO_MCU + P.MCU_TO_HOST}),
        data=st.binary(max_size=P.MAX_PAYLOAD),
        seq=seqs,
    ),
)


@given(MESSAGES)
def test_decode_of_encode_is_the_message(m):
    assert P.Decoder().feed(P.encode(m)) == [m]


@given(st.lists(MESSAGES, max_size=8))
def test_a_stream_of_frames_decodes_in_order(ms):
    assert P.Decoder().feed(b"".join(P.encode(m) for m in ms)) == ms


@given(st.binary(max_size=400))
@settings(max_examples=500)
def test_decode_never_raises_on_arbitrary_bytes(data):
    P.Decoder().feed(data)


@given(st.lists(st.binary(max_size=80), max_size=10))
def test_decode_never_raises_when_bytes_arrive_in_pieces(pieces):
    d = P.Decoder()
    for p in pieces:
        d.feed(p)


@given(MESSAGES, st.integers(1, 40))
def test_bytes_split_anywhere_decode_the_same(m, cut):
    data = P.encode(m)
    cut = min(cut, len(data) - 1)
    d = P.Decoder()
    assert d.feed(data[:cut]) + d.feed(data[cut:]) == [m]


def test_crc_check_value():
    assert P.frame_crc(b"123456789") == 0x0376E6E7  # the CRC-32/MPEG-2 check value


def test_every_message_type_has_its_documented_payload_length():
    # docs/protocol.md section 4
    documented = {
        0x01: 0,
        0x02: 12,
        0x03: 12,
        0x04: 0,
        0x05: 0,
        0x06: 20,
        0x3F: 4,
        0x40: 3,
        0x41: 4,
        0x42: 36,
        0x43: 9,
        0x44: 12,
    }
    actual = {c.TYPE: struct.calcsize("<" + c.LAYOUT) for c in P.HOST_TO_MCU + P.MCU_TO_HOST}
    assert actual == documented


@pytest.mark.parametrize(
    "m",
    [
        P.Velocity(100.0, -3.5, 0.25, seq=513),
        P.Odometry(t_us=123456, counts=(1, -2, 3, -4), wheel_speed=(0.5, 1, 2, 3), seq=9),
    ],
)
def test_every_single_bit_flip_is_rejected(m):
    frame = P.encode(m)
    for i in range(1, len(frame) - 1):  # the bytes between the delimiters
        for bit in range(8):
            bad = bytearray(frame)
            bad[i] ^= 1 << bit
            assert P.Decoder().feed(bytes(bad)) == [], (i, bit)


def _frame(version, type_byte, seq, payload):
    body = struct.pack("<BBH", version, type_byte, seq) + payload
    return b"\x00" + cobs.encode(body + struct.pack("<I", P.frame_crc(body))) + b"\x00"


def test_another_protocol_version_is_dropped_and_counted():
    d = P.Decoder()
    assert d.feed(_frame(P.PROTOCOL_VERSION + 1, P.Stop.TYPE, 1, b"")) == []
    assert d.stats.version_errors == 1


def test_a_known_type_with_a_wrong_length_is_dropped_and_counted():
    d = P.Decoder()
    assert d.feed(_frame(P.PROTOCOL_VERSION, P.Velocity.TYPE, 1, b"\x00" * 8)) == []
    assert d.stats.length_errors == 1


def test_a_nan_in_an_intact_frame_is_dropped_and_counted():
    d = P.Decoder()
    assert d.feed(_frame(P.PROTOCOL_VERSION, P.Velocity.TYPE, 1, struct.pack("<fff", float("nan"), 0, 0))) == []
    assert d.stats.value_errors == 1


def test_an_endless_frame_is_dropped_and_the_next_one_decodes():
    d = P.Decoder()
    assert d.feed(b"\x01" * 1000) == []
    assert d.feed(P.encode(P.Stop(seq=4))) == [P.Stop(seq=4)]
    assert d.stats.overflows == 1


def test_a_message_rejects_values_the_wire_cannot_carry():
    with pytest.raises(ValueError, match="Velocity.vx"):
        P.Velocity(float("inf"), 0, 0)
    with pytest.raises(ValueError, match="32-bit float"):
        P.Move(1e39, 0, 0)
    with pytest.raises(ValueError, match="seq"):
        P.Stop(seq=70000)
