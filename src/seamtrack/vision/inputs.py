"""What :func:`~seamtrack.vision.measure` is given, checked; and what a frame with no
stripe in it shows instead.

A frame or a setting the vision cannot read is refused with a TypeError or
ValueError that says what is wrong, never measured into a made-up result.
"""

from __future__ import annotations

import math

import numpy as np

from seamtrack.sensor.checks import window_problems
from seamtrack.sensor.model import SensorHead
from seamtrack.vision.crossings import MAX_BREAK_MM

__all__ = ["check_image", "check_window", "why_no_laser"]


def check_image(image: object, head: SensorHead) -> np.ndarray:
    """The frame as a plain (H, W) array, or a TypeError/ValueError that says what is wrong.

    A masked array is refused unless nothing in it is masked (the vision has no notion of
    missing pixels: it would read the values under the mask); an ``np.matrix`` is read as its
    array; pixel values above the head's bit depth are refused (a camera set to another depth
    than the head file says, or a frame scaled to 16 bits: measuring it would be wrong by that
    scale, silently)."""
    if not isinstance(head, SensorHead):
        raise TypeError(f"head must be a SensorHead (the calibrated sensor head), got {type(head).__name__}")
    if not isinstance(image, np.ndarray):
        raise TypeError(f"image must be a numpy array of shape (H, W), got {type(image).__name__}")
    if isinstance(image, np.ma.MaskedArray):
        if np.ma.getmaskarray(image).any():
            raise ValueError(
                "image is a masked array with masked pixels: the vision cannot leave pixels out; "
                "pass a plain array (image.filled(0) to blacken them)"
            )
        image = np.ma.getdata(image)
    if type(image) is not np.ndarray:  # np.matrix and other subclasses: their plain array
        image = np.asarray(image).view(np.ndarray)
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.ndim != 2:
        raise ValueError(f"image must be a single-channel (H, W) array, got shape {image.shape}")
    if image.dtype not in (np.uint8, np.uint16):
        raise TypeError(f"image dtype must be uint8 or uint16 (camera pixels), got {image.dtype}")
    cam = head.camera
    if image.shape != (cam.height, cam.width):
        raise ValueError(f"image shape {image.shape} does not match the sensor's camera ({cam.height}, {cam.width})")
    if image.dtype == np.uint16 and cam.max_value < 65535:
        top = int(image.max())
        if top > cam.max_value:
            raise ValueError(
                f"image has pixel values up to {top}, above the head's {cam.bit_depth}-bit camera "
                f"(at most {cam.max_value}): the camera's bit depth is not the head file's, or the "
                "frame was scaled"
            )
    return image


def check_window(head: SensorHead, z_min_mm: float, z_max_mm: float, min_gap_mm: float) -> None:
    """ValueError, saying which and why, for a height window or narrowest gap that cannot be."""
    for name, v in (("z_min_mm", z_min_mm), ("z_max_mm", z_max_mm), ("min_gap_mm", min_gap_mm)):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
            raise ValueError(f"{name} must be a finite number, got {v!r}")
    if not z_min_mm <= 0.0 <= z_max_mm or not z_max_mm > z_min_mm:
        raise ValueError(
            f"the height window z_min_mm..z_max_mm ({z_min_mm:g}..{z_max_mm:g}) must hold the "
            "nominal skin (z = 0) with z_min_mm < z_max_mm"
        )
    if not 0.0 < min_gap_mm < MAX_BREAK_MM:
        raise ValueError(f"min_gap_mm must be above 0 and below {MAX_BREAK_MM:g} mm, got {min_gap_mm!r}")
    problems = window_problems(head, float(z_min_mm), float(z_max_mm), None)
    if problems:
        raise ValueError(
            f"the height window {z_min_mm:g}..{z_max_mm:g} mm cannot be searched with this head: {problems[0]}"
        )


def why_no_laser(image: np.ndarray, max_value: int) -> str:
    sub = image[::4, ::4]
    if np.mean(sub >= max_value) > 0.5:
        return "image saturated: no laser stripe can be told from the background"
    if np.median(sub) < 0.01 * max_value and sub.max() < 0.04 * max_value:
        return "image dark: no laser stripe and no ambient light"
    return "no laser stripe found in the bands where the calibration puts them"
