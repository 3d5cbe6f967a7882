"""Where the marker device's images come from: a webcam, a video file or frames in memory.

Each source hands out ``(image, time)`` pairs, ``time`` in seconds on the source's own clock,
or None when there is no new image. A webcam is read by a background thread that keeps only
the newest frame, so a control step never waits for the camera or works on a stale image; a
video file and an in-memory sequence give exactly one frame per read, so runs are repeatable.
"""

from __future__ import annotations

import abc
import threading
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from mjteleop.devices.device import DeviceError
from mjteleop.devices.marker.opencv import require_cv2, silenced
from mjteleop.paths import regular_file

Frame = tuple[np.ndarray, float]


class FrameSource(abc.ABC):
    """A stream of camera images."""

    @abc.abstractmethod
    def read(self) -> Frame | None:
        """The next image and its time, or None when none has arrived since the last read."""

    @property
    @abc.abstractmethod
    def ended(self) -> bool:
        """Whether a read found the stream over (end of file, camera gone or silent)."""

    def close(self) -> None:
        """Release the camera or file; safe to call twice."""

    @property
    def description(self) -> str:
        """What the stream is, for status lines."""
        return type(self).__name__


class SequenceSource(FrameSource):
    """Frames held in memory, one per read, ``period`` seconds apart (tests, replays)."""

    def __init__(self, frames: Sequence[np.ndarray], period: float = 0.05) -> None:
        self._frames = frames
        self._period = period
        self._index = 0
        self._ended = False

    def read(self) -> Frame | None:
        if self._index >= len(self._frames):
            self._ended = True
            return None
        frame = (self._frames[self._index], self._index * self._period)
        self._index += 1
        return frame

    @property
    def ended(self) -> bool:
        return self._ended

    @property
    def description(self) -> str:
        return "frames"


class VideoSource(FrameSource):
    """A video file, one frame per read, timed by the file's frame rate."""

    def __init__(self, path: str | Path) -> None:
        cv2 = require_cv2()
        self.path = Path(path)
        if not self.path.exists():
            raise DeviceError(f"marker video not found: {self.path}")
        regular_file(self.path, DeviceError, "marker video ")
        self._capture = cv2.VideoCapture(str(self.path))
        if not self._capture.isOpened():
            raise DeviceError(f"cannot decode marker video {self.path}")
        fps = self._capture.get(cv2.CAP_PROP_FPS)
        self._period = 1.0 / fps if fps > 0 else 1.0 / 30.0
        self._index = 0
        self._ended = False

    def read(self) -> Frame | None:
        if self._ended:
            return None
        ok, image = self._capture.read()
        if not ok:
            self._ended = True
            return None
        frame = (image, self._index * self._period)
        self._index += 1
        return frame

    @property
    def ended(self) -> bool:
        return self._ended

    def close(self) -> None:
        self._capture.release()
        self._ended = True

    @property
    def description(self) -> str:
        return f"video {self.path.name}"


class CameraSource(FrameSource):
    """A live camera (an index, or anything ``cv2.VideoCapture`` opens), read in the background.

    ``read`` returns the newest frame if it is newer than the last one returned, timed by
    ``time.monotonic()`` at capture. After ``timeout`` seconds without a frame, or when the
    camera stops delivering, the stream counts as ended.
    """

    def __init__(self, device: int | str = 0, width: int | None = None, height: int | None = None, timeout: float = 2.0) -> None:
        cv2 = require_cv2()
        self.device = device
        self.timeout = timeout
        with silenced():  # OpenCV logs a line per backend that fails; the DeviceError says it all
            self._capture = cv2.VideoCapture(device)
            opened = self._capture.isOpened()
        if not opened:
            raise DeviceError(f"cannot open camera {device!r} (not connected, or in use by another program)")
        if width is not None and height is not None:
            self._capture.set(cv2.CAP_PROP_FRAME_WIDTH, width)
            self._capture.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
        self._capture.set(cv2.CAP_PROP_BUFFERSIZE, 1)
        self._lock = threading.Lock()
        self._latest: Frame | None = None
        self._fresh = False
        self._started = time.monotonic()
        self._stopped = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"camera {device}", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        """Grab frames until closed or the camera stops delivering."""
        while not self._stopped.is_set():
            ok, image = self._capture.read()
            if not ok:
                break
            with self._lock:
                self._latest = (image, time.monotonic())
                self._fresh = True
        self._stopped.set()

    def read(self) -> Frame | None:
        with self._lock:
            if not self._fresh:
                return None
            self._fresh = False
            return self._latest

    @property
    def ended(self) -> bool:
        if self._stopped.is_set():
            with self._lock:
                return not self._fresh
        with self._lock:
            last = self._latest[1] if self._latest is not None else self._started
        return time.monotonic() - last > self.timeout

    def close(self) -> None:
        self._stopped.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        self._capture.release()

    @property
    def description(self) -> str:
        return f"camera {self.device}"


def open_source(camera_id: int = 0, video: str | Path | None = None) -> FrameSource:
    """The video file if one is given, else the camera with index ``camera_id``."""
    return VideoSource(video) if video is not None else CameraSource(camera_id)
