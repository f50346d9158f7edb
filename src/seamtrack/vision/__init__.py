"""seamtrack.vision: pixels to measurements. Never imports seamtrack.sim.

The entry point is :func:`measure` (one image plus the calibrated sensor head
-> a :class:`Measurement`); the stages it runs, one module each, are
importable on their own, in the order they run:

- :mod:`~seamtrack.vision.calib` — the stripe bands a head's lasers can fall in;
- :mod:`~seamtrack.vision.stripes` — sub-pixel stripe centres;
- :mod:`~seamtrack.vision.profile` — the centres on their laser sheets (base frame);
- :mod:`~seamtrack.vision.crossings` — where a stripe falls into a gap (with
  :mod:`~seamtrack.vision.break_signal`, the signal its edges are read on);
- :mod:`~seamtrack.vision.lines` — crossings joined into seam lines, and the
  lines the ambient image alone shows;
- :mod:`~seamtrack.vision.ambient_trace` — following a dark gap line through a point;
- :mod:`~seamtrack.vision.ambient_detect` — finding dark lines no stripe crosses;
- :mod:`~seamtrack.vision.corners` — where one line stops and another leaves;
- :mod:`~seamtrack.vision.gate` — the crossing gate, the last stage.

:mod:`~seamtrack.vision.edge_break` is the part model the gap is corrected by;
:mod:`~seamtrack.vision.inputs` checks what ``measure`` is given;
:mod:`~seamtrack.vision.fusion` combines readings along the seam and
:mod:`~seamtrack.vision.exposure` sets the next frame's exposure. The result
types live in :mod:`seamtrack.messages.measurement`.
"""

from seamtrack.vision.edge_break import EdgeBreak
from seamtrack.vision.fusion import FusedReading, RawReading, fuse_readings
from seamtrack.vision.measure import CASES, Crossing, Measurement, SeamLine, StripeLog, Timing, measure

__all__ = [
    "measure",
    "Measurement",
    "SeamLine",
    "Crossing",
    "StripeLog",
    "Timing",
    "CASES",
    "EdgeBreak",
    "RawReading",
    "FusedReading",
    "fuse_readings",
]
