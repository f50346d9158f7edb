"""The serial link to the motor controller, as a :class:`~seamtrack.robot.base.Base`.

The port is chosen by URL or device path (``/dev/ttyTHS1``, a pty such as
``/dev/pts/3``, ``loop://``), through :func:`serial.serial_for_url`. The frames
are those of :mod:`seamtrack.robot.protocol` (docs/protocol.md).

The mode is explicit, never guessed:

- :attr:`LinkMode.HARDWARE` — the MCU runs on its own clock. A background
  thread reads the port, keeps the watchdog fed with heartbeats and watches
  that frames keep coming; ``wait`` sleeps; ``now_s`` is monotonic time.
- :attr:`LinkMode.LOCKSTEP` — the MCU is a simulation (a virtual MCU) whose
  time advances only when told: ``wait(dt)`` sends SIM_STEP frames, with
  heartbeats between them in simulated time, and returns when the MCU has
  acknowledged. No thread; the run is deterministic; ``now_s`` is simulated time.

Opening checks that the other end answers, and that it runs the clock asked
for (a real MCU refuses SIM_STEP; a lockstep one accepts it), so a mission
never talks to the wrong kind of MCU by accident.

Every command is acknowledged; one not acknowledged within
``ack_timeout_s`` is re-sent with the same sequence number (the MCU executes a
repeated seq only once) up to ``retries`` times, then :class:`LinkError` is
raised naming the port, the command and how long it waited. Frames go out in
seq order (the seq is taken and the frame written under one lock), as the
MCU's sequence rule asks (docs/protocol.md section 5).

:meth:`SerialBase.emergency_stop` may be called from any thread while the
mission's thread is inside any other call: it writes a STOP frame to the
port's file descriptor at once, taking no lock the mission's thread may hold,
and refuses every motion command after it. :meth:`SerialBase.close` stops and
keeps the link fed until the wheels are at rest, so that closing never trips
the MCU's watchdog.
"""

from __future__ import annotations

import enum
import itertools
import os
import threading
import time
from dataclasses import replace
from typing import Literal, overload

import numpy as np
import serial

from seamtrack.robot.base import Base, BaseState, BaseStatus, Halted, LinkError, MotionFault, Odometry, check_duration
from seamtrack.robot.config import RobotConfig
from seamtrack.robot.mecanum import Twist, limit_twist
from seamtrack.robot.odometry import DeadReckoner, counts_to_angles
from seamtrack.robot.protocol import (
    Ack,
    Battery,
    ClearFault,
    Decoder,
    Fault,
    Heartbeat,
    Message,
    MotorState,
    Move,
    Nack,
    NackReason,
    SetLimits,
    SimStep,
    Status,
    Stop,
    Velocity,
    encode,
)
from seamtrack.robot.protocol import Odometry as OdometryReport

__all__ = ["LinkMode", "SerialBase", "describe_faults"]


class LinkMode(enum.Enum):
    HARDWARE = "hardware"
    LOCKSTEP = "lockstep"


def describe_faults(faults: int) -> str:
    """``"WATCHDOG|STALL"`` for a fault bit field."""
    names = [str(f.name) for f in Fault if f.value and faults & f.value]
    unknown = faults & ~sum(f.value for f in Fault)
    if unknown:
        names.append(f"0x{unknown:04X}")
    return "|".join(names) or "none"


_STATE = {MotorState.IDLE: BaseState.IDLE, MotorState.MOVING: BaseState.MOVING, MotorState.FAULT: BaseState.FAULT}


class SerialBase(Base):
    """A base behind a serial link to the motor controller.

    Parameters
    ----------
    url : device path or pyserial URL.
    config : the robot (geometry for odometry, limits, link timing).
    mode : :class:`LinkMode` (or its value, ``"hardware"`` / ``"lockstep"``).
    sim_chunk_s : lockstep only: the longest SIM_STEP sent at once (the odometry
        the host sees is at most this old).
    """

    #: The longest :meth:`close` waits for the ramp to rest (the reference robot needs
    #: max_speed / max_accel = 0.5 s).
    close_timeout_s: float = 2.0

    def __init__(self, url: str, config: RobotConfig, *, mode: LinkMode | str, sim_chunk_s: float = 0.01) -> None:
        try:
            self.mode = LinkMode(mode)
        except ValueError:
            raise ValueError(f"mode must be one of {', '.join(m.value for m in LinkMode)}, got {mode!r}") from None
        self.url = url
        self.config = config
        self.limits = config.limits
        self.link = config.link
        # A simulated MCU shares the machine with the mission; give it time.
        self._ack_timeout = (
            self.link.ack_timeout_s if self.mode is LinkMode.HARDWARE else max(self.link.ack_timeout_s, 0.25)
        )
        self._chunk_us = max(1, round(check_duration("sim_chunk_s", sim_chunk_s) * 1e6))
        try:
            self._port = serial.serial_for_url(url, baudrate=self.link.baudrate, timeout=0.005, write_timeout=1.0)
        except (serial.SerialException, ValueError, OSError) as exc:
            raise LinkError(f"cannot open the motor-controller port {url!r}: {exc}") from None
        self._decoder = Decoder()
        self._lock = threading.RLock()
        self._cond = threading.Condition(self._lock)
        self._write_lock = threading.RLock()  # held from taking a seq to writing its frame
        self._counter = itertools.count(1)  # next(...) is atomic: any thread may take a seq
        self._seq = 0
        self._halted = False
        self.emergency_stops = 0
        self._pending: dict[int, Ack | Nack | None] = {}
        self._error = ""
        self._closed = False
        self._status: Status | None = None
        self._battery: Battery | None = None
        self._move_pending: int | None = None
        self._counts: np.ndarray | None = None
        self._raw_counts: np.ndarray | None = None
        self._t0_us: int | None = None
        self._last_t_us = 0
        self._report_us = 0
        self._odom = DeadReckoner(config.geometry, config.odometry)
        self._opened = time.monotonic()
        self._last_rx = self._opened
        self._last_tx = self._opened
        self._sim_us = 0
        self._sim_last_cmd_us = 0
        self._thread: threading.Thread | None = None
        opened = False
        try:
            self._handshake()
            opened = True
        finally:
            if not opened:  # whatever stopped the handshake (a fault, a stop request) goes on up
                self._shutdown()

    # --- opening ---
    def _handshake(self) -> None:
        try:
            for jump in (0x8000, 1, None):
                reply = self._request(Heartbeat(), what="the opening HEARTBEAT", accept_nack=True)
                if not (isinstance(reply, Nack) and reply.reason == NackReason.SEQUENCE):
                    break
                if jump is None:
                    raise LinkError(f"the motor controller on {self.url!r} refuses every sequence number")
                # The MCU remembers a previous session's last seq, and ours looks older or the
                # same (docs/protocol.md section 5): half the circle ahead is fresh (or, from a
                # conflict, the next one is).
                self._counter = itertools.count(self._seq + jump)
        except LinkError as exc:
            raise LinkError(
                f"no motor controller answers on {self.url!r}: {exc} — is it powered, "
                f"connected and at {self.link.baudrate} baud?"
            ) from None
        probe = self._request(SimStep(dt_us=0), accept_nack=True)
        is_sim = isinstance(probe, Ack)
        if self.mode is LinkMode.LOCKSTEP and not is_sim:
            raise LinkError(
                f"the motor controller on {self.url!r} runs in real time (it refused SIM_STEP); "
                "open it with mode=LinkMode.HARDWARE"
            )
        if self.mode is LinkMode.HARDWARE and is_sim:
            raise LinkError(
                f"the motor controller on {self.url!r} is a lockstep simulation (it accepted "
                "SIM_STEP); open it with mode=LinkMode.LOCKSTEP"
            )
        lim = self.limits
        self._request(
            SetLimits(
                max_speed_mm_s=lim.max_speed_mm_s,
                max_accel_mm_s2=lim.max_accel_mm_s2,
                max_yaw_rate=lim.max_yaw_rate,
                max_yaw_accel=lim.max_yaw_accel,
                max_wheel_speed=lim.max_wheel_speed,
            )
        )
        # A watchdog trip latched before we connected is the previous session's
        # link loss, not news: clear it. Any other fault stays for the mission to see.
        if self._status is not None and self._status.faults == Fault.WATCHDOG:
            self._request(ClearFault(), accept_nack=True)
        if self.mode is LinkMode.HARDWARE:
            self._thread = threading.Thread(target=self._service, name=f"serial-base {self.url}", daemon=True)
            self._thread.start()

    # --- the wire ---
    def _write(self, message: Message, *, stamp: bool = False) -> Message:
        """Write one frame; with ``stamp``, give it the next seq first, under the same lock,
        so that frames leave in seq order whichever thread sends them."""
        try:
            with self._write_lock:
                if stamp:
                    message = self._stamp(message)
                self._port.write(encode(message))
                self._last_tx = time.monotonic()
        except (serial.SerialException, OSError) as exc:
            self._fail(f"the link on {self.url!r} is down: writing failed ({exc})")
            raise LinkError(self._error) from None
        return message

    def emergency_stop(self) -> None:
        """Put a STOP on the wire now, from any thread; refuse motion commands from here on.

        Takes no lock: a STOP is executed by the MCU whatever its seq (docs/protocol.md
        section 5), and a frame it cuts into on the wire costs only that frame (its
        delimiters resynchronise the receiver), whose retry the halt then refuses.
        """
        self._halted = True
        self.emergency_stops += 1
        if self._closed:
            return
        data = encode(Stop(seq=next(self._counter) & 0xFFFF))
        try:
            fd = self._port.fileno()
        except (AttributeError, OSError, serial.SerialException, ValueError):
            fd = None
        try:
            if fd is not None:
                os.write(fd, data)
            else:
                self._port.write(data)
        except (OSError, serial.SerialException):
            pass  # the link is gone: the MCU's watchdog stops the wheels

    @property
    def halted(self) -> bool:
        """True after :meth:`emergency_stop`: motion commands are refused."""
        return self._halted

    def _fail(self, text: str) -> None:
        with self._cond:
            if not self._error:
                self._error = text
            self._cond.notify_all()

    def _read_some(self) -> None:
        """Read what the port has (waiting at most the port timeout) and dispatch it."""
        try:
            waiting = self._port.in_waiting
            data = self._port.read(waiting or 1)
        except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
            if not self._closed:
                self._fail(f"the link on {self.url!r} is down: reading failed ({exc})")
            return
        if not data:
            return
        messages = self._decoder.feed(data)
        if not messages:
            return
        with self._cond:
            self._last_rx = time.monotonic()
            for m in messages:
                self._dispatch(m)
            self._cond.notify_all()

    def _dispatch(self, m: Message) -> None:
        if isinstance(m, Ack) and m.ack_seq in self._pending:
            self._pending[m.ack_seq] = m
        elif isinstance(m, Nack) and m.nack_seq in self._pending:
            self._pending[m.nack_seq] = m
        elif isinstance(m, Status):
            self._status = m
            if self._t0_us is None:
                self._t0_us = self._last_t_us = m.t_us
            if self._move_pending is not None and m.move_seq == self._move_pending and m.state != MotorState.MOVING:
                self._move_pending = None
        elif isinstance(m, OdometryReport):
            self._on_odometry(m)
        elif isinstance(m, Battery):
            self._battery = m

    def _on_odometry(self, m: OdometryReport) -> None:
        raw = np.array(m.counts, dtype=np.int64)
        if self._raw_counts is None:
            self._counts = raw.copy()
        else:
            # Counts are i32 and wrap: take the difference modulo 2**32.
            delta = ((raw - self._raw_counts + (1 << 31)) % (1 << 32)) - (1 << 31)
            self._counts = self._counts + delta
        self._raw_counts = raw
        self._odom.update(counts_to_angles(self._counts, self.config.drive.encoder_counts_per_rev))
        if self._t0_us is None:
            self._t0_us = m.t_us
            self._last_t_us = m.t_us
        # MCU time is a u32 of microseconds that wraps every 71.6 min: accumulate differences.
        self._report_us += (m.t_us - self._last_t_us) % (1 << 32)
        self._last_t_us = m.t_us

    def _service(self) -> None:
        """Hardware mode: read continuously, send heartbeats, watch for silence."""
        while not self._closed and not self._error:
            self._read_some()
            now = time.monotonic()
            if now - self._last_rx > self.link.reply_timeout_s:
                self._fail(
                    f"no frame from the motor controller on {self.url!r} for "
                    f"{(now - self._last_rx) * 1000:.0f} ms (link down or MCU hung)"
                )
                break
            if now - self._last_tx >= self.link.heartbeat_s:
                try:
                    self._write(Heartbeat(), stamp=True)
                except LinkError:
                    break

    def _stamp(self, message: Message) -> Message:
        self._seq = next(self._counter) & 0xFFFF
        return replace(message, seq=self._seq)

    def _check_halt(self, message: Message) -> None:
        if self._halted and isinstance(message, (Velocity, Move)):
            raise Halted(f"the serial base on {self.url!r} was stopped on request: motion refused")

    @overload
    def _request(self, message: Message, *, accept_nack: Literal[False] = False, what: str = "") -> Ack: ...

    @overload
    def _request(self, message: Message, *, accept_nack: bool, what: str = "") -> Ack | Nack: ...

    def _request(self, message: Message, *, accept_nack: bool = False, what: str = "") -> Ack | Nack:
        """Send a command and wait for its ACK/NACK, re-sending on silence. A NACK raises unless
        ``accept_nack`` (so without it the reply is always an ACK)."""
        if self._error:
            raise LinkError(self._error)
        self._check_halt(message)
        tries = self.link.retries + 1
        reply: Ack | Nack | None = None
        with self._write_lock:  # seq taken, registered and written in one go: frames leave in seq order
            message = self._stamp(message)
            # Checked again once the seq is taken: an emergency STOP takes its seq after setting
            # the halt, so a motion command numbered after the STOP always sees the halt here,
            # and one numbered before it is stale at the MCU if it arrives after the STOP.
            self._check_halt(message)
            with self._lock:
                self._pending[message.seq] = None
            try:
                self._write(message)
            except LinkError:
                with self._lock:
                    self._pending.pop(message.seq, None)
                raise
        what = what or f"{type(message).__name__.upper()} (seq {message.seq})"
        try:
            for attempt in range(tries):
                if attempt:
                    self._check_halt(message)  # no motion re-sent after a stop request
                    self._write(message)
                reply = self._await(message.seq, time.monotonic() + self._ack_timeout)
                if reply is not None:
                    break
        finally:
            with self._lock:
                self._pending.pop(message.seq, None)
        if isinstance(reply, Nack) and reply.reason == NackReason.SEQUENCE:
            self._check_halt(message)
        if reply is None:
            if self._error:
                raise LinkError(self._error)
            text = (
                f"no acknowledgement of {what} from the motor controller on {self.url!r} after "
                f"{tries} tries over {tries * self._ack_timeout * 1000:.0f} ms"
            )
            self._fail(text)
            raise LinkError(text)
        if isinstance(reply, Nack) and not accept_nack:
            reason = NackReason(reply.reason).name if reply.reason in NackReason._value2member_map_ else reply.reason
            if reply.reason == NackReason.FAULTED:
                raise MotionFault(
                    f"the motor controller refused {what}: it is in fault "
                    f"({describe_faults(self._status.faults if self._status else 0)})"
                )
            raise LinkError(f"the motor controller refused {what}: {reason}")
        return reply

    def _await(self, seq: int, deadline: float) -> Ack | Nack | None:
        if self._thread is not None:
            with self._cond:
                while self._pending.get(seq) is None and not self._error:
                    left = deadline - time.monotonic()
                    if left <= 0:
                        break
                    self._cond.wait(left)
                return self._pending.get(seq)
        while self._pending.get(seq) is None and not self._error:
            if time.monotonic() >= deadline:
                break
            self._read_some()
        return self._pending.get(seq)

    # --- state ---
    def _check(self) -> None:
        if self._closed:
            raise LinkError(f"the serial base on {self.url!r} is closed")
        if self._error:
            raise LinkError(self._error)
        st = self._status
        if st is not None and st.state == MotorState.FAULT:
            raise MotionFault(f"the motor controller on {self.url!r} reports a fault: {describe_faults(st.faults)}")

    def _idle(self) -> bool:
        st = self._status
        return self._move_pending is None and st is not None and st.state == MotorState.IDLE

    # --- Base ---
    def move(self, forward_mm: float, left_mm: float, yaw: float) -> None:
        self._check()
        t = Twist(forward_mm, left_mm, yaw)
        self._sim_last_cmd_us = self._sim_us
        ack = self._request(Move(forward_mm=t.vx, left_mm=t.vy, yaw=t.omega))
        with self._lock:
            self._move_pending = ack.ack_seq
            st = self._status
            if st is not None and st.move_seq == ack.ack_seq and st.state != MotorState.MOVING:
                self._move_pending = None

    def drive(self, vx: float, vy: float, omega: float) -> None:
        self._check()
        t = limit_twist(Twist(vx, vy, omega), self.limits, self.config.geometry)
        self._sim_last_cmd_us = self._sim_us
        self._request(Velocity(vx=t.vx, vy=t.vy, omega=t.omega))
        with self._lock:
            self._move_pending = None

    def stop(self) -> None:
        if self._closed or self._error:
            return
        try:
            self._sim_last_cmd_us = self._sim_us
            self._request(Stop())
        except LinkError:
            pass
        with self._lock:
            self._move_pending = None

    def _step(self, dt_us: int) -> None:
        """Lockstep: advance simulated time by dt_us (heartbeats in between)."""
        hb_us = round(self.link.heartbeat_s * 1e6)
        while dt_us > 0:
            chunk = min(dt_us, self._chunk_us)
            if self._sim_us - self._sim_last_cmd_us >= hb_us:
                self._request(Heartbeat())
                self._sim_last_cmd_us = self._sim_us
            self._request(SimStep(dt_us=chunk))
            self._sim_us += chunk
            dt_us -= chunk
            self._check()

    def wait(self, dt_s: float) -> None:
        dt = check_duration("dt_s", dt_s)
        self._check()
        if self.mode is LinkMode.LOCKSTEP:
            self._step(round(dt * 1e6))
            return
        end = time.monotonic() + dt
        with self._cond:
            while not self._error:
                left = end - time.monotonic()
                if left <= 0:
                    break
                self._cond.wait(left)
        self._check()

    def wait_until_idle(self, timeout_s: float) -> bool:
        timeout = check_duration("timeout_s", timeout_s)
        self._check()
        if self.mode is LinkMode.LOCKSTEP:
            end = self._sim_us + round(timeout * 1e6)
            while not self._idle():
                if self._sim_us >= end:
                    return False
                self._step(min(self._chunk_us, end - self._sim_us))
            return True
        deadline = time.monotonic() + timeout
        with self._cond:
            while not self._idle():
                self._check()
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(min(left, 0.05))
        return True

    def odometry(self) -> Odometry:
        with self._lock:
            if self.mode is LinkMode.LOCKSTEP:
                t = self._report_us / 1e6
            else:
                t = self._last_rx - self._opened
            return Odometry(t, self._odom.pose, self._odom.cov.copy())

    def status(self) -> BaseStatus:
        with self._lock:
            battery = self._battery.voltage_v if self._battery else None
            if self._error:
                return BaseStatus(BaseState.FAULT, self._error, battery)
            st = self._status
            if st is None:
                return BaseStatus(BaseState.FAULT, "no status from the motor controller yet", battery)
            state = _STATE[MotorState(st.state) if st.state in (0, 1, 2) else MotorState.FAULT]
            if state is BaseState.IDLE and self._move_pending is not None:
                state = BaseState.MOVING
            fault = describe_faults(st.faults) if st.faults else ""
            return BaseStatus(state, fault, battery)

    def now_s(self) -> float:
        if self.mode is LinkMode.LOCKSTEP:
            return self._sim_us / 1e6
        return time.monotonic() - self._opened

    def clear_fault(self) -> None:
        if self._error:
            raise LinkError(self._error)
        reply = self._request(ClearFault(), accept_nack=True)
        if isinstance(reply, Nack):
            raise MotionFault(
                f"the motor controller keeps its fault: {describe_faults(self._status.faults if self._status else 0)}"
            )

    @property
    def decoder_stats(self):
        return self._decoder.stats

    def _shutdown(self) -> None:
        self._closed = True
        with self._cond:
            self._cond.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        try:
            self._port.close()
        except OSError:  # the port is gone already (pyserial's SerialException is an OSError)
            pass

    def close(self) -> None:
        """STOP, keep the link fed until the wheels are at rest (at most ``close_timeout_s``),
        then close the port: going silent while the MCU still ramps down would trip its
        watchdog and latch a fault after every session (docs/protocol.md section 7)."""
        if self._closed:
            return
        self.stop()
        try:
            if not self._error:
                self.wait_until_idle(self.close_timeout_s)
        except LinkError:
            pass  # a fault or a dead link: nothing more to wait for
        self._shutdown()
