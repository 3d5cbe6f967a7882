"""OpenCV, imported on first use (so ``import mjteleop`` works without the ``marker`` extra), and
the few calls that differ between OpenCV 4 and 5."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from types import ModuleType

import numpy as np

from mjteleop.devices.device import DeviceError

MIN_VERSION = (4, 7)
# Stop criteria (type COUNT | EPS, iterations, pixels) for inverting the lens distortion.
_UNDISTORT = (3, 50, 1e-6)


def require_cv2() -> ModuleType:
    """Return the ``cv2`` module, or raise DeviceError when it is missing or too old for ArUco."""
    try:
        import cv2
    except ImportError:
        raise DeviceError(
            "the marker device needs OpenCV >= 4.7: pip install 'mjteleop[marker]'"
        ) from None
    version = tuple(int(part) for part in cv2.__version__.split(".")[:2])
    if version < MIN_VERSION or not hasattr(cv2, "aruco") or not hasattr(cv2.aruco, "ArucoDetector"):
        raise DeviceError(
            f"the marker device needs OpenCV >= 4.7 with cv2.aruco.ArucoDetector, found {cv2.__version__}"
        )
    return cv2


def undistort_points(points: np.ndarray, matrix: np.ndarray, distortion: np.ndarray) -> np.ndarray:
    """Ideal pixel positions (N, 1, 2) of distorted ones, iterated to 1e-6 px (OpenCV 4 and 5)."""
    cv2 = require_cv2()
    if hasattr(cv2, "undistortPointsIter"):  # OpenCV 4 keeps the stop criteria in its own function
        return cv2.undistortPointsIter(points, matrix, distortion, None, matrix, _UNDISTORT)
    return cv2.undistortPoints(points, matrix, distortion, R=None, P=matrix, criteria=_UNDISTORT)


@contextlib.contextmanager
def silenced() -> Iterator[None]:
    """Mute OpenCV's own log lines (one per camera backend that fails to open) for a moment."""
    cv2 = require_cv2()
    logging = getattr(cv2.utils, "logging", cv2)  # OpenCV 5 moved the log level to cv2.utils.logging
    previous = logging.getLogLevel()
    logging.setLogLevel(0)  # LOG_LEVEL_SILENT
    try:
        yield
    finally:
        logging.setLogLevel(previous)
