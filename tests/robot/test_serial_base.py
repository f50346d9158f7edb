"""SerialBase over a real pty against the virtual MCU: opening, errors, faults, lockstep determinism."""

import math
import os
import time
import tty

import pytest

from seamtrack.geometry import Pose2
from seamtrack.robot.base import BaseState, LinkError, MotionFault
from seamtrack.robot.config import load_robot_config
from seamtrack.robot.protocol import Fault
from seamtrack.robot.serial_base import LinkMode, SerialBase
from seamtrack.sim.mcu import VirtualMcu
from seamtrack.sim.slip_base import SlipPlant

CFG = load_robot_config()
# Opening gives up after (retries + 1) * ack timeout: 4 * 50 ms on hardware,
# 4 * 250 ms in lockstep. A test that hangs would hit its timeout mark instead.
HW_GIVE_UP_S = (CFG.link.retries + 1) * CFG.link.ack_timeout_s


@pytest.fixture
def lockstep():
    plant = SlipPlant(CFG, profile="ideal")
    with VirtualMcu(plant, clock="lockstep") as mcu:
        base = SerialBase(mcu.device, CFG, mode=LinkMode.LOCKSTEP)
        yield base, mcu
        base.close()


@pytest.mark.timeout(5)
def test_a_missing_device_is_a_clear_error():
    with pytest.raises(LinkError, match=r"cannot open the motor-controller port '/dev/does-not-exist'"):
        SerialBase("/dev/does-not-exist", CFG, mode=LinkMode.HARDWARE)


@pytest.mark.timeout(5)
def test_a_bad_url_is_a_clear_error():
    with pytest.raises(LinkError, match="cannot open.*bogus://x"):
        SerialBase("bogus://x", CFG, mode=LinkMode.HARDWARE)


def test_the_mode_must_be_named():
    with pytest.raises(ValueError, match="mode must be one of hardware, lockstep"):
        SerialBase("loop://", CFG, mode="auto")


@pytest.mark.timeout(5)
def test_a_port_with_nothing_behind_it_fails_fast_not_hangs():
    master, slave = os.openpty()
    tty.setraw(slave)
    try:
        t0 = time.monotonic()
        with pytest.raises(LinkError, match="no motor controller answers"):
            SerialBase(os.ttyname(slave), CFG, mode=LinkMode.HARDWARE)
        assert time.monotonic() - t0 < HW_GIVE_UP_S + 0.5
    finally:
        os.close(slave)
        os.close(master)


@pytest.mark.timeout(5)
def test_a_loopback_port_is_not_mistaken_for_a_motor_controller():
    # loop:// echoes our own frames back: none of them is an ACK
    with pytest.raises(LinkError, match="no motor controller answers"):
        SerialBase("loop://", CFG, mode=LinkMode.HARDWARE)


@pytest.mark.timeout(10)
def test_a_lockstep_mcu_refuses_a_hardware_mode_host():
    with VirtualMcu(SlipPlant(CFG, profile="ideal"), clock="lockstep") as mcu:
        with pytest.raises(LinkError, match="lockstep simulation.*LinkMode.LOCKSTEP"):
            SerialBase(mcu.device, CFG, mode=LinkMode.HARDWARE)


@pytest.mark.timeout(10)
def test_an_mcu_that_dies_mid_run_gives_a_clear_error(lockstep):
    base, mcu = lockstep
    base.drive(50.0, 0.0, 0.0)
    base.wait(0.1)
    mcu.close()
    with pytest.raises(LinkError, match="link .* is down|no acknowledgement"):
        base.wait(0.1)
    assert base.status().state is BaseState.FAULT


@pytest.mark.timeout(10)
def test_an_mcu_that_stops_answering_gives_a_clear_error(lockstep):
    base, mcu = lockstep
    mcu.muted = True
    with pytest.raises(LinkError, match=r"no acknowledgement of SIMSTEP .* after 4 tries"):
        base.wait(0.05)


@pytest.mark.timeout(10)
def test_a_hardware_host_notices_silence_without_sending_anything():
    with VirtualMcu(SlipPlant(CFG, profile="ideal"), clock="realtime") as mcu:
        with SerialBase(mcu.device, CFG, mode=LinkMode.HARDWARE) as base:
            mcu.muted = True
            t0 = time.monotonic()
            with pytest.raises(LinkError, match="no frame from the motor controller"):
                base.wait(3.0)
            # reply_timeout (0.5 s) plus one heartbeat period of slack
            assert time.monotonic() - t0 < CFG.link.reply_timeout_s + 0.5


@pytest.mark.timeout(10)
def test_an_mcu_fault_is_raised_with_its_name_and_stops_motion(lockstep):
    base, mcu = lockstep
    base.drive(80.0, 0.0, 0.0)
    base.wait(0.2)
    with mcu.locked():
        mcu.firmware.trip(Fault.OVERCURRENT, persistent=True)
    with pytest.raises(MotionFault, match="OVERCURRENT"):
        base.wait(0.05)
    assert base.status().state is BaseState.FAULT
    assert not mcu.firmware.wheel_speeds.any()
    with pytest.raises(MotionFault, match="OVERCURRENT"):
        base.drive(10.0, 0.0, 0.0)


@pytest.mark.timeout(10)
def test_a_fault_clears_only_once_its_cause_is_gone(lockstep):
    base, mcu = lockstep
    with mcu.locked():
        mcu.firmware.trip(Fault.STALL, persistent=True)
    with pytest.raises(MotionFault, match="STALL"):
        base.wait(0.02)
    with pytest.raises(MotionFault, match="keeps its fault"):
        base.clear_fault()
    with mcu.locked():
        mcu.firmware.remove_cause(Fault.STALL)
    base.clear_fault()
    base.move(20.0, 0.0, 0.0)
    assert base.wait_until_idle(5.0)


@pytest.mark.timeout(10)
def test_odometry_reaches_the_host_through_the_encoder_reports(lockstep):
    base, mcu = lockstep
    base.move(0.0, 100.0, 0.0)
    assert base.wait_until_idle(10.0)
    odo = base.odometry()
    # closes on encoder distance within the move tolerance (0.25 mm) plus one count (0.19 mm)
    assert (odo.pose.x, odo.pose.y) == pytest.approx((0.0, 100.0), abs=0.25 + CFG.mm_per_count)
    assert odo.t_s == pytest.approx(base.now_s(), abs=0.011)  # reports every 10 ms
    assert odo.cov[1, 1] > 0


@pytest.mark.timeout(30)
def test_lockstep_runs_are_deterministic_for_a_seed():
    def run():
        plant = SlipPlant(CFG, profile="realistic", seed=11, start_pose=Pose2(100.0, 50.0, 0.3))
        with VirtualMcu(plant) as mcu, SerialBase(mcu.device, CFG, mode=LinkMode.LOCKSTEP) as base:
            base.move(200.0, 0.0, 0.0)
            base.wait_until_idle(10.0)
            base.drive(60.0, 30.0, 0.2)
            base.wait(0.7)
            base.move(0.0, 0.0, math.pi / 2)
            base.wait_until_idle(10.0)
            return plant.true_pose, base.odometry().pose, base.now_s()

    assert run() == run()


@pytest.mark.timeout(10)
def test_the_watchdog_is_fed_through_long_waits(lockstep):
    # wait() longer than the watchdog while driving: heartbeats go out in simulated time
    base, mcu = lockstep
    base.drive(50.0, 0.0, 0.0)
    base.wait(3 * CFG.link.watchdog_s)
    assert base.status().state is BaseState.MOVING
    assert not mcu.firmware.faults


@pytest.mark.timeout(10)
def test_odometry_time_survives_the_mcu_clock_wrapping(lockstep):
    base, mcu = lockstep
    with mcu.locked():
        mcu.firmware.t_us = (1 << 32) - 30_000  # 30 ms before the u32 wraps
    base.wait(0.1)
    t0 = base.odometry().t_s
    base.wait(0.1)
    assert base.odometry().t_s - t0 == pytest.approx(0.1, abs=0.011)


# --- stopping and closing (issue 11 items 1, 14, 15) ---


def _tap(mcu):
    seen: list[tuple[float, object]] = []
    mcu.on_receive = lambda t, m: seen.append((t, m))
    return seen


@pytest.mark.timeout(20)
def test_an_emergency_stop_from_another_thread_reaches_the_mcu_while_the_mission_thread_steps(lockstep):
    """The mission's thread is inside wait() (exchanging SIM_STEPs) when another thread (here the
    MCU's own, at its 20th SIM_STEP: deterministic) asks for the stop: the STOP goes out at
    once, no motion command follows it, motion is refused after it, the wheels come to rest."""
    from seamtrack.robot.base import Halted
    from seamtrack.robot.protocol import SimStep, Stop, Velocity

    base, mcu = lockstep
    seen: list[tuple[int, object]] = []
    steps = {"n": 0}

    def tap(t, m):
        seen.append(m)
        if isinstance(m, SimStep):
            steps["n"] += 1
            if steps["n"] == 20:
                base.emergency_stop()

    mcu.on_receive = tap
    base.drive(100.0, 0.0, 0.0)
    base.wait(1.0)  # 100 SIM_STEPs; the STOP lands after the 20th
    kinds = [type(m) for m in seen]
    assert Stop in kinds, "no STOP reached the MCU"
    assert Velocity not in kinds[kinds.index(Stop) :]
    assert kinds.index(Stop) < len(kinds) - 50  # it went out while wait() was still stepping
    with pytest.raises(Halted):
        base.drive(50.0, 0.0, 0.0)
    with pytest.raises(Halted):
        base.move(10.0, 0.0, 0.0)
    base.wait(1.0)  # the ramp to rest (0.5 s), fed by heartbeats
    assert base.status().state is BaseState.IDLE and not mcu.firmware.faults


@pytest.mark.timeout(20)
def test_an_emergency_stop_is_written_while_the_mission_thread_is_blocked_in_hardware_mode():
    import threading

    from seamtrack.robot.protocol import Stop

    with VirtualMcu(SlipPlant(CFG, profile="ideal"), clock="realtime") as mcu:
        seen = _tap(mcu)
        with SerialBase(mcu.device, CFG, mode=LinkMode.HARDWARE) as base:
            base.drive(100.0, 0.0, 0.0)
            t_asked = []
            timer = threading.Timer(0.2, lambda: (t_asked.append(time.monotonic()), base.emergency_stop()))
            timer.start()
            base.wait(1.0)  # blocked here all along
            timer.join()
            stops = [t for t, m in seen if isinstance(m, Stop) and t >= t_asked[0]]
            assert stops and stops[0] < t_asked[0] + 1.0  # long before this wait() returned
            assert base.halted


@pytest.mark.timeout(20)
def test_closing_waits_for_the_ramp_so_the_watchdog_does_not_trip():
    """Old code: close() sent STOP and went silent while the MCU still ramped down; 250 ms later
    the watchdog braked and latched a fault, after every run on the robot's code path."""
    with VirtualMcu(SlipPlant(CFG, profile="ideal"), clock="realtime") as mcu:
        base = SerialBase(mcu.device, CFG, mode=LinkMode.HARDWARE)
        base.drive(CFG.limits.max_speed_mm_s, 0.0, 0.0)
        base.wait(0.6)  # at full speed: the ramp to rest takes max_speed / max_accel = 0.5 s
        base.close()
        time.sleep(CFG.link.watchdog_s + 0.5)  # what the watchdog would need to trip after a silent close
        with mcu.locked():
            assert not mcu.firmware.faults, mcu.firmware.faults
            assert mcu.firmware.state is not None and not mcu.firmware.drivetrain.busy


@pytest.mark.timeout(20)
def test_a_lockstep_close_leaves_the_robot_at_rest():
    plant = SlipPlant(CFG, profile="ideal")
    with VirtualMcu(plant, clock="lockstep") as mcu:
        base = SerialBase(mcu.device, CFG, mode=LinkMode.LOCKSTEP)
        base.drive(CFG.limits.max_speed_mm_s, 0.0, 0.0)
        base.wait(0.6)
        base.close()
        with mcu.locked():
            assert not mcu.firmware.drivetrain.busy and not mcu.firmware.faults


@pytest.mark.timeout(20)
def test_a_host_opens_even_when_the_mcu_remembers_a_later_seq_from_a_previous_session():
    from seamtrack.robot.protocol import Heartbeat

    with VirtualMcu(SlipPlant(CFG, profile="ideal"), clock="lockstep") as mcu:
        for last in (2, 40_000, 0x8001):
            with mcu.locked():  # a previous host's last command was `last`
                mcu.firmware._last_cmd = None
                mcu.firmware.receive(Heartbeat(seq=last))
            with SerialBase(mcu.device, CFG, mode=LinkMode.LOCKSTEP) as base:
                base.move(10.0, 0.0, 0.0)
                assert base.wait_until_idle(5.0)
