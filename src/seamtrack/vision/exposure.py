"""Exposure control: keep the laser stripe's peak inside the camera's range,
frame to frame, from what the last frame's stripes showed.

Paint runs from dark primer (albedo ~0.1) to gloss white (~0.9): at one
exposure the stripe's peak would go from lost in the noise to saturated.
Saturated peaks lose their centre (a flat top), faint ones their precision
(the centre's noise goes as noise / peak), so the loop aims the stripes'
median peak at :data:`TARGET_FRACTION` of full scale, leaving headroom for
speckle's bright grains (contrast up to 1: the brightest grains are several
times the mean). It changes the exposure first and the laser's power where
the head has it and the exposure has reached a limit; each step at most
doubles or halves (the scene changes slowly; speckle makes one frame's peak
uncertain by some per cent), and nothing changes inside a dead band.

Pure function of numbers: the camera backend (:mod:`seamtrack.camera`)
applies the result.
"""

from __future__ import annotations

import math

__all__ = ["next_exposure", "TARGET_FRACTION"]

TARGET_FRACTION = 0.5  # of full scale: the median peak above the background
_DEAD_BAND = 0.15  # no change while the peak is within +-15 % of the target
_MAX_STEP = 2.0
_CLIPPED = (
    0.2  # more of the stripe's centre pixels at full scale than this: too bright (speckle's bright grains clip a few)
)


def next_exposure(
    level_dn: float,
    *,
    max_value: int,
    exposure_s: float,
    exposure_limits_s: tuple[float, float],
    laser_power: float | None = None,
    power_limits: tuple[float, float] = (0.05, 1.0),
    saturated: bool = False,
    dark: bool = False,
    clipped: float = 0.0,
) -> tuple[float, float | None]:
    """The next frame's (exposure_s, laser_power) from the last frame's stripes.

    Parameters
    ----------
    level_dn : float
        Median peak of the stripes above the background (DN); 0 where none was found.
    max_value : int
        The camera's full scale.
    exposure_s, exposure_limits_s : float, (float, float)
        The exposure now and the range allowed (motion blur bounds the top).
    laser_power, power_limits : float or None, (float, float)
        The laser's relative power now (None: the head cannot set it).
    saturated, dark : bool
        No stripe was found and the frame is saturated / dark (halve / double).
    clipped : float
        Fraction of the stripe's centre pixels at full scale: a clipped peak
        reads low (its top is cut off), so beyond :data:`_CLIPPED` the
        exposure comes down by at least a third, whatever the level says.
    """
    lo, hi = exposure_limits_s
    if not (0 < lo <= hi and exposure_s > 0):
        raise ValueError("exposure limits must be 0 < min <= max and the exposure positive")
    target = TARGET_FRACTION * max_value
    if level_dn > 0:
        gain = target / level_dn
        if clipped > _CLIPPED:
            gain = min(gain, 1.0 / 1.5)
        elif abs(math.log(gain)) < math.log1p(_DEAD_BAND):
            return exposure_s, laser_power
    elif saturated:
        gain = 1.0 / _MAX_STEP
    elif dark:
        gain = _MAX_STEP
    else:
        return exposure_s, laser_power
    gain = min(max(gain, 1.0 / _MAX_STEP), _MAX_STEP)
    new_exp = min(max(exposure_s * gain, lo), hi)
    rest = gain * exposure_s / new_exp  # what the exposure could not do
    if laser_power is not None and abs(math.log(rest)) > 1e-9:
        laser_power = min(max(laser_power * rest, power_limits[0]), power_limits[1])
    return new_exp, laser_power
