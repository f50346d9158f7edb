"""Camera backends behind one interface: a folder of images, or a real camera.

The simulated camera (``seamtrack.sim.camera.SimCamera``) implements the same
interface. ``capture()`` returns a :class:`Frame`; a camera that has no more
frames (a folder replayed to its end) returns ``None``; a camera that fails
raises :class:`CameraError` with a message that says why.
"""

from __future__ import annotations

import abc
import re
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

__all__ = ["Frame", "Camera", "ExposureControl", "CameraError", "FolderCamera", "OpenCVCamera", "open_camera_spec"]

_IMAGE_SUFFIXES = {".png", ".tif", ".tiff", ".pgm", ".bmp", ".jpg", ".jpeg"}


class CameraError(RuntimeError):
    """The camera cannot deliver frames."""


@dataclass(frozen=True)
class Frame:
    """One camera frame: pixels (H, W) uint8/uint16, its time stamp (s), and where it came from."""

    image: np.ndarray
    t_s: float
    source: str = ""


@dataclass(frozen=True)
class ExposureControl:
    """The exposure a camera runs at and may be set to (s), and the laser's
    relative power with its range where the head lets it be set (else None)."""

    exposure_s: float
    exposure_limits_s: tuple[float, float]
    laser_power: float | None = None
    power_limits: tuple[float, float] = (0.05, 1.0)


class Camera(abc.ABC):
    """What the mission takes pictures with."""

    @abc.abstractmethod
    def capture(self) -> Frame | None:
        """The next frame, or None when the source has no more."""

    def close(self) -> None:  # noqa: B027 - optional
        pass

    def exposure_control(self) -> ExposureControl | None:
        """What the camera lets the vision set frame to frame; None: nothing (a folder)."""
        return None

    def set_exposure(self, exposure_s: float, laser_power: float | None = None) -> None:
        """Apply an exposure (and laser power, where the head has it) from the next frame on."""
        raise CameraError("this camera has no exposure control")

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _to_mono(image: np.ndarray) -> np.ndarray:
    if image.ndim == 3:
        n = image.shape[2]
        if n in (1, 2):  # grey (and alpha)
            return np.ascontiguousarray(image[:, :, 0])
        image = cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY if n == 4 else cv2.COLOR_BGR2GRAY)
    return image


class FolderCamera(Camera):
    """Replays the images of a folder in name order (a recorded run, or test data).

    Each file's header is read and checked before its pixels are decoded
    (:func:`seamtrack.image_file.decode_frame`: no decompression bomb is
    decoded). A file that cannot be read stops the camera with a
    :class:`CameraError` naming it; with ``skip_unreadable`` it is skipped
    instead and counted (:attr:`skipped`: the files and why), for the run's
    summary to say.
    """

    def __init__(
        self,
        folder: str | Path,
        *,
        period_s: float = 0.04,
        skip_unreadable: bool = False,
        max_pixels: int | None = None,
    ) -> None:
        from seamtrack.image_file import MAX_FRAME_PIXELS

        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise CameraError(f"no folder {self.folder}")
        self.files = sorted(p for p in self.folder.iterdir() if p.suffix.lower() in _IMAGE_SUFFIXES)
        if not self.files:
            raise CameraError(f"no images in {self.folder}")
        self.period_s = period_s
        self.skip_unreadable = skip_unreadable
        self.max_pixels = MAX_FRAME_PIXELS if max_pixels is None else max_pixels
        #: (file, why) of every file skipped as unreadable (``skip_unreadable``)
        self.skipped: list[tuple[str, str]] = []
        self._next = 0

    def _read(self, path: Path) -> np.ndarray:
        from seamtrack.image_file import ImageFileError, decode_frame

        try:
            data = path.read_bytes()
        except OSError as exc:
            raise CameraError(f"cannot read image {path}: {exc.strerror or exc}") from None
        try:
            return _to_mono(decode_frame(data, max_pixels=self.max_pixels))
        except ImageFileError as exc:
            raise CameraError(f"cannot read image {path}: {exc}") from None

    def capture(self) -> Frame | None:
        while self._next < len(self.files):
            path = self.files[self._next]
            t = self._next * self.period_s
            self._next += 1
            try:
                return Frame(self._read(path), t, str(path))
            except CameraError as exc:
                if not self.skip_unreadable:
                    raise
                self.skipped.append((str(path), str(exc)))
        return None


class OpenCVCamera(Camera):
    """A real camera through OpenCV: a device index (``0``) or a GStreamer pipeline
    (as on a Jetson: ``nvarguscamerasrc ! ... ! appsink``)."""

    def __init__(self, spec: str) -> None:
        self.spec = spec
        if re.fullmatch(r"\d+", spec):
            self._cap = cv2.VideoCapture(int(spec))
        elif "!" in spec:
            self._cap = cv2.VideoCapture(spec, cv2.CAP_GSTREAMER)
        else:
            self._cap = cv2.VideoCapture(spec)
        if not self._cap.isOpened():
            raise CameraError(f"cannot open camera {spec!r}")
        self._t0 = cv2.getTickCount()

    def capture(self) -> Frame | None:
        ok, image = self._cap.read()
        if not ok or image is None:
            raise CameraError(f"camera {self.spec!r} delivered no frame")
        t = (cv2.getTickCount() - self._t0) / cv2.getTickFrequency()
        return Frame(_to_mono(image), float(t), f"opencv:{self.spec}")

    def close(self) -> None:
        self._cap.release()


def open_camera_spec(spec: str, *, skip_unreadable: bool = False) -> Camera:
    """``folder:DIR`` or ``opencv:SPEC`` (the simulated camera is made by the mission);
    ``skip_unreadable``: a folder camera skips (and counts) files it cannot read."""
    kind, _, rest = spec.partition(":")
    if kind == "folder" and rest:
        return FolderCamera(rest, skip_unreadable=skip_unreadable)
    if kind == "opencv" and rest:
        return OpenCVCamera(rest)
    raise CameraError(f"unknown camera {spec!r}: expected sim, folder:DIR or opencv:SPEC")
