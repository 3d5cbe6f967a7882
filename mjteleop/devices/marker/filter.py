"""One-euro filters (Casiez, Roussel and Vogel, CHI 2012) for the tool's position and orientation.

A first-order low-pass whose cutoff rises with the signal's speed: at rest the cutoff is
``min_cutoff`` and jitter is averaged away; in motion it grows by ``beta`` per unit of speed, so
the lag (about 1 / (2 pi cutoff) seconds) shrinks. The orientation filter does the same on the
rotation group: its differences are rotation vectors and its steps are geodesic.
"""

from __future__ import annotations

import math

import numpy as np

from mjteleop.devices.marker.opencv import require_cv2


def _smoothing(cutoff: float, dt: float) -> float:
    """Weight of a new sample in an exponential low-pass of ``cutoff`` Hz sampled every ``dt`` s."""
    return 1.0 / (1.0 + 1.0 / (2.0 * math.pi * cutoff * dt))


class OneEuroFilter:
    """One-euro filter of a vector signal (here a position in metres, speeds in m/s)."""

    def __init__(self, min_cutoff: float = 1.0, beta: float = 20.0, derivative_cutoff: float = 1.0) -> None:
        self.min_cutoff = min_cutoff
        self.beta = beta
        self.derivative_cutoff = derivative_cutoff
        self._value: np.ndarray | None = None
        self._speed = 0.0
        self._time = 0.0

    def reset(self) -> None:
        """Forget the history; the next sample passes through unchanged."""
        self._value = None
        self._speed = 0.0

    def __call__(self, sample: np.ndarray, time: float) -> np.ndarray:
        """Filtered value for ``sample`` taken at ``time`` seconds (a copy, safe to keep)."""
        if self._value is None:
            self._value = np.array(sample, dtype=float)
            self._time = time
            return self._value.copy()
        dt = time - self._time
        if dt <= 0.0:
            return self._value.copy()
        self._time = time
        difference = self._difference(sample, self._value)
        speed = float(np.linalg.norm(difference)) / dt
        self._speed += _smoothing(self.derivative_cutoff, dt) * (speed - self._speed)
        weight = _smoothing(self.min_cutoff + self.beta * self._speed, dt)
        self._value = self._step(self._value, weight * difference)
        return self._value.copy()

    def _difference(self, sample: np.ndarray, value: np.ndarray) -> np.ndarray:
        """Tangent vector from the filtered ``value`` to the new ``sample``."""
        return sample - value

    def _step(self, value: np.ndarray, tangent: np.ndarray) -> np.ndarray:
        """``value`` moved along ``tangent``."""
        return value + tangent


class RotationFilter(OneEuroFilter):
    """One-euro filter of a rotation matrix (speeds in rad/s), stepping along geodesics."""

    def __init__(self, min_cutoff: float = 1.0, beta: float = 5.0, derivative_cutoff: float = 1.0) -> None:
        super().__init__(min_cutoff, beta, derivative_cutoff)
        self._cv2 = require_cv2()

    def _difference(self, sample: np.ndarray, value: np.ndarray) -> np.ndarray:
        return self._cv2.Rodrigues(value.T @ sample)[0].ravel()

    def _step(self, value: np.ndarray, tangent: np.ndarray) -> np.ndarray:
        return value @ self._cv2.Rodrigues(tangent)[0]
