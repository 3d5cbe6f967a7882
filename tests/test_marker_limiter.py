"""Rate limit and outlier gate of the marker device, on synthetic pose sequences."""

from __future__ import annotations

import numpy as np
import pytest
from marker_scene import rotation

from mjteleop.devices.marker.limiter import RateLimiter
from mjteleop.devices.marker.outlier import OutlierGate, Verdict


def test_a_jump_is_spread_over_steps_and_keeps_its_direction():
    limiter = RateLimiter(backlog=4.0)
    jump = np.array([3.0, -1.5, 0.0, 0.0, 0.0, 0.4])  # 15 cm in one step
    sent = [limiter.step(jump if i == 0 else np.zeros(6), 1.0, 1.0).copy() for i in range(5)]
    assert all(np.abs(step).max() <= 1.0 + 1e-12 for step in sent)
    np.testing.assert_allclose(sum(sent), jump)  # nothing lost
    np.testing.assert_allclose(sent[0][:3], [1.0, -0.5, 0.0])  # same direction, x at the limit
    np.testing.assert_allclose(sent[0][3:], [0.0, 0.0, 0.4])
    np.testing.assert_array_equal(sent[3], np.zeros(6))


def test_the_backlog_is_capped():
    limiter = RateLimiter(backlog=2.0)
    limiter.step(np.array([10.0, 0, 0, 0, 0, 0]), 1.0, 1.0)
    total = sum(limiter.step(np.zeros(6), 1.0, 1.0)[0] for _ in range(10))
    assert total == pytest.approx(2.0)  # one step sent at once, two carried, the rest dropped


def test_limits_follow_the_sensitivity_scaled_units():
    limiter = RateLimiter()
    sent = limiter.step(np.array([0.0, 0.9, 0.0, 3.0, 0.0, 0.0]), 0.5, 2.0)
    np.testing.assert_allclose(sent, [0.0, 0.5, 0.0, 2.0, 0.0, 0.0])
    limiter.clear()
    np.testing.assert_array_equal(limiter.step(np.zeros(6), 0.5, 2.0), np.zeros(6))


def test_gate_drops_single_jumps_and_restarts_when_they_persist():
    gate = OutlierGate(max_speed=2.0, max_angular_speed=12.0, patience=2)
    still = np.eye(3)
    here = np.array([0.0, 0.0, 0.5])
    assert gate.check(here, still, 0.0) is Verdict.RESTART  # the first sample starts tracking
    assert gate.check(here + [0.02, 0, 0], still, 0.05) is Verdict.ACCEPT  # 0.4 m/s
    assert gate.check(here + [0.30, 0, 0], still, 0.10) is Verdict.REJECT  # 5.6 m/s: a glitch
    assert gate.check(here + [0.04, 0, 0], still, 0.15) is Verdict.ACCEPT  # back on track
    flipped = rotation([0.0, np.radians(50.0), 0.0])  # the planar pose flip
    assert gate.check(here + [0.04, 0, 0], flipped, 0.20) is Verdict.REJECT
    far = here + [0.0, 0.25, 0.0]
    assert gate.check(far, still, 0.25) is Verdict.REJECT
    assert gate.check(far, still, 0.30) is Verdict.RESTART  # it really is there now
    assert gate.check(far + [0.01, 0, 0], still, 0.35) is Verdict.ACCEPT
    gate.reset()
    assert gate.check(here, flipped, 0.40) is Verdict.RESTART
