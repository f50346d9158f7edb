"""A study spec the tests start from (and break one key at a time)."""

import pytest

GOOD = """
name = "t"
world = "paper-sawtooth"
tolerances = "default"
trials = 3
[operators]
vary = "calibration"
draws = [1, 2, 3]
[[station]]
name = "A"
corner = 0
after_mm = 100
[[station]]
name = "B"
corner = 1
after_mm = 175
[[station]]
name = "C"
s_mm = 2500
"""


@pytest.fixture
def good_spec() -> str:
    return GOOD
