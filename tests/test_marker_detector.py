"""Marker poses recovered from synthetic images of known pose (issue 7: 2 mm, 1 degree at 0.3-0.6 m)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from marker_scene import FACING, Camera, Marker, corners, render, rotation, rotvec

from mjteleop.devices.marker.calibration import CalibrationError
from mjteleop.devices.marker.detector import MarkerDetector

CAMERA = Camera()  # 640x480, f = 600 px: a plain webcam
TOOL = 0.05  # default tool marker side, m


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.linalg.norm(rotvec(a @ b.T))))


def held_pose(rng: np.random.Generator, distance: float, view_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """A marker somewhere in view at ``distance``, its face turned ``view_deg`` from the line of sight."""
    position = np.array([rng.uniform(-0.25, 0.25) * distance, rng.uniform(-0.2, 0.2) * distance, distance])
    toward_lens = -position / np.linalg.norm(position)
    axis = np.cross(toward_lens, rng.normal(size=3))
    normal = rotation(axis / np.linalg.norm(axis) * np.radians(view_deg)) @ toward_lens
    x = np.cross([0.0, 1.0, 0.0], normal)
    x /= np.linalg.norm(x)
    frame = np.column_stack([x, np.cross(normal, x), normal])
    return position, frame @ rotation([0.0, 0.0, rng.uniform(-np.pi, np.pi)])


def measure(distance: float, count: int = 12, noise: float = 2.0) -> np.ndarray:
    """(position error mm, angle error deg) of ``count`` held poses at ``distance``."""
    rng = np.random.default_rng(int(distance * 1000))
    detector = MarkerDetector(CAMERA.calibration())
    errors = []
    for index in range(count):
        position, frame = held_pose(rng, distance, rng.uniform(10.0, 60.0))
        image = render(CAMERA, [Marker(0, position, frame, TOOL)], noise=noise, seed=index)
        detector.reset()
        pose = detector.detect(image)[0]
        errors.append((np.linalg.norm(pose.position - position) * 1000, angle_deg(pose.rotation, frame)))
    return np.array(errors)


@pytest.mark.parametrize("distance", [0.3, 0.45, 0.6])
def test_pose_within_2_mm_and_1_degree(distance):
    errors = measure(distance)
    worst_mm, worst_deg = errors.max(axis=0)
    print(f"\n{distance} m: position error max {worst_mm:.3f} mean {errors[:, 0].mean():.3f} mm, "
          f"angle error max {worst_deg:.3f} mean {errors[:, 1].mean():.3f} deg")
    assert worst_mm < 2.0
    assert worst_deg < 1.0


def test_edge_refined_corners_are_unbiased_where_cornersubpix_is_not():
    marker = Marker(0, np.array([0.02, -0.01, 0.6]), rotation([0.3, 0.2, 0.1]) @ FACING, TOOL)
    image = render(CAMERA, [marker])
    detector = MarkerDetector(CAMERA.calibration())
    refined = detector.detect(image)[0].corners
    raw, _, _ = detector._aruco.detectMarkers(image)
    truth = corners(CAMERA, marker)
    outward = (truth - truth.mean(axis=0)) / np.linalg.norm(truth - truth.mean(axis=0), axis=1)[:, None]
    refined_bias = np.einsum("ij,ij->i", refined - truth, outward)
    opencv_bias = np.einsum("ij,ij->i", raw[0].reshape(4, 2) - truth, outward)
    assert np.abs(refined_bias).max() < 0.02  # px
    assert opencv_bias.mean() < -0.1  # px inward: 2 mm of range at 0.6 m


def test_lens_distortion_is_undone():
    camera = Camera(distortion=(-0.28, 0.09, 0.0, 0.0, 0.0))
    marker = Marker(0, np.array([-0.22, 0.14, 0.5]), rotation([0.25, -0.35, 0.4]) @ FACING, TOOL)
    image = render(camera, [marker], noise=2.0)
    calibrated = MarkerDetector(camera.calibration()).detect(image)[0]
    pinhole = MarkerDetector(camera.calibration(distortion=(0.0,) * 5)).detect(image)
    error_mm = np.linalg.norm(calibrated.position - marker.position) * 1000
    assert error_mm < 2.0
    assert angle_deg(calibrated.rotation, marker.rotation) < 1.0
    # Ignoring the distortion misplaces the marker by centimetres, or fails to fit it at all.
    if 0 in pinhole:
        assert np.linalg.norm(pinhole[0].position - marker.position) * 1000 > 10 * error_mm


def test_planar_ambiguity_resolved_by_the_previous_pose():
    """A small, noisy marker turning to face the lens keeps its orientation; frame by frame it flips."""
    length, noise, distance = 0.02, 10.0, 0.6
    calibration = CAMERA.calibration(marker_length=length)
    views = np.concatenate([np.linspace(30.0, 10.0, 10), np.full(30, 10.0)])
    frames = [rotation([np.radians(view), 0.0, 0.0]) @ FACING for view in views]
    position = np.array([0.0, 0.0, distance])
    images = [render(CAMERA, [Marker(0, position, frame, length)], noise=noise, seed=i) for i, frame in enumerate(frames)]

    def errors(keep_history: bool) -> np.ndarray:
        detector = MarkerDetector(calibration)
        result = []
        for image, frame in zip(images, frames):
            if not keep_history:
                detector.reset()
            poses = detector.detect(image)
            result.append(angle_deg(poses[0].rotation, frame) if 0 in poses else np.nan)
        return np.array(result)

    # A flip at a 10 degree view is a 20 degree error; pose noise of a 20 px marker stays below 10.
    tracked, independent = errors(True), errors(False)
    assert not np.isnan(tracked).any()
    assert tracked.max() < 10.0
    assert (independent > 15.0).sum() >= 2  # without the history some frames flip


def test_reprojection_gate_drops_poses_the_intrinsics_cannot_explain():
    marker = Marker(0, np.array([0.05, 0.03, 0.3]), rotation([0.4, 0.2, 0.0]) @ FACING, TOOL)
    image = render(CAMERA, [marker])
    squashed = CAMERA.calibration(fy=CAMERA.f * 0.7)  # a square cannot look like that
    assert 0 not in MarkerDetector(squashed).detect(image)
    loose = MarkerDetector(squashed, max_reprojection_error=100.0).detect(image)
    assert loose[0].reprojection_error > 1.0


def test_several_markers_grey_and_colour_images_and_empty_views():
    markers = [
        Marker(0, np.array([0.0, 0.0, 0.45]), rotation([0.3, 0.0, 0.0]) @ FACING, TOOL),
        Marker(1, np.array([-0.08, 0.05, 0.42]), rotation([0.2, 0.2, 0.0]) @ FACING, 0.03),
        Marker(2, np.array([0.09, 0.06, 0.47]), rotation([0.2, -0.2, 0.0]) @ FACING, 0.03),
        Marker(9, np.array([0.1, -0.1, 0.5]), rotation([0.2, -0.2, 0.0]) @ FACING, 0.03),
    ]
    image = render(CAMERA, markers, noise=2.0)
    detector = MarkerDetector(CAMERA.calibration())
    colour = detector.detect(image)
    grey = detector.detect(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY))
    assert sorted(colour) == sorted(grey) == [0, 1, 2, 9]
    for marker in markers[:3]:  # jaw markers are measured with their own, smaller size
        assert np.linalg.norm(colour[marker.marker_id].position - marker.position) < 0.002
        np.testing.assert_allclose(grey[marker.marker_id].position, colour[marker.marker_id].position, atol=1e-6)
    assert detector.detect(render(CAMERA, [])) == {}


def test_unknown_dictionary_is_a_calibration_error():
    with pytest.raises(CalibrationError, match="unknown ArUco dictionary 'DICT_9X9_1'"):
        MarkerDetector(CAMERA.calibration(dictionary="DICT_9X9_1"))
