"""One-euro smoothing of the tool pose: little jitter at rest, little lag in motion."""

from __future__ import annotations

import numpy as np
from marker_scene import rotation, rotvec

from mjteleop.devices.marker.filter import OneEuroFilter, RotationFilter

DT = 0.05  # 20 Hz control steps


def ramp_lag(speed: float) -> float:
    """Steady-state delay (s) of the position filter behind a constant-speed motion."""
    smoother = OneEuroFilter()
    for step in range(200):
        sample = np.array([speed * step * DT, 0.0, 0.0])
        value = smoother(sample, step * DT)
    return (sample[0] - value[0]) / speed


def test_lag_shrinks_as_the_tool_speeds_up():
    lags = {speed: ramp_lag(speed) for speed in (0.02, 0.05, 0.2, 0.5)}
    print("\nposition lag (ms) by speed (m/s):", {s: round(1000 * lag, 1) for s, lag in lags.items()})
    assert lags[0.02] < 0.1
    assert lags[0.2] < 0.03
    assert lags[0.5] < 0.015
    assert lags[0.02] > lags[0.05] > lags[0.2] > lags[0.5]
    # A fixed low-pass as quiet at rest (1 Hz) would lag 1 / (2 pi) = 160 ms at every speed.
    assert max(lags.values()) < 0.16 / 2


def test_jitter_at_rest_is_damped():
    smoother = OneEuroFilter()
    rng = np.random.default_rng(0)
    noise = 0.0003  # 0.3 mm, the detector's worst case at 0.6 m
    out = np.array([smoother(rng.normal(0.0, noise, 3), step * DT) for step in range(400)])
    print(f"\nposition jitter at rest: {out[50:].std() / noise:.2f} of the raw")
    assert out[50:].std() < 0.45 * noise


def test_first_sample_passes_and_reset_forgets():
    smoother = OneEuroFilter()
    first = smoother(np.array([1.0, 2.0, 3.0]), 0.0)
    np.testing.assert_array_equal(first, [1.0, 2.0, 3.0])
    moved = smoother(np.array([2.0, 2.0, 3.0]), DT)
    assert 1.0 < moved[0] < 2.0
    np.testing.assert_array_equal(smoother(np.array([2.0, 2.0, 3.0]), DT), moved)  # same time: unchanged
    smoother.reset()
    np.testing.assert_array_equal(smoother(np.array([5.0, 5.0, 5.0]), 2 * DT), [5.0, 5.0, 5.0])
    first[0] = 99.0  # results are copies
    assert smoother(np.array([5.0, 5.0, 5.0]), 3 * DT)[0] == 5.0


def test_rotation_follows_a_steady_turn_with_small_lag_and_stays_a_rotation():
    smoother = RotationFilter()
    speed = 1.0  # rad/s about a tilted axis
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    start = rotation([2.0, 0.5, -1.0])
    for step in range(200):
        sample = rotation(axis * speed * step * DT) @ start
        value = smoother(sample, step * DT)
    lag = np.linalg.norm(rotvec(sample @ value.T)) / speed
    print(f"\nrotation lag at 1 rad/s: {1000 * lag:.1f} ms")
    assert lag < 0.025
    np.testing.assert_allclose(value @ value.T, np.eye(3), atol=1e-9)
    np.testing.assert_allclose(rotvec(sample @ value.T) / np.linalg.norm(rotvec(sample @ value.T)), axis, atol=1e-6)


def test_rotation_jitter_is_damped_and_converges_to_a_held_pose():
    smoother = RotationFilter()
    rng = np.random.default_rng(1)
    held = rotation([0.2, 2.9, 0.1])  # near the 180 degree wrap of the rotation vector
    noise = np.radians(0.3)
    errors = []
    for step in range(300):
        value = smoother(rotation(rng.normal(0.0, noise, 3)) @ held, step * DT)
        errors.append(np.linalg.norm(rotvec(value @ held.T)))
    ratio = np.sqrt(np.mean(np.square(errors[50:]))) / (noise * np.sqrt(3))
    print(f"\nrotation jitter at rest: {ratio:.2f} of the raw")
    assert ratio < 0.6
