"""seamtrack.vision: pixels to measurements. Never imports seamtrack.sim.

The entry point is :func:`measure` (one image plus the calibrated sensor head
-> a :class:`Measurement`); the stages it runs are importable on their own:
:mod:`~seamtrack.vision.stripes`, :mod:`~seamtrack.vision.profile`,
:mod:`~seamtrack.vision.seam`, :mod:`~seamtrack.vision.ambient`.
"""

from seamtrack.vision.fusion import FusedReading, RawReading, fuse_readings
from seamtrack.vision.measure import CASES, Crossing, Measurement, SeamLine, StripeLog, Timing, measure
from seamtrack.vision.seam import EdgeBreak

__all__ = ["measure", "Measurement", "SeamLine", "Crossing", "StripeLog", "Timing", "CASES", "EdgeBreak",
           "RawReading", "FusedReading", "fuse_readings"]
