"""Frame sources of the marker device: in memory, video files, cameras, and missing OpenCV."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import time

import cv2
import numpy as np
import pytest
from marker_scene import Camera, Marker, render

from mjteleop.devices.device import DeviceError
from mjteleop.devices.marker.source import CameraSource, SequenceSource, VideoSource, open_source

CAMERA = Camera(width=320, height=240, f=300.0)


def frames(count: int) -> list[np.ndarray]:
    return [render(CAMERA, [Marker(0, np.array([0.01 * i, 0.0, 0.4]))], seed=i, supersample=2) for i in range(count)]


def write_video(path, images, fps=20.0) -> None:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), fps, (CAMERA.width, CAMERA.height))
    assert writer.isOpened()
    for image in images:
        writer.write(image)
    writer.release()


def test_sequence_gives_each_frame_once_with_its_time():
    images = frames(3)
    source = SequenceSource(images, period=0.05)
    read = [source.read() for _ in range(4)]
    assert [frame[1] for frame in read[:3]] == [0.0, 0.05, 0.1]
    assert all(frame[0] is image for frame, image in zip(read, images))
    assert read[3] is None and source.ended


def test_video_file_frames_come_back_exactly_one_per_read(tmp_path):
    images = frames(5)
    path = tmp_path / "tool.avi"
    write_video(path, images, fps=25.0)
    source = open_source(video=path)
    assert isinstance(source, VideoSource) and source.description == "video tool.avi"
    read = [source.read() for _ in range(5)]
    for (image, stamp), original, index in zip(read, images, range(5)):
        np.testing.assert_array_equal(image, original)  # FFV1 is lossless
        assert stamp == pytest.approx(index / 25.0)
    assert not source.ended
    assert source.read() is None and source.ended
    source.close()
    source.close()


def test_missing_and_undecodable_videos_are_device_errors(tmp_path):
    with pytest.raises(DeviceError, match="marker video not found"):
        VideoSource(tmp_path / "nope.avi")
    junk = tmp_path / "junk.avi"
    junk.write_text("not a video")
    with pytest.raises(DeviceError, match="cannot decode marker video"):
        VideoSource(junk)


def test_camera_thread_keeps_only_the_newest_frame(tmp_path):
    images = frames(12)
    path = tmp_path / "stream.avi"
    write_video(path, images)
    source = CameraSource(str(path), timeout=5.0)  # VideoCapture opens a file like a camera
    deadline = time.monotonic() + 10.0
    while not source._stopped.is_set() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert not source.ended  # the newest frame is still waiting
    image, stamp = source.read()
    np.testing.assert_array_equal(image, images[-1])  # the earlier ones were overwritten
    assert abs(stamp - time.monotonic()) < 10.0
    assert source.read() is None  # nothing newer
    assert source.ended
    source.close()
    source.close()


def test_a_camera_that_cannot_be_opened_is_one_line_on_stderr():
    script = textwrap.dedent(
        """
        import sys
        from mjteleop.devices.device import DeviceError
        from mjteleop.devices.marker import MarkerDevice
        try:
            MarkerDevice.open(camera_id=57)
        except DeviceError as error:
            print(error, file=sys.stderr)
            sys.exit(2)
        """
    )
    result = subprocess.run([sys.executable, "-W", "ignore", "-c", script], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert result.stderr.splitlines() == ["cannot open camera 57 (not connected, or in use by another program)"]


def test_without_opencv_the_package_imports_and_opening_fails_in_one_line(tmp_path):
    script = textwrap.dedent(
        """
        import sys
        sys.modules["cv2"] = None  # what an environment without opencv looks like to import
        import mjteleop
        import mjteleop.devices.marker as marker
        from mjteleop.devices.device import DeviceError
        try:
            marker.MarkerDevice.open(video=sys.argv[1])
        except DeviceError as error:
            print(error, file=sys.stderr)
            sys.exit(2)
        """
    )
    result = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", script, str(tmp_path / "x.avi")], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 2
    assert result.stderr.splitlines() == ["the marker device needs OpenCV >= 4.7: pip install 'mjteleop[marker]'"]
