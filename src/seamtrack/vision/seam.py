"""Old import path of the crossing detection and the edge-break part model.

The names moved to :mod:`seamtrack.vision.crossings` (where a stripe falls
into a gap) and :mod:`seamtrack.vision.edge_break` (the part's declared edge
finish); this module re-exports them so that code written against it keeps
working. New code imports from those modules (or ``EdgeBreak`` from
:mod:`seamtrack.vision`).
"""

from seamtrack.vision.crossings import DARK_FRACTION, CrossingQuality, StripeCrossing, find_crossings, gap_across
from seamtrack.vision.edge_break import SHARP, EdgeBreak

__all__ = ["CrossingQuality", "StripeCrossing", "EdgeBreak", "SHARP", "find_crossings", "gap_across", "DARK_FRACTION"]
