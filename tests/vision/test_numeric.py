import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from seamtrack.vision.numeric import median


@given(arrays(np.float64, st.integers(1, 60), elements=st.floats(-1e6, 1e6)))
def test_median_is_numpys(x):
    assert median(x) == float(np.median(x))


def test_median_of_nothing_is_nan():
    assert math.isnan(median(np.array([])))
