"""Uncertainty of every gap and flush reading (the budget: docs/uncertainty.md).

Pure functions over numbers and arrays: the Type A components come from the
vision's own fits (:class:`~seamtrack.messages.CrossingQuality`), the Type B
ones from the head's calibration uncertainties (:mod:`.calibration`) and the
declared edge break's tolerance; :mod:`.budget` combines them and picks the
coverage factor from the budget's distribution.
"""

from seamtrack.uncertainty.budget import Component, ReadingUncertainty, combine, coverage_factor
from seamtrack.uncertainty.calibration import CalibrationSensitivity, calibration_sensitivity, perturbed_head
from seamtrack.uncertainty.readings import attach_uncertainty, crossing_uncertainty, fused_uncertainty

__all__ = [
    "Component",
    "ReadingUncertainty",
    "combine",
    "coverage_factor",
    "CalibrationSensitivity",
    "calibration_sensitivity",
    "perturbed_head",
    "attach_uncertainty",
    "crossing_uncertainty",
    "fused_uncertainty",
]
