"""Camera frames from image files, with the header read and checked before any pixel is decoded.

A compressed image can declare far more pixels than its file holds (a 1.5 MB
PNG declaring 40 000 x 40 000: a "decompression bomb"); decoding it first and
checking after costs the memory the header asks for (1.6 GB) or an OpenCV
traceback. Here the header is read first — the PNG IHDR chunk directly (width,
height, bit depth, colour type: 33 bytes), other formats through Pillow's
lazy open, which reads only their header — and an image larger than a camera
frame can be, or not of the size expected, is refused before OpenCV decodes it.
"""

from __future__ import annotations

import io
import struct
import warnings
import zlib
from dataclasses import dataclass

import numpy as np

__all__ = ["ImageHeader", "ImageFileError", "read_header", "decode_frame", "MAX_FRAME_PIXELS"]

#: The largest frame a file may declare: 64 Mpx (the largest industrial area-scan sensors are
#: about 150 Mpx, but a seam-tracking head's region of interest is well under a megapixel;
#: 64 Mpx of 16-bit pixels is 128 MB).
MAX_FRAME_PIXELS = 1 << 26

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_PNG_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}  # colour type -> samples a pixel (3: palette index)


class ImageFileError(ValueError):
    """The file is not a camera frame that can be read; the message (one line) says why."""


@dataclass(frozen=True)
class ImageHeader:
    """What an image file declares, before it is decoded."""

    format: str  # "PNG", "TIFF", "JPEG", ... (Pillow's names)
    width: int
    height: int
    channels: int  # samples a pixel (1: grey; a palette image counts 1)
    bit_depth: int | None  # bits a sample (PNG: from the header; others: None where the header does not say)

    @property
    def pixels(self) -> int:
        return self.width * self.height


def _png_header(data: bytes) -> ImageHeader:
    # signature (8), chunk length (4) = 13, b"IHDR", width, height (big-endian u32), bit depth,
    # colour type, compression, filter, interlace, then the chunk's CRC-32
    if len(data) < 33:
        raise ImageFileError("a PNG file cut short in its header")
    length, kind = struct.unpack(">I4s", data[8:16])
    if kind != b"IHDR" or length != 13:
        raise ImageFileError("a PNG file whose first chunk is not a valid IHDR")
    width, height, depth, colour = struct.unpack(">IIBB", data[16:26])
    (crc,) = struct.unpack(">I", data[29:33])
    if zlib.crc32(data[12:29]) != crc:
        raise ImageFileError("a PNG file whose header fails its checksum")
    if colour not in _PNG_CHANNELS or depth not in (1, 2, 4, 8, 16) or width == 0 or height == 0:
        raise ImageFileError(
            f"a PNG header that is not valid ({width}x{height}, bit depth {depth}, colour type {colour})"
        )
    return ImageHeader("PNG", width, height, _PNG_CHANNELS[colour], depth)


def read_header(data: bytes) -> ImageHeader:
    """The header of an image file's bytes (no pixel decoded); :class:`ImageFileError` if none."""
    if data.startswith(_PNG_SIGNATURE):
        return _png_header(data)
    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():
            # Pillow warns (and above twice its limit raises) on large sizes at open; the size
            # is judged here, against a camera frame's, so its own check is not wanted
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(io.BytesIO(data)) as im:  # lazy: reads the header only
                width, height = im.size
                channels = len(im.getbands())
                fmt = im.format or "?"
    except Image.DecompressionBombError:
        raise ImageFileError(
            "the file declares an image of hundreds of megapixels, more than a camera frame can be: not decoded"
        ) from None
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as exc:
        raise ImageFileError(f"not an image file that can be read ({exc})") from None
    return ImageHeader(fmt, int(width), int(height), int(channels), None)


def decode_frame(
    data: bytes, *, max_pixels: int = MAX_FRAME_PIXELS, shape: tuple[int, int] | None = None
) -> np.ndarray:
    """Decode an image file's bytes into raw pixel values, after checking its header.

    Parameters
    ----------
    data : bytes
        The whole file.
    max_pixels : int
        The most pixels the header may declare.
    shape : (H, W), optional
        The size the frame must have (the head's camera): anything else is refused before decoding.

    Returns
    -------
    ndarray, shape (H, W) or (H, W, C), uint8 or uint16
        As OpenCV decodes it (``IMREAD_UNCHANGED``: no scaling, no colour conversion).
    """
    import cv2

    if not data:
        raise ImageFileError("an empty file")
    head = read_header(data)
    if head.pixels > max_pixels:
        raise ImageFileError(
            f"the file declares a {head.width}x{head.height} image ({head.pixels / 1e6:.0f} Mpx), "
            f"more than a camera frame can be ({max_pixels / 1e6:.0f} Mpx): not decoded"
        )
    if shape is not None and (head.height, head.width) != tuple(shape):
        raise ImageFileError(f"a {head.width}x{head.height} image, but the head's camera is {shape[1]}x{shape[0]}")
    try:
        img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    except cv2.error as exc:
        raise ImageFileError(f"OpenCV cannot decode it ({str(exc).strip().splitlines()[-1]})") from None
    if img is None:
        raise ImageFileError("not an image file OpenCV can decode")
    if img.shape[:2] != (head.height, head.width):  # the header lied, or was read wrong: trust neither
        raise ImageFileError(
            f"decoded as {img.shape[1]}x{img.shape[0]}, but its header says {head.width}x{head.height}"
        )
    return img
