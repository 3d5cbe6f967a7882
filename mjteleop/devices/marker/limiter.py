"""Per-step rate limit that spreads a fast tool motion over several control steps."""

from __future__ import annotations

import numpy as np


class RateLimiter:
    """Lets through at most ``limit`` per axis each step and carries the rest to the next steps.

    A tool moved faster than the arm may follow still moves the arm by the whole distance, just
    over more steps; linear and angular parts are scaled as vectors, so the direction is kept.
    The carried remainder is capped at ``backlog`` steps' worth, so the arm never keeps moving
    long after the tool has stopped.
    """

    def __init__(self, backlog: float = 2.0) -> None:
        self.backlog = backlog
        self._pending = np.zeros(6)
        self.output = np.zeros(6)

    def clear(self) -> None:
        """Drop whatever is still owed (clutch released, tool lost, re-zero)."""
        self._pending[:] = 0.0

    def step(self, motion: np.ndarray, linear_limit: float, angular_limit: float) -> np.ndarray:
        """Add this step's ``motion`` (6,) and return what may be sent now (``self.output``)."""
        self._pending += motion
        for part, limit in ((slice(0, 3), linear_limit), (slice(3, 6), angular_limit)):
            pending = self._pending[part]
            largest = float(np.abs(pending).max())
            scale = min(1.0, limit / largest) if largest > 0.0 else 1.0
            self.output[part] = pending * scale
            pending -= self.output[part]
            left = float(np.abs(pending).max())
            if left > self.backlog * limit:
                pending *= self.backlog * limit / left
        return self.output
