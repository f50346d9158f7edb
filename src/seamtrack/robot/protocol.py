"""The serial protocol between the Jetson (host) and the motor controller (MCU): a sans-I/O codec.

Bytes in, messages out (:class:`Decoder`), and back (:func:`encode`). No port,
no clock, no threads: the transports in :mod:`seamtrack.robot.serial_base`
and :mod:`seamtrack.sim.mcu` wrap it. ``docs/protocol.md`` is the
specification a firmware engineer works from; this module follows it.

Frame (before byte stuffing), all multi-byte fields little-endian::

    offset  size  field
    0       1     version (= PROTOCOL_VERSION)
    1       1     message type
    2       2     sequence number, u16
    4       n     payload, fixed length per type
    4+n     4     CRC-32/MPEG-2 of bytes 0 .. 3+n, u32

The frame is COBS-encoded (no zero byte inside) and sent between two 0x00
delimiters. A receiver splits on 0x00 and ignores empty pieces; the leading
delimiter ends any garbage that came before, so noise between frames never
costs the next frame, and after garbage inside a frame it resynchronises at
the next delimiter; anything that fails COBS, CRC, version, type-length or
value checks is dropped and counted, never acted on.

Units on the wire: mm, mm/s, rad, rad/s, s as microseconds (u32), volts,
amperes; floats are IEEE-754 binary32. A message object holds its float
fields already rounded to binary32, so ``decode(encode(m)) == m`` exactly.
"""

from __future__ import annotations

import enum
import math
import struct
from dataclasses import KW_ONLY, dataclass, field
from typing import ClassVar

from cobs import cobs
from crc import Calculator, Configuration

from seamtrack.configfile import default_of
from seamtrack.robot.robot_schema import LinkTable

__all__ = [
    "PROTOCOL_VERSION",
    "MAX_PAYLOAD",
    "MAX_ENCODED_FRAME",
    "Message",
    "Heartbeat",
    "Velocity",
    "Move",
    "Stop",
    "ClearFault",
    "SetLimits",
    "SimStep",
    "Ack",
    "Nack",
    "Odometry",
    "Status",
    "Battery",
    "UnknownMessage",
    "MotorState",
    "Fault",
    "NackReason",
    "HOST_TO_MCU",
    "MCU_TO_HOST",
    "encode",
    "frame_crc",
    "Decoder",
    "DecoderStats",
    "LinkSettings",
    "Freshness",
    "freshness",
]

#: 2: the frame check became a CRC-32 (version 1's CRC-16 let about 1 in 65 536 random
#: corruptions of 4 or more bits through; see docs/protocol.md section 2).
PROTOCOL_VERSION = 2
HEADER_SIZE = 4
CRC_SIZE = 4
#: Largest payload of any message type (the decoder rejects longer frames outright).
MAX_PAYLOAD = 48
#: Largest encoded frame, COBS overhead included, delimiter excluded.
MAX_ENCODED_FRAME = HEADER_SIZE + MAX_PAYLOAD + CRC_SIZE + 2


@dataclass(frozen=True)
class LinkSettings:
    """Timing of the link (seconds), shared by both ends.

    ``watchdog_s``: the MCU stops the wheels (and latches ``Fault.WATCHDOG``) when
    it is moving and has heard no valid command or heartbeat for this long.
    ``heartbeat_s``: the host sends a HEARTBEAT when it has sent nothing else for
    this long. ``ack_timeout_s`` and ``retries``: a command unanswered after
    ``ack_timeout_s`` is sent again (same seq), up to ``retries`` more times.
    ``reply_timeout_s``: the host declares the link dead when nothing valid has
    arrived for this long.
    """

    # the defaults are the robot file's (robot_schema.LinkTable, in ms there)
    baudrate: int = default_of(LinkTable, "baudrate")
    watchdog_s: float = default_of(LinkTable, "watchdog_ms") / 1000.0
    heartbeat_s: float = default_of(LinkTable, "heartbeat_ms") / 1000.0
    ack_timeout_s: float = default_of(LinkTable, "ack_timeout_ms") / 1000.0
    retries: int = default_of(LinkTable, "retries")
    reply_timeout_s: float = default_of(LinkTable, "reply_timeout_ms") / 1000.0

    def __post_init__(self) -> None:
        for name in ("watchdog_s", "heartbeat_s", "ack_timeout_s", "reply_timeout_s"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"LinkSettings.{name} must be positive, got {value!r}")
            object.__setattr__(self, name, value)
        if not (isinstance(self.retries, int) and 0 <= self.retries <= 20):
            raise ValueError(f"LinkSettings.retries must be a whole number in [0, 20], got {self.retries!r}")
        if not (isinstance(self.baudrate, int) and self.baudrate > 0):
            raise ValueError(f"LinkSettings.baudrate must be a positive whole number, got {self.baudrate!r}")
        if self.heartbeat_s >= self.watchdog_s / 2:
            raise ValueError(
                f"LinkSettings.heartbeat_s ({self.heartbeat_s}) must be under half "
                f"the watchdog time ({self.watchdog_s}) so that one lost heartbeat is survived"
            )


#: CRC-32/MPEG-2: the STM32 hardware CRC unit's own polynomial and initial value.
_CRC32_MPEG2 = Configuration(
    width=32, polynomial=0x04C11DB7, init_value=0xFFFFFFFF, final_xor_value=0, reverse_input=False, reverse_output=False
)
_CRC = Calculator(_CRC32_MPEG2, optimized=True)


def frame_crc(data: bytes) -> int:
    """CRC-32/MPEG-2 of a frame's header and payload: poly 0x04C11DB7, init 0xFFFFFFFF, no
    reflection, xorout 0; ``frame_crc(b"123456789") == 0x0376E6E7``.

    A 32-bit check leaves about 1 in 4.3e9 random corruptions undetected (a 16-bit one,
    1 in 65 536: at this link's frame rates, one a few hours); it detects every error of
    up to 5 bits and every burst of up to 32 in frames of this length."""
    return _CRC.checksum(bytes(data))


class MotorState(enum.IntEnum):
    """``Status.state``: what the MCU is doing."""

    IDLE = 0  #: wheels commanded to zero, no move under way
    MOVING = 1  #: following a velocity command or executing a relative move
    FAULT = 2  #: a latched fault stopped the wheels; see ``Status.faults``


class Fault(enum.IntFlag):
    """``Status.faults`` bits. Latched until CLEAR_FAULT (which fails while the cause persists)."""

    NONE = 0
    WATCHDOG = 1 << 0  #: no valid command or heartbeat within the watchdog time
    OVERCURRENT = 1 << 1  #: a motor driver reported over-current
    STALL = 1 << 2  #: a wheel did not turn although driven
    UNDERVOLTAGE = 1 << 3  #: battery below its cut-off
    ENCODER = 1 << 4  #: an encoder reading is implausible
    OVERTEMP = 1 << 5  #: driver over-temperature
    ESTOP = 1 << 6  #: the emergency stop input is open
    INTERNAL = 1 << 7  #: firmware assertion / reset cause
    SIM_EDGE = 1 << 15  #: simulation only: the simulated robot left the skin (world guard)


class NackReason(enum.IntEnum):
    UNKNOWN_TYPE = 1  #: the type is not one the MCU implements
    BAD_VALUE = 2  #: a field is outside what the MCU accepts
    FAULTED = 3  #: motion refused while a fault is latched
    UNSUPPORTED = 4  #: known but not available here (SIM_STEP on hardware or a real-time clock)
    FAULT_PERSISTS = 5  #: CLEAR_FAULT refused: the cause is still present
    SEQUENCE = 6  #: the seq repeats the last command's with other content, or is older than it


_F32 = struct.Struct("<f")


def _f32(value, name: str) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    try:
        return _F32.unpack(_F32.pack(value))[0]
    except (OverflowError, struct.error):
        raise ValueError(f"{name} does not fit a 32-bit float: {value!r}") from None


def _int(value, name: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or int(value) != value:
        raise ValueError(f"{name} must be a whole number, got {value!r}")
    value = int(value)
    if not lo <= value <= hi:
        raise ValueError(f"{name} must be in [{lo}, {hi}], got {value}")
    return value


_U16 = (0, 0xFFFF)
_U32 = (0, 0xFFFFFFFF)
_I32 = (-(1 << 31), (1 << 31) - 1)


@dataclass(frozen=True)
class Message:
    """Base of every message: ``seq`` is the frame's sequence number (u16).

    Subclasses declare ``TYPE`` (the type byte), ``LAYOUT`` (struct format of the
    payload, little-endian) and, per field, how it is checked; fields that are
    tuples (the four wheels) are flattened in order.
    """

    TYPE: ClassVar[int] = -1
    LAYOUT: ClassVar[str] = ""
    _: KW_ONLY
    seq: int = 0

    # (field name, kind, count): kind "f" float32, or an (lo, hi) integer range
    _SPEC: ClassVar[tuple] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "seq", _int(self.seq, f"{type(self).__name__}.seq", *_U16))
        for name, kind, count in self._SPEC:
            label = f"{type(self).__name__}.{name}"
            value = getattr(self, name)
            checked: float | tuple[float, ...]
            if count == 1:
                checked = _f32(value, label) if kind == "f" else _int(value, label, *kind)
            else:
                value = tuple(value)
                if len(value) != count:
                    raise ValueError(f"{label} needs {count} values, got {len(value)}")
                checked = tuple(_f32(v, label) if kind == "f" else _int(v, label, *kind) for v in value)
            object.__setattr__(self, name, checked)

    def payload(self) -> bytes:
        values: list[float] = []
        for name, _kind, count in self._SPEC:
            v = getattr(self, name)
            values.extend(v if count > 1 else (v,))
        return struct.pack("<" + self.LAYOUT, *values)

    @classmethod
    def from_payload(cls, payload: bytes, seq: int) -> Message:
        values = struct.unpack("<" + cls.LAYOUT, payload)
        kwargs, i = {}, 0
        for name, _kind, count in cls._SPEC:
            kwargs[name] = values[i] if count == 1 else tuple(values[i : i + count])
            i += count
        return cls(**kwargs, seq=seq)


# --- host -> MCU ---------------------------------------------------------------------


@dataclass(frozen=True)
class Heartbeat(Message):
    """Keeps the watchdog fed while no other command is due. ACKed."""

    TYPE: ClassVar[int] = 0x01


@dataclass(frozen=True)
class Velocity(Message):
    """Body velocity to hold until the next command: mm/s, mm/s, rad/s. ACKed.

    Replaces any move under way. The MCU ramps to it within its acceleration limits.
    """

    TYPE: ClassVar[int] = 0x02
    LAYOUT: ClassVar[str] = "fff"
    _SPEC: ClassVar[tuple] = (("vx", "f", 1), ("vy", "f", 1), ("omega", "f", 1))
    vx: float = 0.0
    vy: float = 0.0
    omega: float = 0.0


@dataclass(frozen=True)
class Move(Message):
    """Relative move in the body frame at its start: forward mm, left mm, yaw rad. ACKed.

    The MCU translates first (a straight line to (forward, left), heading held),
    then rotates in place by ``yaw``, closing both on encoder odometry; it reports
    completion with a STATUS whose ``move_seq`` is this frame's seq and whose state
    is IDLE.
    """

    TYPE: ClassVar[int] = 0x03
    LAYOUT: ClassVar[str] = "fff"
    _SPEC: ClassVar[tuple] = (("forward_mm", "f", 1), ("left_mm", "f", 1), ("yaw", "f", 1))
    forward_mm: float = 0.0
    left_mm: float = 0.0
    yaw: float = 0.0


@dataclass(frozen=True)
class Stop(Message):
    """Ramp the wheels to zero at the deceleration limit; cancels a move. ACKed."""

    TYPE: ClassVar[int] = 0x04


@dataclass(frozen=True)
class ClearFault(Message):
    """Clear latched faults. ACKed, or NACKed FAULT_PERSISTS while a cause remains."""

    TYPE: ClassVar[int] = 0x05


@dataclass(frozen=True)
class SetLimits(Message):
    """Motion limits for the MCU's ramps (mm/s, mm/s², rad/s, rad/s², wheel rad/s). ACKed.

    The MCU clamps each to its own hard limits.
    """

    TYPE: ClassVar[int] = 0x06
    LAYOUT: ClassVar[str] = "fffff"
    _SPEC: ClassVar[tuple] = (
        ("max_speed_mm_s", "f", 1),
        ("max_accel_mm_s2", "f", 1),
        ("max_yaw_rate", "f", 1),
        ("max_yaw_accel", "f", 1),
        ("max_wheel_speed", "f", 1),
    )
    max_speed_mm_s: float = 0.0
    max_accel_mm_s2: float = 0.0
    max_yaw_rate: float = 0.0
    max_yaw_accel: float = 0.0
    max_wheel_speed: float = 0.0


@dataclass(frozen=True)
class SimStep(Message):
    """SIMULATION ONLY: advance the virtual MCU's simulated time by ``dt_us``.

    The virtual MCU runs its control loop for that long, sends every report that
    falls due, and only then ACKs — so a simulated run is lockstep and
    deterministic. Real firmware NACKs it (UNSUPPORTED). It does not feed the
    watchdog.
    """

    TYPE: ClassVar[int] = 0x3F
    LAYOUT: ClassVar[str] = "I"
    _SPEC: ClassVar[tuple] = (("dt_us", _U32, 1),)
    dt_us: int = 0


class Freshness(enum.Enum):
    """What a command's seq makes it, against the last fresh command (docs/protocol.md section 5)."""

    FRESH = "fresh"  #: newer than the last: execute, remember, feed the watchdog
    REPEAT = "repeat"  #: the very frame again (a retry): answer again, do not execute
    CONFLICT = "conflict"  #: the last seq with other content: refuse (NACK SEQUENCE)
    STALE = "stale"  #: older than the last: refuse (NACK SEQUENCE)


def freshness(last: Message | None, msg: Message) -> Freshness:
    """Classify ``msg`` against ``last``, the last command accepted as fresh (None: none yet).

    Sequence numbers are u16 and wrap: ``msg`` is newer when (seq - last seq) mod 65536 is in
    [1, 32767]. The STOP exception (always executed) is the caller's, not this function's.
    """
    if last is None:
        return Freshness.FRESH
    d = (msg.seq - last.seq) & 0xFFFF
    if d == 0:
        return Freshness.REPEAT if msg == last else Freshness.CONFLICT
    return Freshness.FRESH if d < 0x8000 else Freshness.STALE


# --- MCU -> host ---------------------------------------------------------------------


@dataclass(frozen=True)
class Ack(Message):
    """The command ``ack_seq`` of type ``ack_type`` was received intact and accepted."""

    TYPE: ClassVar[int] = 0x40
    LAYOUT: ClassVar[str] = "HB"
    _SPEC: ClassVar[tuple] = (("ack_seq", _U16, 1), ("ack_type", (0, 255), 1))
    ack_seq: int = 0
    ack_type: int = 0


@dataclass(frozen=True)
class Nack(Message):
    """The command was received intact but refused, for ``reason`` (:class:`NackReason`)."""

    TYPE: ClassVar[int] = 0x41
    LAYOUT: ClassVar[str] = "HBB"
    _SPEC: ClassVar[tuple] = (("nack_seq", _U16, 1), ("nack_type", (0, 255), 1), ("reason", (0, 255), 1))
    nack_seq: int = 0
    nack_type: int = 0
    reason: int = 0


@dataclass(frozen=True)
class Odometry(Message):
    """Encoder report, every 10 ms: MCU time (µs, u32, wraps), cumulative encoder
    counts (i32, wraps) and measured wheel speeds (rad/s), in wheel order FL, FR,
    RL, RR, positive when the wheel rolls the robot forward."""

    TYPE: ClassVar[int] = 0x42
    LAYOUT: ClassVar[str] = "I4i4f"
    _SPEC: ClassVar[tuple] = (("t_us", _U32, 1), ("counts", _I32, 4), ("wheel_speed", "f", 4))
    t_us: int = 0
    counts: tuple = (0, 0, 0, 0)
    wheel_speed: tuple = (0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Status(Message):
    """State report, every 100 ms and at once on any change: MCU time (µs),
    :class:`MotorState`, latched :class:`Fault` bits, and the seq of the last MOVE
    accepted (IDLE with that seq = that move is done)."""

    TYPE: ClassVar[int] = 0x43
    LAYOUT: ClassVar[str] = "IBHH"
    _SPEC: ClassVar[tuple] = (("t_us", _U32, 1), ("state", (0, 255), 1), ("faults", _U16, 1), ("move_seq", _U16, 1))
    t_us: int = 0
    state: int = 0
    faults: int = 0
    move_seq: int = 0


@dataclass(frozen=True)
class Battery(Message):
    """Battery report, every second: MCU time (µs), voltage (V), current drawn (A)."""

    TYPE: ClassVar[int] = 0x44
    LAYOUT: ClassVar[str] = "Iff"
    _SPEC: ClassVar[tuple] = (("t_us", _U32, 1), ("voltage_v", "f", 1), ("current_a", "f", 1))
    t_us: int = 0
    voltage_v: float = 0.0
    current_a: float = 0.0


@dataclass(frozen=True)
class UnknownMessage(Message):
    """An intact frame (CRC and version good) of a type this side does not know.

    Returned so that the MCU can NACK it (UNKNOWN_TYPE); never acted on.
    """

    type_byte: int = 0
    data: bytes = b""

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "type_byte", _int(self.type_byte, "UnknownMessage.type_byte", 0, 255))
        if self.type_byte in _TYPES:
            raise ValueError(f"type 0x{self.type_byte:02X} is a known type")
        data = bytes(self.data)
        if len(data) > MAX_PAYLOAD:
            raise ValueError(f"UnknownMessage.data longer than {MAX_PAYLOAD} bytes")
        object.__setattr__(self, "data", data)

    def payload(self) -> bytes:
        return self.data


HOST_TO_MCU = (Heartbeat, Velocity, Move, Stop, ClearFault, SetLimits, SimStep)
MCU_TO_HOST = (Ack, Nack, Odometry, Status, Battery)
_TYPES: dict[int, type[Message]] = {cls.TYPE: cls for cls in HOST_TO_MCU + MCU_TO_HOST}
_SIZES = {t: struct.calcsize("<" + cls.LAYOUT) for t, cls in _TYPES.items()}
assert max(_SIZES.values()) <= MAX_PAYLOAD


def encode(message: Message) -> bytes:
    """One complete frame on the wire: 0x00 + COBS(header + payload + CRC) + 0x00."""
    type_byte = message.type_byte if isinstance(message, UnknownMessage) else message.TYPE
    body = struct.pack("<BBH", PROTOCOL_VERSION, type_byte, message.seq) + message.payload()
    body += struct.pack("<I", frame_crc(body))
    return b"\x00" + cobs.encode(body) + b"\x00"


@dataclass
class DecoderStats:
    """Counts of what a :class:`Decoder` dropped, by reason (and what it kept)."""

    frames: int = 0  #: frames accepted
    cobs_errors: int = 0  #: not valid COBS
    short: int = 0  #: too short to hold a header and CRC
    crc_errors: int = 0  #: CRC mismatch
    version_errors: int = 0  #: another protocol version
    length_errors: int = 0  #: payload length wrong for its type
    value_errors: int = 0  #: a field out of range (e.g. a NaN float)
    overflows: int = 0  #: no delimiter within MAX_ENCODED_FRAME bytes

    @property
    def dropped(self) -> int:
        return (
            self.cobs_errors
            + self.short
            + self.crc_errors
            + self.version_errors
            + self.length_errors
            + self.value_errors
            + self.overflows
        )


@dataclass
class Decoder:
    """Turns a byte stream into messages. ``feed`` never raises and never returns a
    message from a corrupt frame; see :class:`DecoderStats` for what was dropped."""

    stats: DecoderStats = field(default_factory=DecoderStats)
    _buffer: bytearray = field(default_factory=bytearray, repr=False)
    _overflowed: bool = field(default=False, repr=False)

    def feed(self, data: bytes) -> list[Message]:
        out: list[Message] = []
        self._buffer.extend(data)
        while True:
            end = self._buffer.find(0)
            if end < 0:
                if len(self._buffer) > MAX_ENCODED_FRAME:
                    # No delimiter where one must be: drop what we hold and the
                    # rest of this frame, up to the next delimiter.
                    if not self._overflowed:
                        self.stats.overflows += 1
                    self._overflowed = True
                    self._buffer.clear()
                return out
            chunk = bytes(self._buffer[:end])
            del self._buffer[: end + 1]
            if self._overflowed:
                self._overflowed = False
                continue
            if chunk:
                message = self._decode_frame(chunk)
                if message is not None:
                    out.append(message)

    def _decode_frame(self, chunk: bytes) -> Message | None:
        if len(chunk) > MAX_ENCODED_FRAME:
            self.stats.overflows += 1
            return None
        try:
            body = cobs.decode(chunk)
        except Exception:  # noqa: BLE001 - line noise must never crash the decoder: cobs.DecodeError or any other
            self.stats.cobs_errors += 1
            return None
        if len(body) < HEADER_SIZE + CRC_SIZE:
            self.stats.short += 1
            return None
        (crc,) = struct.unpack_from("<I", body, len(body) - CRC_SIZE)
        if frame_crc(body[:-CRC_SIZE]) != crc:
            self.stats.crc_errors += 1
            return None
        version, type_byte, seq = struct.unpack_from("<BBH", body, 0)
        if version != PROTOCOL_VERSION:
            self.stats.version_errors += 1
            return None
        payload = body[HEADER_SIZE:-CRC_SIZE]
        cls = _TYPES.get(type_byte)
        message: Message
        try:
            if cls is None:
                message = UnknownMessage(type_byte=type_byte, data=payload, seq=seq)
            elif len(payload) != _SIZES[type_byte]:
                self.stats.length_errors += 1
                return None
            else:
                message = cls.from_payload(payload, seq)
        except (ValueError, struct.error):
            self.stats.value_errors += 1
            return None
        self.stats.frames += 1
        return message

    def reset(self) -> None:
        """Forget a partial frame (e.g. after reopening the port)."""
        self._buffer.clear()
        self._overflowed = False
