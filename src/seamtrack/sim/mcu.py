"""A virtual motor controller: the STM32 firmware emulated on a pseudo-terminal.

:class:`Firmware` is the firmware's logic, sans I/O: it takes decoded
messages and elapsed time, and returns the messages to send. It runs the
same control loop as the simulated base (:class:`~seamtrack.sim.slip_base.DriveTrain`:
motion controller, PWM, first-order motors, encoders) over a
:class:`~seamtrack.sim.slip_base.SlipPlant`, plus what the link needs:
acknowledgements, the sequence rule (retries answered once, stale and
conflicting frames refused, a STOP always executed), periodic reports, the watchdog and
latched faults — docs/protocol.md is its specification.

:class:`VirtualMcu` puts it on a pty (``os.openpty``) served by a thread, so
a :class:`~seamtrack.robot.serial_base.SerialBase` talks to it through the real
serial code. Two clocks:

- ``lockstep`` — simulated time advances only on SIM_STEP (simulation-only
  message); a run is deterministic for a seed.
- ``realtime`` — simulated time follows the wall clock, like real hardware;
  SIM_STEP is refused. For trying the link by hand (``seamtrack mcu``).
"""

from __future__ import annotations

import errno
import math
import os
import select
import threading
import time
import tty
from dataclasses import dataclass

import numpy as np

from seamtrack.robot.mecanum import MotionLimits, Twist
from seamtrack.robot.protocol import (
    HOST_TO_MCU,
    Ack,
    Battery,
    ClearFault,
    Decoder,
    Fault,
    Freshness,
    Heartbeat,
    Message,
    MotorState,
    Move,
    Nack,
    NackReason,
    Odometry,
    SetLimits,
    SimStep,
    Status,
    Stop,
    UnknownMessage,
    Velocity,
    encode,
    freshness,
)
from seamtrack.sim.slip_base import DriveTrain, SlipPlant

__all__ = ["Firmware", "VirtualMcu", "ReportPeriods"]

_MAX_MOVE_MM = 10_000.0
_MAX_MOVE_RAD = 4.0 * math.pi


@dataclass(frozen=True)
class ReportPeriods:
    """How often the firmware reports, seconds (docs/protocol.md, "Reports")."""

    odometry_s: float = 0.01
    status_s: float = 0.1
    battery_s: float = 1.0


def _wrap_i32(c: int) -> int:
    return ((int(c) + (1 << 31)) % (1 << 32)) - (1 << 31)


class Firmware:
    """The motor controller's behaviour, sans I/O.

    Parameters
    ----------
    plant : the simulated robot it drives.
    lockstep : whether SIM_STEP is honoured (simulated clock) or refused.
    step_s : control-loop period.
    """

    def __init__(
        self, plant: SlipPlant, *, lockstep: bool, step_s: float = 0.005, reports: ReportPeriods = ReportPeriods()
    ) -> None:
        self.plant = plant
        self.config = plant.config
        self.lockstep = lockstep
        self.step_s = step_s
        self.reports = reports
        self.drivetrain = DriveTrain(plant)
        self.hard_limits = plant.config.limits
        self.watchdog_s = plant.config.link.watchdog_s
        self.t_us = 0
        self.faults = Fault.NONE
        self.persistent = Fault.NONE  # injected causes that block CLEAR_FAULT
        self.move_seq = 0
        self._tx_seq = 0
        self._silence_s = 0.0
        self._last_cmd: Message | None = None  # the last fresh command (its seq and content)
        self.sequence_refusals = 0
        self._last_reply: list[Message] = []
        self._last_status: tuple | None = None
        self._next_report = {"odometry": 0, "status": 0, "battery": 0}
        self.frames_handled = 0

    # --- state ---
    @property
    def state(self) -> MotorState:
        if self.faults:
            return MotorState.FAULT
        return MotorState.MOVING if self.drivetrain.busy else MotorState.IDLE

    @property
    def wheel_speeds(self) -> np.ndarray:
        return self.drivetrain.motors.speed.copy()

    def _seq(self) -> int:
        self._tx_seq = (self._tx_seq + 1) & 0xFFFF
        return self._tx_seq

    def _status(self) -> Status:
        self._last_status = (self.state, int(self.faults), self.move_seq)
        return Status(
            t_us=self.t_us & 0xFFFFFFFF,
            state=int(self.state),
            faults=int(self.faults),
            move_seq=self.move_seq,
            seq=self._seq(),
        )

    def _status_if_changed(self) -> list[Message]:
        if self._last_status != (self.state, int(self.faults), self.move_seq):
            return [self._status()]
        return []

    def _odometry(self) -> Odometry:
        counts = tuple(_wrap_i32(c) for c in self.plant.encoder_counts())
        return Odometry(
            t_us=self.t_us & 0xFFFFFFFF,
            counts=counts,
            wheel_speed=tuple(float(w) for w in self.drivetrain.motors.speed),
            seq=self._seq(),
        )

    def _battery(self) -> Battery:
        current = 0.3 + 0.08 * float(np.sum(np.abs(self.drivetrain.duty))) * 10.0
        return Battery(
            t_us=self.t_us & 0xFFFFFFFF, voltage_v=self.plant.battery_v(), current_a=current, seq=self._seq()
        )

    def trip(self, fault: Fault, *, persistent: bool = False) -> None:
        """Latch a fault and stop the wheels at once (also the test hook for injected faults)."""
        self.faults |= fault
        if persistent:
            self.persistent |= fault
        self.drivetrain.halt()

    def remove_cause(self, fault: Fault) -> None:
        """Test hook: the cause of an injected fault went away (CLEAR_FAULT may now succeed)."""
        self.persistent &= ~fault

    # --- messages ---
    def receive(self, msg: Message) -> list[Message]:
        """Handle one decoded message; return what to send back, in order."""
        self.frames_handled += 1
        if isinstance(msg, UnknownMessage):
            return [Nack(nack_seq=msg.seq, nack_type=msg.type_byte, reason=NackReason.UNKNOWN_TYPE, seq=self._seq())]
        if not isinstance(msg, HOST_TO_MCU):
            return []  # our own kind of message (a loopback, a second MCU): not a command
        # The sequence rule (docs/protocol.md section 5): only a fresh command is executed,
        # remembered and feeds the watchdog; a STOP is executed whatever its seq.
        kind = freshness(self._last_cmd, msg)
        if kind is Freshness.REPEAT and not isinstance(msg, Stop):
            # A retry of what we just executed (our ACK was lost): answer again, do not act again.
            return [r for r in self._last_reply if isinstance(r, (Ack, Nack))]
        if kind in (Freshness.CONFLICT, Freshness.STALE) and not isinstance(msg, Stop):
            self.sequence_refusals += 1
            return [self._nack(msg, NackReason.SEQUENCE)]
        out = self._execute(msg)
        if kind is Freshness.FRESH:
            if not isinstance(msg, SimStep):
                self._silence_s = 0.0  # a fresh command or heartbeat feeds the watchdog
            self._last_cmd, self._last_reply = msg, out
        return out

    def _ack(self, msg: Message) -> Ack:
        return Ack(ack_seq=msg.seq, ack_type=msg.TYPE, seq=self._seq())

    def _nack(self, msg: Message, reason: NackReason) -> Nack:
        return Nack(nack_seq=msg.seq, nack_type=msg.TYPE, reason=int(reason), seq=self._seq())

    def _execute(self, msg: Message) -> list[Message]:
        ctl = self.drivetrain.controller
        if isinstance(msg, Heartbeat):
            return [self._status(), self._ack(msg)]
        if isinstance(msg, Stop):
            ctl.stop()
            return self._status_if_changed() + [self._ack(msg)]
        if isinstance(msg, SimStep):
            if not self.lockstep:
                return [self._nack(msg, NackReason.UNSUPPORTED)]
            return self.advance(msg.dt_us / 1e6) + [self._ack(msg)]
        if isinstance(msg, ClearFault):
            if self.persistent or self.plant.fault:
                return [self._nack(msg, NackReason.FAULT_PERSISTS)]
            self.faults = Fault.NONE
            return self._status_if_changed() + [self._ack(msg)]
        if isinstance(msg, SetLimits):
            values = (msg.max_speed_mm_s, msg.max_accel_mm_s2, msg.max_yaw_rate, msg.max_yaw_accel, msg.max_wheel_speed)
            if not all(v > 0 for v in values):
                return [self._nack(msg, NackReason.BAD_VALUE)]
            h = self.hard_limits
            ctl.set_limits(
                MotionLimits(
                    min(values[0], h.max_speed_mm_s),
                    min(values[1], h.max_accel_mm_s2),
                    min(values[2], h.max_yaw_rate),
                    min(values[3], h.max_yaw_accel),
                    min(values[4], h.max_wheel_speed),
                )
            )
            return [self._ack(msg)]
        # motion commands
        if self.faults:
            return [self._nack(msg, NackReason.FAULTED)]
        if isinstance(msg, Velocity):
            ctl.set_velocity(Twist(msg.vx, msg.vy, msg.omega))
        elif isinstance(msg, Move):
            if abs(msg.forward_mm) > _MAX_MOVE_MM or abs(msg.left_mm) > _MAX_MOVE_MM or abs(msg.yaw) > _MAX_MOVE_RAD:
                return [self._nack(msg, NackReason.BAD_VALUE)]
            self.drivetrain.move(msg.forward_mm, msg.left_mm, msg.yaw)
            self.move_seq = msg.seq
        return self._status_if_changed() + [self._ack(msg)]

    # --- time ---
    def advance(self, dt_s: float) -> list[Message]:
        """Run the control loop for ``dt_s`` (whole steps); return the reports that fell due."""
        out: list[Message] = []
        step_us = round(self.step_s * 1e6)
        end_us = self.t_us + round(dt_s * 1e6)
        periods = {
            "odometry": self.reports.odometry_s,
            "status": self.reports.status_s,
            "battery": self.reports.battery_s,
        }
        while self.t_us + step_us <= end_us:
            self.drivetrain.step(self.step_s)
            self.t_us += step_us
            self._silence_s += self.step_s
            if self.plant.fault and not self.faults & Fault.SIM_EDGE:
                self.trip(Fault.SIM_EDGE)
            if self._silence_s > self.watchdog_s and self.state is MotorState.MOVING:
                self.trip(Fault.WATCHDOG)
            out += self._status_if_changed()
            for name, make in (("odometry", self._odometry), ("status", self._status), ("battery", self._battery)):
                if self.t_us >= self._next_report[name]:
                    out.append(make())
                    self._next_report[name] = self.t_us + round(periods[name] * 1e6)
        return out


class VirtualMcu:
    """The firmware on a pseudo-terminal, served by a thread.

    Connect a :class:`~seamtrack.robot.serial_base.SerialBase` to :attr:`device`.
    Use as a context manager (starts the thread) or call :meth:`start` / :meth:`close`.

    Parameters
    ----------
    plant : the simulated robot (its ``true_pose`` is the ground truth).
    clock : ``"lockstep"`` or ``"realtime"`` (see the module docstring).
    """

    def __init__(
        self,
        plant: SlipPlant,
        *,
        clock: str = "lockstep",
        step_s: float = 0.005,
        reports: ReportPeriods = ReportPeriods(),
    ) -> None:
        if clock not in ("lockstep", "realtime"):
            raise ValueError(f"clock must be 'lockstep' or 'realtime', got {clock!r}")
        self.clock = clock
        self.firmware = Firmware(plant, lockstep=clock == "lockstep", step_s=step_s, reports=reports)
        self.plant = plant
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)  # no echo, no line editing, 8-bit clean
        tty.setraw(self._master)
        os.set_blocking(self._master, False)
        self.device = os.ttyname(self._slave)
        self._decoder = Decoder()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.muted = False  # test hook: a hung MCU that reads but never answers
        #: observer hook (tests, benchmarks): called on the MCU's thread with (monotonic time the
        #: bytes were read, message) for every frame decoded, before the firmware handles it
        self.on_receive = None
        self.bytes_dropped = 0

    @property
    def decoder_stats(self):
        return self._decoder.stats

    def start(self) -> VirtualMcu:
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name=f"virtual-mcu {self.device}", daemon=True)
            self._thread.start()
        return self

    def __enter__(self) -> VirtualMcu:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Stop the thread and close the pty (the host then sees a dead port)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass
        self._master = self._slave = -1

    def locked(self):
        """Hold this while poking the firmware from another thread (tests)."""
        return self._lock

    # --- the thread ---
    def _write(self, data: bytes) -> None:
        view = memoryview(data)
        deadline = time.monotonic() + 1.0
        while view:
            try:
                n = os.write(self._master, view)
                view = view[n:]
            except BlockingIOError:
                if self.clock == "realtime" or time.monotonic() > deadline:
                    # A UART does not wait for a listener: the bytes are lost.
                    self.bytes_dropped += len(view)
                    return
                select.select([], [self._master], [], 0.05)

    def _send(self, messages: list[Message]) -> None:
        if messages and not self.muted:
            self._write(b"".join(encode(m) for m in messages))

    def _run(self) -> None:
        fw = self.firmware
        next_tick = time.monotonic()
        while not self._stop.is_set():
            timeout = 0.05 if self.clock == "lockstep" else max(0.0, next_tick - time.monotonic())
            try:
                ready, _, _ = select.select([self._master], [], [], timeout)
                data = os.read(self._master, 4096) if ready else b""
                t_read = time.monotonic()
            except BlockingIOError:
                data = b""
            except OSError as exc:
                if exc.errno in (errno.EIO, errno.EBADF):
                    time.sleep(0.01)
                    continue
                raise
            out: list[Message] = []
            with self._lock:
                for msg in self._decoder.feed(data):
                    if self.on_receive is not None:
                        self.on_receive(t_read, msg)
                    out += fw.receive(msg)
                if self.clock == "realtime":
                    now = time.monotonic()
                    while next_tick <= now:
                        out += fw.advance(fw.step_s)
                        next_tick += fw.step_s
                    if now - next_tick > 1.0:  # fell far behind (suspended): do not try to catch up
                        next_tick = now
            self._send(out)
