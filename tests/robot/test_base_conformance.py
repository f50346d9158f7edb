"""One behaviour, two bases: the simulated and the serial base pass the public checker
(seamtrack.checks.check_base, as Gymnasium's check_env), check by check."""

import pytest

from seamtrack.checks import BASE_CHECKS, BaseTolerances, ConformanceError, check_base
from seamtrack.robot.config import load_robot_config
from seamtrack.robot.serial_base import LinkMode, SerialBase
from seamtrack.sim.mcu import VirtualMcu
from seamtrack.sim.slip_base import SlipBase, SlipPlant

CFG = load_robot_config()
# A move closes on encoder odometry within the motion controller's tolerance (0.25 mm,
# 0.002 rad) plus one encoder count (0.19 mm of rolling); the battery between cut-off and full.
TOL = BaseTolerances(
    pos_mm=0.25 + CFG.mm_per_count,
    yaw=0.002 + CFG.mm_per_count / CFG.geometry.k_mm,
    battery_v=(CFG.battery_cutoff_v, CFG.battery_full_v),
)


class _SerialOnVirtualMcu(SerialBase):
    """A SerialBase talking to its own virtual MCU over a pseudo-terminal; closing it closes both."""

    def __init__(self) -> None:
        self.mcu = VirtualMcu(SlipPlant(CFG, profile="ideal")).start()
        super().__init__(self.mcu.device, CFG, mode=LinkMode.LOCKSTEP)

    def close(self) -> None:
        super().close()
        self.mcu.close()


BACKENDS = {"slip": lambda: SlipBase(CFG, profile="ideal"), "serial": _SerialOnVirtualMcu}

pytestmark = pytest.mark.timeout(30)


@pytest.mark.parametrize("check", list(BASE_CHECKS))
@pytest.mark.parametrize("backend", list(BACKENDS))
def test_base_passes_the_conformance_check(backend: str, check: str):
    assert check_base(BACKENDS[backend], TOL, only=[check]) == [check]


class _ForgetfulBase(SlipBase):
    """A broken backend: it reports a move started but never moves."""

    def move(self, forward_mm: float, left_mm: float, yaw: float) -> None:
        super().move(0.0, 0.0, 0.0)


def test_the_checker_fails_a_base_that_does_not_move():
    with pytest.raises(ConformanceError, match="forward_move"):
        check_base(lambda: _ForgetfulBase(CFG, profile="ideal"), TOL, only=["forward_move_ends_where_commanded"])
