"""The virtual MCU (seamtrack.sim.mcu): firmware behaviour, over a real pty where the link matters."""

import time

import numpy as np
import pytest
import serial

from seamtrack.robot import protocol as P
from seamtrack.robot.config import load_robot_config
from seamtrack.sim.mcu import Firmware, VirtualMcu
from seamtrack.sim.slip_base import SlipPlant

CFG = load_robot_config()
WATCHDOG = CFG.link.watchdog_s


class Host:
    """A bare host on the pty: frames in and out, no SerialBase logic."""

    def __init__(self, device):
        self.port = serial.serial_for_url(device, baudrate=921600, timeout=0.01)
        self.decoder = P.Decoder()
        self.seq = 0
        self.received: list[P.Message] = []

    def send(self, msg, raw: bytes | None = None):
        self.seq += 1
        from dataclasses import replace

        msg = replace(msg, seq=self.seq)
        self.port.write(raw if raw is not None else P.encode(msg))
        return msg

    def request(self, msg, timeout_s=2.0):
        """Send and collect everything until its ACK/NACK."""
        msg = self.send(msg)
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            for m in self.decoder.feed(self.port.read(self.port.in_waiting or 1)):
                self.received.append(m)
                if isinstance(m, (P.Ack, P.Nack)) and getattr(m, "ack_seq", getattr(m, "nack_seq", None)) == msg.seq:
                    return m
        raise AssertionError(f"no answer to {msg}")

    def last_status(self) -> P.Status:
        return [m for m in self.received if isinstance(m, P.Status)][-1]

    def close(self):
        self.port.close()


@pytest.fixture
def lockstep_host():
    with VirtualMcu(SlipPlant(CFG, profile="ideal")) as mcu:
        h = Host(mcu.device)
        yield h, mcu
        h.close()


pytestmark = pytest.mark.timeout(20)


def _step(host, seconds, chunk=0.01, heartbeat_every=None):
    t = 0.0
    while t < seconds - 1e-9:
        if heartbeat_every and round(t / chunk) % round(heartbeat_every / chunk) == 0:
            host.request(P.Heartbeat())
        host.request(P.SimStep(dt_us=round(chunk * 1e6)))
        t += chunk


def test_silence_longer_than_the_watchdog_stops_the_wheels(lockstep_host):
    host, mcu = lockstep_host
    host.request(P.Velocity(vx=100.0))
    _step(host, 0.2)  # well inside the watchdog: moving
    assert np.any(mcu.firmware.wheel_speeds != 0)
    _step(host, WATCHDOG)  # now 0.45 s of silence
    assert not mcu.firmware.wheel_speeds.any()
    st = host.last_status()
    assert st.state == P.MotorState.FAULT and st.faults & P.Fault.WATCHDOG


def test_heartbeats_keep_the_watchdog_quiet(lockstep_host):
    host, mcu = lockstep_host
    host.request(P.Velocity(vx=100.0))
    _step(host, 4 * WATCHDOG, heartbeat_every=0.1)
    assert not mcu.firmware.faults
    assert np.any(mcu.firmware.wheel_speeds != 0)


def test_the_watchdog_does_not_trip_while_idle(lockstep_host):
    host, mcu = lockstep_host
    _step(host, 2 * WATCHDOG)
    assert not mcu.firmware.faults


def test_a_faulted_mcu_refuses_motion_until_cleared(lockstep_host):
    host, mcu = lockstep_host
    host.request(P.Velocity(vx=100.0))
    _step(host, 2 * WATCHDOG)
    nack = host.request(P.Velocity(vx=50.0))
    assert isinstance(nack, P.Nack) and nack.reason == P.NackReason.FAULTED
    assert isinstance(host.request(P.ClearFault()), P.Ack)
    assert isinstance(host.request(P.Velocity(vx=50.0)), P.Ack)


@pytest.mark.timeout(10)
def test_silence_stops_the_wheels_in_real_time_too():
    with VirtualMcu(SlipPlant(CFG, profile="ideal"), clock="realtime") as mcu:
        host = Host(mcu.device)
        try:
            host.request(P.Velocity(vx=100.0))
            time.sleep(0.1)
            with mcu.locked():
                assert np.any(mcu.firmware.wheel_speeds != 0)
            time.sleep(WATCHDOG + 0.1)
            with mcu.locked():
                assert not mcu.firmware.wheel_speeds.any()
                assert mcu.firmware.faults & P.Fault.WATCHDOG
        finally:
            host.close()


def test_a_corrupt_command_is_never_acted_on(lockstep_host):
    host, mcu = lockstep_host
    frame = bytearray(P.encode(P.Velocity(vx=100.0, seq=host.seq + 1)))
    frame[8] ^= 0x10
    host.send(P.Velocity(vx=100.0), raw=bytes(frame))
    _step(host, 0.1)
    assert not mcu.firmware.wheel_speeds.any()
    assert mcu.decoder_stats.dropped >= 1
    assert not any(isinstance(m, P.Ack) and m.ack_type == P.Velocity.TYPE for m in host.received)


def test_an_unknown_type_is_nacked(lockstep_host):
    host, _ = lockstep_host
    reply = host.request(P.UnknownMessage(type_byte=0x30, data=b"\x01"))
    assert isinstance(reply, P.Nack) and reply.reason == P.NackReason.UNKNOWN_TYPE


def test_reports_arrive_at_their_documented_rates(lockstep_host):
    host, _ = lockstep_host
    _step(host, 1.0, chunk=0.05)
    count = lambda cls: sum(isinstance(m, cls) for m in host.received)  # noqa: E731
    assert count(P.Odometry) == pytest.approx(100, abs=1)  # every 10 ms
    assert count(P.Status) >= 10  # every 100 ms (and on change)
    assert count(P.Battery) == pytest.approx(1, abs=1)  # every second


# --- firmware logic, sans I/O ---


def _firmware(lockstep=True):
    return Firmware(SlipPlant(CFG, profile="ideal"), lockstep=lockstep)


def test_a_retried_move_is_executed_once():
    fw = _firmware()
    move = P.Move(forward_mm=100.0, seq=7)
    first = fw.receive(move)
    fw.advance(0.1)
    again = fw.receive(move)  # the host did not see our ACK and sent it again
    assert [type(m) for m in again] == [P.Ack]
    assert again[0].ack_seq == 7 and any(isinstance(m, P.Ack) for m in first)
    for i in range(100):  # 10 s, heartbeats every 100 ms keep the watchdog fed
        fw.receive(P.Heartbeat(seq=100 + i))
        fw.advance(0.1)
    assert fw.drivetrain.encoder_pose.x == pytest.approx(100.0, abs=0.25 + CFG.mm_per_count)


def test_a_retried_sim_step_advances_time_once():
    fw = _firmware()
    step = P.SimStep(dt_us=20_000, seq=3)
    fw.receive(step)
    fw.receive(step)
    assert fw.t_us == 20_000


def test_a_real_time_mcu_refuses_sim_step():
    fw = _firmware(lockstep=False)
    (reply,) = fw.receive(P.SimStep(dt_us=1000, seq=1))
    assert isinstance(reply, P.Nack) and reply.reason == P.NackReason.UNSUPPORTED
    assert fw.t_us == 0


def test_set_limits_cannot_exceed_the_hard_limits():
    fw = _firmware()
    fw.receive(
        P.SetLimits(
            max_speed_mm_s=1e6, max_accel_mm_s2=1e6, max_yaw_rate=1e3, max_yaw_accel=1e3, max_wheel_speed=1e3, seq=1
        )
    )
    assert fw.drivetrain.controller.limits == CFG.limits


def test_an_absurd_move_is_refused():
    fw = _firmware()
    (reply,) = fw.receive(P.Move(forward_mm=1e6, seq=1))
    assert isinstance(reply, P.Nack) and reply.reason == P.NackReason.BAD_VALUE


# --- the sequence rule (docs/protocol.md section 5; issue 11 item 15) ---


def _fed(fw, seconds, first_seq):
    """Let ``seconds`` pass with a fresh HEARTBEAT every 100 ms (the ramp to rest takes 0.5 s,
    longer than the watchdog: the host keeps feeding it, as docs/protocol.md section 7 says)."""
    for i in range(round(seconds / 0.1)):
        fw.receive(P.Heartbeat(seq=(first_seq + i) & 0xFFFF))
        fw.advance(0.1)


def test_a_new_payload_under_the_last_seq_is_refused_not_acknowledged():
    """Old code: a VELOCITY 0 with the seq of the last VELOCITY 100 was ACKed and not executed."""
    fw = _firmware()
    fw.receive(P.Velocity(vx=100.0, seq=5))
    fw.advance(0.2)
    replies = fw.receive(P.Velocity(vx=0.0, seq=5))
    assert [type(m) for m in replies] == [P.Nack] and replies[0].reason == P.NackReason.SEQUENCE
    assert fw.sequence_refusals == 1


def test_a_frame_re_sent_forever_does_not_feed_the_watchdog():
    """Old code: the same VELOCITY frame re-sent every 100 ms kept the robot driving for ever."""
    fw = _firmware()
    frame = P.Velocity(vx=100.0, seq=9)
    fw.receive(frame)
    for _ in range(10):  # 1 s of repeats, each well inside the watchdog time of the last
        fw.advance(0.1)
        fw.receive(frame)
    assert fw.faults & P.Fault.WATCHDOG and not fw.wheel_speeds.any()


def test_an_older_velocity_replayed_after_a_stop_does_not_run_again():
    fw = _firmware()
    go = P.Velocity(vx=100.0, seq=20)
    fw.receive(go)
    fw.advance(0.2)
    fw.receive(P.Stop(seq=21))
    _fed(fw, 1.0, 22)  # ramped to rest
    assert fw.state == P.MotorState.IDLE
    x0 = fw.drivetrain.encoder_pose.x
    (reply,) = fw.receive(go)  # the old frame again, e.g. a late retry
    assert isinstance(reply, P.Nack) and reply.reason == P.NackReason.SEQUENCE
    _fed(fw, 0.2, 100)
    # executed, it would have driven about 6 mm in 0.2 s (300 mm/s² ramp); at rest, not one count
    assert fw.state == P.MotorState.IDLE and abs(fw.drivetrain.encoder_pose.x - x0) < CFG.mm_per_count


@pytest.mark.parametrize("stop_seq", [30, 29, 30 - 0x4000], ids=["same-seq", "older", "far-older"])
def test_a_stop_is_executed_whatever_its_seq(stop_seq):
    fw = _firmware()
    fw.receive(P.Velocity(vx=100.0, seq=30))
    fw.advance(0.2)
    replies = fw.receive(P.Stop(seq=stop_seq & 0xFFFF))
    assert any(isinstance(m, P.Ack) and m.ack_type == P.Stop.TYPE for m in replies)
    _fed(fw, 1.0, 31)
    assert fw.state == P.MotorState.IDLE and not fw.faults


def test_a_repeated_stop_is_still_a_stop():
    fw = _firmware()
    stop = P.Stop(seq=40)
    fw.receive(stop)
    fw.receive(P.Velocity(vx=100.0, seq=41))
    fw.advance(0.2)
    fw.receive(stop)  # an old STOP frame again: it stops
    _fed(fw, 1.0, 42)
    assert fw.state == P.MotorState.IDLE and not fw.faults


def test_sequence_numbers_wrap():
    fw = _firmware()
    fw.receive(P.Velocity(vx=50.0, seq=0xFFFF))
    (ack,) = [m for m in fw.receive(P.Velocity(vx=60.0, seq=0)) if isinstance(m, (P.Ack, P.Nack))]
    assert isinstance(ack, P.Ack)
