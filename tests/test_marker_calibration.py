"""Marker calibration files: reading, defaults with a warning, one-line errors, frame sizes."""

from __future__ import annotations

import numpy as np
import pytest

from mjteleop.devices.device import DeviceError
from mjteleop.devices.marker.calibration import (
    FACING_USER,
    Calibration,
    CalibrationError,
    CalibrationWarning,
    load_calibration,
)

FULL = """
[camera]
width = 1280
height = 720
fx = 910.5
fy = 908.0
cx = 641.2
cy = 362.9
distortion = [0.1, -0.2, 0.001, 0.002, 0.05]
to_base = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]

[markers]
dictionary = "DICT_5X5_100"
length = 0.06
tool = 7
jaws = [3, 4]
jaw_length = 0.02
jaw_closed_below = 0.03
jaw_open_above = 0.05
"""


def test_full_file_is_read_into_every_field(tmp_path):
    path = tmp_path / "camera.toml"
    path.write_text(FULL)
    calibration = Calibration.load(path)
    assert (calibration.width, calibration.height) == (1280, 720)
    assert (calibration.fx, calibration.fy, calibration.cx, calibration.cy) == (910.5, 908.0, 641.2, 362.9)
    assert calibration.distortion == (0.1, -0.2, 0.001, 0.002, 0.05)
    np.testing.assert_array_equal(calibration.rotation, [[1, 0, 0], [0, 0, 1], [0, -1, 0]])
    assert calibration.dictionary == "DICT_5X5_100"
    assert calibration.tool_id == 7 and calibration.jaw_ids == (3, 4)
    assert calibration.marker_side(7) == 0.06 and calibration.marker_side(3) == 0.02
    assert (calibration.jaw_closed_below, calibration.jaw_open_above) == (0.03, 0.05)


def test_partial_file_keeps_the_other_defaults(tmp_path):
    path = tmp_path / "camera.toml"
    path.write_text("[camera]\nfx = 700\nfy = 700\n")
    calibration = Calibration.load(path)
    assert calibration.fx == 700.0 and calibration.cx == Calibration().cx
    assert calibration.marker_length == Calibration().marker_length


def test_no_file_warns_and_uses_defaults():
    with pytest.warns(CalibrationWarning, match="--marker-calibration"):
        calibration = load_calibration(None)
    assert calibration == Calibration()


def test_default_mounting_maps_camera_axes_to_the_users_view():
    rotation = np.asarray(FACING_USER)
    toward_camera, users_left, image_up = [0, 0, -1], [1, 0, 0], [0, -1, 0]
    np.testing.assert_array_equal(rotation @ toward_camera, [1, 0, 0])  # forward
    np.testing.assert_array_equal(rotation @ users_left, [0, 1, 0])  # left
    np.testing.assert_array_equal(rotation @ image_up, [0, 0, 1])  # up
    assert np.linalg.det(rotation) == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[camera]\nfz = 3\n", "unknown key camera.fz"),
        ("[lens]\nfx = 3\n", "unknown table [lens]"),
        ("[camera]\nfx = 'wide'\n", "camera.fx must be a number"),
        ("[camera]\nfx = -5\n", "focal lengths must be positive"),
        ("[camera]\nwidth = 640.5\n", "camera.width must be an integer"),
        ("[camera]\ndistortion = [0.1, 0.2]\n", "distortion needs 4, 5, 8, 12 or 14"),
        ("[camera]\nto_base = [[1, 0, 0], [0, 1, 0], [0, 0, -1]]\n", "must be a rotation"),
        ("[camera]\nto_base = [[1, 0], [0, 1]]\n", "3 rows of 3 numbers"),
        ("[markers]\njaws = [0, 1]\n", "jaws must be"),
        ("[markers]\njaw_closed_below = 0.08\n", "jaw_closed_below < jaw_open_above"),
        ("[markers]\nlength = 0\n", "marker lengths must be positive"),
        ("[camera\nfx = 3\n", "cannot read calibration"),
    ],
)
def test_bad_files_raise_one_line_errors(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(CalibrationError, match=message.replace("[", r"\[")) as error:
        Calibration.load(path)
    assert isinstance(error.value, DeviceError)
    assert "\n" not in str(error.value)


def test_missing_file_is_a_device_error(tmp_path):
    with pytest.raises(DeviceError, match="calibration file not found"):
        load_calibration(tmp_path / "nope.toml")


def test_intrinsics_scale_to_a_smaller_frame_of_the_same_aspect():
    calibration = Calibration(width=1280, height=720, fx=900.0, fy=902.0, cx=639.5, cy=359.5)
    matrix = calibration.camera_matrix(640, 360)
    np.testing.assert_allclose(matrix, [[450.0, 0, 319.5], [0, 451.0, 179.5], [0, 0, 1]])


def test_intrinsics_of_a_centred_crop_keep_the_focal_length():
    # 1280x720 is the centre 720 rows of a 1280x960 sensor mode: same f, principal point shifts.
    calibration = Calibration(width=1280, height=960, fx=900.0, fy=900.0, cx=639.5, cy=479.5)
    matrix = calibration.camera_matrix(1280, 720)
    np.testing.assert_allclose(matrix, [[900.0, 0, 639.5], [0, 900.0, 359.5], [0, 0, 1]])
