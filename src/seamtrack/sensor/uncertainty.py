"""A calibrated head's parameter uncertainties, as its head file's ``[uncertainty]`` table gives them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["HeadUncertainty"]


@dataclass(frozen=True)
class HeadUncertainty:
    """One standard deviation of each named parameter, and optionally their covariance.

    Names are those of the head file's fields (``camera.fx``, ``camera.dist[0]``,
    ``mount.x_mm``, ``mount.yaw_deg``, ``laser.a.tilt_deg``, ...), in the units
    of those fields.
    """

    std: tuple[tuple[str, float], ...] = ()
    names: tuple[str, ...] = ()
    covariance: tuple[tuple[float, ...], ...] = ()

    def __post_init__(self) -> None:
        for name, value in self.std:
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"uncertainty of {name} must be a non-negative number, got {value!r}")
        n = len(self.names)
        if self.covariance and (len(self.covariance) != n or any(len(r) != n for r in self.covariance)):
            raise ValueError(f"the covariance must be {n} x {n} (one row and column per name)")

    def as_dict(self) -> dict[str, float]:
        return dict(self.std)

    def matrix(self) -> np.ndarray:
        return np.array(self.covariance, dtype=float).reshape(len(self.names), len(self.names))
