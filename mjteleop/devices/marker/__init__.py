"""Camera teach pendant: a handheld tool with ArUco markers, tracked by a webcam (``mjteleop[marker]``).

Importing this package needs no OpenCV; opening the device does, and raises DeviceError
without it.
"""

from mjteleop.devices.marker.calibration import Calibration, CalibrationError, CalibrationWarning, load_calibration
from mjteleop.devices.marker.device import MarkerDevice
from mjteleop.devices.marker.source import CameraSource, FrameSource, SequenceSource, VideoSource, open_source

__all__ = [
    "Calibration",
    "CalibrationError",
    "CalibrationWarning",
    "CameraSource",
    "FrameSource",
    "MarkerDevice",
    "SequenceSource",
    "VideoSource",
    "load_calibration",
    "open_source",
]
