"""The camera and tool description a marker session needs, read from a small TOML file.

Example file (every key is optional; the values shown are the defaults)::

    [camera]
    width = 640             # image size the intrinsics below were measured at
    height = 480
    fx = 600.0              # focal lengths and principal point, in pixels
    fy = 600.0
    cx = 319.5
    cy = 239.5
    distortion = [0.0, 0.0, 0.0, 0.0, 0.0]   # OpenCV order: k1 k2 p1 p2 [k3 ...]
    # Rows of the rotation that takes a camera-frame vector (x right in the image, y down,
    # z out of the lens) into the robot base frame (x forward, y left, z up).
    to_base = [[0, 0, -1], [1, 0, 0], [0, -1, 0]]

    [markers]
    dictionary = "DICT_4X4_50"   # any cv2.aruco.DICT_* name
    length = 0.05                # side of the tool marker's black square, m
    tool = 0                     # id of the marker whose pose steers the arm
    jaws = [1, 2]                # ids on the two jaws ([] for no jaw tracking)
    jaw_length = 0.03            # side of each jaw marker's black square, m
    jaw_closed_below = 0.05      # jaw marker centres closer than this (m): gripper closes
    jaw_open_above = 0.06        # farther than this: gripper opens (hysteresis in between)

The default ``to_base`` is for a camera that faces the user, e.g. on top of the monitor that
shows the robot from behind: moving the tool toward the camera moves the gripper forward (+x),
to the user's left moves it left (+y), up moves it up (+z), and turning the tool turns the
gripper the same way about the same axes.
"""

from __future__ import annotations

import tomllib
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mjteleop.devices.device import DeviceError
from mjteleop.paths import read_limited

MAX_CALIBRATION_BYTES = 1 << 20  # a calibration is a few lines of TOML
FACING_USER = ((0.0, 0.0, -1.0), (1.0, 0.0, 0.0), (0.0, -1.0, 0.0))

# TOML key -> Calibration field, per table.
_KEYS = {
    "camera": {
        "width": "width",
        "height": "height",
        "fx": "fx",
        "fy": "fy",
        "cx": "cx",
        "cy": "cy",
        "distortion": "distortion",
        "to_base": "camera_to_base",
    },
    "markers": {
        "dictionary": "dictionary",
        "length": "marker_length",
        "tool": "tool_id",
        "jaws": "jaw_ids",
        "jaw_length": "jaw_marker_length",
        "jaw_closed_below": "jaw_closed_below",
        "jaw_open_above": "jaw_open_above",
    },
}


class CalibrationError(DeviceError):
    """A calibration file is missing, malformed or describes an impossible camera."""


class CalibrationWarning(UserWarning):
    """No calibration file was given, so guessed intrinsics scale every motion a little wrong."""


@dataclass(frozen=True)
class Calibration:
    """Camera intrinsics and mounting, marker dictionary and size, and the tool's marker ids."""

    width: int = 640
    height: int = 480
    fx: float = 600.0
    fy: float = 600.0
    cx: float = 319.5
    cy: float = 239.5
    distortion: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)
    camera_to_base: tuple[tuple[float, float, float], ...] = FACING_USER
    dictionary: str = "DICT_4X4_50"
    marker_length: float = 0.05
    tool_id: int = 0
    jaw_ids: tuple[int, ...] = (1, 2)
    jaw_marker_length: float = 0.03
    jaw_closed_below: float = 0.05
    jaw_open_above: float = 0.06

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise CalibrationError(f"camera size must be positive, got {self.width}x{self.height}")
        if self.fx <= 0 or self.fy <= 0:
            raise CalibrationError(f"focal lengths must be positive, got fx={self.fx} fy={self.fy}")
        if len(self.distortion) not in (4, 5, 8, 12, 14):
            raise CalibrationError(
                f"distortion needs 4, 5, 8, 12 or 14 OpenCV coefficients, got {len(self.distortion)}"
            )
        if len(self.camera_to_base) != 3 or any(len(row) != 3 for row in self.camera_to_base):
            raise CalibrationError("camera to_base must be 3 rows of 3 numbers")
        rotation = self.rotation
        if not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-3) or np.linalg.det(rotation) < 0:
            raise CalibrationError("camera to_base must be a rotation (orthonormal rows, determinant +1)")
        if self.marker_length <= 0 or self.jaw_marker_length <= 0:
            raise CalibrationError("marker lengths must be positive")
        if len(self.jaw_ids) not in (0, 2) or self.tool_id in self.jaw_ids or len(set(self.jaw_ids)) != len(self.jaw_ids):
            raise CalibrationError("jaws must be [] or two ids different from each other and from the tool id")
        if not 0 < self.jaw_closed_below < self.jaw_open_above:
            raise CalibrationError("need 0 < jaw_closed_below < jaw_open_above")

    @classmethod
    def load(cls, path: str | Path) -> Calibration:
        """Read a TOML calibration file; raise CalibrationError with a one-line reason."""
        path = Path(path)
        if not path.exists():
            raise CalibrationError(f"calibration file not found: {path}")
        try:
            tables = tomllib.loads(read_limited(path, MAX_CALIBRATION_BYTES, CalibrationError, "calibration file ").decode())
        except (UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
            raise CalibrationError(f"cannot read calibration {path}: {error}") from None
        values: dict[str, Any] = {}
        for table, content in tables.items():
            if table not in _KEYS or not isinstance(content, dict):
                raise CalibrationError(f"{path}: unknown table [{table}] (expected [camera], [markers])")
            for key, value in content.items():
                if key not in _KEYS[table]:
                    raise CalibrationError(f"{path}: unknown key {table}.{key}")
                values[_KEYS[table][key]] = _convert(_KEYS[table][key], value, f"{path}: {table}.{key}")
        return cls(**values)

    def camera_matrix(self, width: int, height: int) -> np.ndarray:
        """Intrinsics for frames of ``width`` x ``height``.

        A camera mode of another size is taken to be a uniform scaling plus a centred crop of the
        calibrated one, which is how webcams derive their modes.
        """
        scale = width / self.width
        cx = (self.cx + 0.5) * scale - 0.5
        cy = (self.cy + 0.5 - self.height / 2) * scale + height / 2 - 0.5
        return np.array([[self.fx * scale, 0.0, cx], [0.0, self.fy * scale, cy], [0.0, 0.0, 1.0]])

    @property
    def rotation(self) -> np.ndarray:
        """Camera-to-base rotation matrix (3, 3)."""
        return np.asarray(self.camera_to_base, dtype=float)

    def marker_side(self, marker_id: int) -> float:
        """Side of marker ``marker_id``'s black square, m."""
        return self.jaw_marker_length if marker_id in self.jaw_ids else self.marker_length


def load_calibration(path: str | Path | None) -> Calibration:
    """Read ``path``, or warn and fall back to defaults for a 640x480 webcam when it is None."""
    if path is not None:
        return Calibration.load(path)
    warnings.warn(
        "no --marker-calibration file: assuming a 640x480 camera with fx = fy = 600 px and a 50 mm "
        "tool marker; motions will be scaled by how far that is from your camera",
        CalibrationWarning,
        stacklevel=2,
    )
    return Calibration()


def _convert(field: str, value: Any, where: str) -> Any:
    """Check one TOML value's type and turn it into the dataclass field's type."""

    def number(item: Any) -> float:
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise CalibrationError(f"{where} must be a number, got {item!r}")
        return float(item)

    def integer(item: Any) -> int:
        if isinstance(item, bool) or not isinstance(item, int):
            raise CalibrationError(f"{where} must be an integer, got {item!r}")
        return item

    def array(item: Any) -> list[Any]:
        if not isinstance(item, list):
            raise CalibrationError(f"{where} must be an array, got {item!r}")
        return item

    if field in ("width", "height", "tool_id"):
        return integer(value)
    if field == "dictionary":
        if not isinstance(value, str):
            raise CalibrationError(f"{where} must be a string such as \"DICT_4X4_50\"")
        return value
    if field == "distortion":
        return tuple(number(item) for item in array(value))
    if field == "camera_to_base":
        return tuple(tuple(number(item) for item in array(row)) for row in array(value))
    if field == "jaw_ids":
        return tuple(integer(item) for item in array(value))
    return number(value)
