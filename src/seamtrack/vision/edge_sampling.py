"""How far a half-level crossing on a sampled edge can be off: the pixels' phase.

An edge of the image (a groove's wall in the ambient light) is the skin's step
blurred by the optics and integrated over each pixel, then read as samples one
pixel apart (bilinear samples along a profile across the line). Where the
profile crosses half way between the panel and the floor is found by linear
interpolation between the two samples beside it; the profile between samples is
not linear, so the crossing is off by an amount that depends on where the edge
falls between the pixels — zero at a pixel's centre and at its boundary, and
largest between. It is the same for every station along a line that runs along
the pixel grid (the robot holding the seam under the camera), so a line's
stations do not average it away, and neither do the frames of one stretch: it is
a systematic error of the reading, evaluated from this model (Type B).

The model: a Gaussian blur of standard deviation ``sigma_px`` (the optics) of a
step, each pixel its box integral, sampled bilinearly at a uniformly random
offset from the pixels; the edge's position uniformly random between the
pixels. Over both, the crossing's error has zero mean and the RMS
:func:`phase_rms_px`. The blur is read from the image itself: the step between
the two samples straddling the crossing, as a fraction of the edge's contrast
(:func:`blur_from_step`: a sharp edge falls most of the way in one sample, a
blurred one a small part), its mean over the same phases. Checked against
frames rendered at sub-pixel offsets in ``tests/vision/test_edge_sampling.py``.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.special import ndtr

__all__ = ["phase_rms_px", "blur_from_step", "crossing_phase_u_px"]

#: The blurs the table spans (px): from a sharp lens's (the pixel's own box
#: dominates) to a soft one; beyond them the nearest end is used.
_SIGMAS_PX = np.array([0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.2, 1.5, 2.0, 2.5])
_PHASES = 24  # edge positions between two pixels
_OFFSETS = 8  # sampling offsets of the profile


def _ramp(x: np.ndarray) -> np.ndarray:
    """x Phi(x) + phi(x): the integral of the normal CDF."""
    out: np.ndarray = x * ndtr(x) + np.exp(-0.5 * x * x) / math.sqrt(2.0 * math.pi)
    return out


@lru_cache(maxsize=1)
def _table() -> tuple[np.ndarray, np.ndarray]:
    """(mean normalised step across the crossing, RMS crossing error px) per blur in
    :data:`_SIGMAS_PX`, over the model's phases and offsets."""
    j = np.arange(-8, 9, dtype=float)
    steps, rms = [], []
    for sig in _SIGMAS_PX:
        errs, qs = [], []
        for phase in np.arange(_PHASES) / _PHASES:
            # each pixel's box integral of a unit step at `phase`, blurred
            v = sig * (_ramp((phase - (j - 0.5)) / sig) - _ramp((phase - (j + 0.5)) / sig))
            for f in np.arange(_OFFSETS) / _OFFSETS:
                s = (1.0 - f) * v[:-1] + f * v[1:]  # bilinear samples at j + f
                k = int(np.max(np.flatnonzero(s >= 0.5)))
                t = (s[k] - 0.5) / (s[k] - s[k + 1])
                errs.append(j[k] + f + t - phase)
                qs.append(s[k] - s[k + 1])
        e = np.asarray(errs)
        steps.append(float(np.mean(qs)))
        rms.append(float(np.sqrt(np.mean((e - e.mean()) ** 2))))
    return np.asarray(steps), np.asarray(rms)


def phase_rms_px(sigma_px: float) -> float:
    """RMS error (px) of a half-level crossing found by linear interpolation on an edge
    blurred by a Gaussian of ``sigma_px``, over the edge's and the samples' phases."""
    _, rms = _table()
    return float(np.interp(sigma_px, _SIGMAS_PX, rms))


def blur_from_step(step: float) -> float:
    """The blur (px) whose mean normalised step across the crossing is ``step`` (the
    difference of the two samples beside it over the edge's contrast)."""
    steps, _ = _table()
    # steps fall as the blur grows: interpolate on the reversed table
    return float(np.interp(step, steps[::-1], _SIGMAS_PX[::-1]))


def crossing_phase_u_px(step: float) -> float:
    """Standard uncertainty (px) of one half-level crossing from the pixels' phase, for
    an edge whose normalised step across the crossing is ``step``; NaN if not finite."""
    if not math.isfinite(step):
        return math.nan
    return phase_rms_px(blur_from_step(step))
