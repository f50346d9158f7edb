"""The messages that cross the layers: what vision hands control, what control
hands the base, and what the simulator knows to be true.

Every layer may import this package; it imports only :mod:`seamtrack.geometry`
and numpy. No layer reads another's output by ``getattr``: the fields are
these types' fields.

- :mod:`~seamtrack.messages.measurement` — vision's answer to one picture:
  :class:`Measurement`, its :class:`SeamLine` s, their :class:`Crossing` s
  (with a :class:`CrossingQuality`), the :class:`Corner` s it located.
- :mod:`~seamtrack.messages.commands` — control's answer to one picture:
  a :class:`Decision` of :class:`Move` s (relative moves) or a body velocity
  (:class:`Twist`, also called :data:`Drive` when it is a command to hold).
- :mod:`~seamtrack.messages.truth` — simulation only: the :class:`Truth` of
  one capture (the true pose, the true case, the seams each stripe crosses).
"""

from seamtrack.messages.commands import Action, Decision, Drive, Move, SeamAhead, Twist
from seamtrack.messages.measurement import (
    CASES,
    Case,
    Corner,
    Crossing,
    CrossingQuality,
    Measurement,
    SeamHint,
    SeamLine,
    StripeLog,
    Timing,
    TracedLine,
)
from seamtrack.messages.truth import Truth, TruthCrossing, TruthSeam

__all__ = [
    "Measurement",
    "SeamLine",
    "SeamHint",
    "Crossing",
    "CrossingQuality",
    "Corner",
    "StripeLog",
    "Timing",
    "TracedLine",
    "CASES",
    "Case",
    "Decision",
    "SeamAhead",
    "Move",
    "Twist",
    "Drive",
    "Action",
    "Truth",
    "TruthSeam",
    "TruthCrossing",
]
