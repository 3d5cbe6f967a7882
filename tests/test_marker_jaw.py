"""Jaws open/closed from two markers, with hysteresis, from noisy synthetic images."""

from __future__ import annotations

import numpy as np
import pytest
from marker_scene import FACING, Camera, render, rotation, tool

from mjteleop.devices.marker.detector import MarkerDetector, MarkerPose
from mjteleop.devices.marker.jaw import Jaws

CAMERA = Camera()
TURN = rotation([0.35, 0.2, 0.0]) @ FACING


def pose(marker_id: int, x: float) -> MarkerPose:
    return MarkerPose(marker_id, np.array([x, 0.0, 0.5]), np.eye(3), np.zeros((4, 2)), 0.0)


def test_hysteresis_keeps_the_state_inside_the_band():
    jaws = Jaws((1, 2), closed_below=0.05, open_above=0.06)
    states = [jaws.update({1: pose(1, 0.0), 2: pose(2, gap)}) for gap in (0.08, 0.055, 0.049, 0.055, 0.059, 0.061)]
    assert states == [False, False, True, True, True, False]
    assert jaws.distance == pytest.approx(0.061)


def test_a_missing_jaw_marker_leaves_the_state_alone():
    jaws = Jaws((1, 2), closed_below=0.05, open_above=0.06)
    jaws.update({1: pose(1, 0.0), 2: pose(2, 0.03)})
    assert jaws.update({1: pose(1, 0.0)}) is None
    assert jaws.closed


def test_bad_thresholds_are_refused():
    with pytest.raises(ValueError):
        Jaws((1, 2), closed_below=0.06, open_above=0.05)


@pytest.mark.parametrize("distance", [0.3, 0.45, 0.6])
def test_noisy_images_classified_right_at_every_range(distance):
    detector = MarkerDetector(CAMERA.calibration())
    jaws = Jaws((1, 2), closed_below=0.05, open_above=0.06)
    # Open wide, then closing through the band, closed, and opening again through the band.
    gaps = [0.09, 0.07, 0.058, 0.052, 0.04, 0.035, 0.052, 0.058, 0.065, 0.09]
    expected = [False, False, False, False, True, True, True, True, False, False]
    seen = []
    for index, gap in enumerate(gaps):
        image = render(CAMERA, tool([0.02, 0.03, distance], TURN, gap), noise=8.0, seed=index)
        state = jaws.update(detector.detect(image))
        assert state is not None, "both jaw markers must be found in a noisy image"
        seen.append(state)
        assert jaws.distance == pytest.approx(gap, abs=0.002)
    assert seen == expected
