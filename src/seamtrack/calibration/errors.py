"""The one error a calibration raises for a set it cannot use."""

from __future__ import annotations

__all__ = ["CalibrationError"]


class CalibrationError(ValueError):
    """A calibration set (or file) that cannot give a trustworthy result; the message says why."""
