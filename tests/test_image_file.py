"""Image files: the header is read and checked before a pixel is decoded (issue 11, item 13)."""

from __future__ import annotations

import struct
import zlib

import cv2
import numpy as np
import pytest

from seamtrack.image_file import MAX_FRAME_PIXELS, ImageFileError, decode_frame, read_header


def png_bomb(width: int, height: int, depth: int = 8) -> bytes:
    """A small PNG whose header declares width x height (grey): a decompression bomb's header
    with a little compressed data behind it (the real bombs carry ~1.5 MB of zeros)."""

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    ihdr = struct.pack(">IIBBBBB", width, height, depth, 0, 0, 0, 0)
    idat = zlib.compress(b"\x00" * 200_000, 9)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")


@pytest.fixture
def no_decoding(monkeypatch):
    """Make any decode by OpenCV fail the test: the refusal must come from the header alone."""

    def boom(*a, **k):
        raise AssertionError("OpenCV was asked to decode the image")

    monkeypatch.setattr(cv2, "imdecode", boom)
    monkeypatch.setattr(cv2, "imread", boom)


def test_png_header_gives_size_and_bit_depth_without_decoding(no_decoding):
    h = read_header(png_bomb(40_000, 30_000, 16))
    assert (h.format, h.width, h.height, h.channels, h.bit_depth) == ("PNG", 40_000, 30_000, 1, 16)


@pytest.mark.parametrize("side", [30_000, 40_000])
def test_a_png_header_bomb_is_refused_before_decoding(no_decoding, side):
    with pytest.raises(ImageFileError, match=f"{side}x{side} image .* not decoded"):
        decode_frame(png_bomb(side, side))


def test_other_formats_are_judged_by_their_header_too(no_decoding):
    # a TIFF header declaring 10 000 x 10 000 16-bit (100 Mpx), its one strip never written
    n = 10_000
    tags = [
        (256, 4, 1, n),
        (257, 4, 1, n),
        (258, 3, 1, 16),
        (259, 3, 1, 1),
        (262, 3, 1, 1),
        (273, 4, 1, 200),
        (277, 3, 1, 1),
        (278, 4, 1, n),
        (279, 4, 1, 2 * n * n),
    ]
    ifd = struct.pack("<H", len(tags)) + b"".join(struct.pack("<HHII", *t) for t in tags) + b"\0\0\0\0"
    tiff = b"II*\x00" + struct.pack("<I", 8) + ifd
    assert (read_header(tiff).format, read_header(tiff).width, read_header(tiff).height) == ("TIFF", n, n)
    with pytest.raises(ImageFileError, match="not decoded"):
        decode_frame(tiff)


def test_a_frame_of_the_wrong_size_is_refused_before_decoding(no_decoding):
    with pytest.raises(ImageFileError, match="20x10 image, but the head's camera is 1024x256"):
        decode_frame(png_bomb(20, 10), shape=(256, 1024))


def test_a_real_frame_decodes_to_its_raw_values():
    img = (np.arange(256 * 1024, dtype=np.uint32) % 1024).astype(np.uint16).reshape(256, 1024)
    ok, png = cv2.imencode(".png", img)
    assert ok
    out = decode_frame(png.tobytes(), shape=(256, 1024))
    assert out.dtype == np.uint16 and np.array_equal(out, img)
    assert read_header(png.tobytes()).bit_depth == 16 and MAX_FRAME_PIXELS >= 256 * 1024


@pytest.mark.parametrize(
    "data, why",
    [(b"", "empty"), (b"\x89PNG\r\n\x1a\n\0\0", "cut short"), (b"not an image at all", "not an image file")],
)
def test_what_is_not_an_image_says_so(data, why):
    with pytest.raises(ImageFileError, match=why):
        decode_frame(data)
