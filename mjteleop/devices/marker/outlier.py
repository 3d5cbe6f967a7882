"""Rejection of tool poses that jump faster than a hand can move."""

from __future__ import annotations

import enum

import numpy as np


class Verdict(enum.Enum):
    """What to do with one pose sample."""

    ACCEPT = enum.auto()  # consistent with the last sample: use it
    REJECT = enum.auto()  # a jump: ignore this sample
    RESTART = enum.auto()  # jumps persisted: take this sample as a fresh start, without motion


class OutlierGate:
    """Compares each pose with the last accepted one against speed limits.

    A single misdetection (a wrong corner, the planar pose flip) is dropped. When ``patience``
    samples in a row are rejected the tool really is elsewhere, so the next one restarts
    tracking from there instead of jumping the arm to it.
    """

    def __init__(self, max_speed: float = 2.0, max_angular_speed: float = 12.0, patience: int = 2) -> None:
        self.max_speed = max_speed
        self.max_angular_speed = max_angular_speed
        self.patience = patience
        self._position: np.ndarray | None = None
        self._rotation = np.eye(3)
        self._time = 0.0
        self._rejected = 0

    def reset(self) -> None:
        """Accept the next sample whatever it is."""
        self._position = None
        self._rejected = 0

    def check(self, position: np.ndarray, rotation: np.ndarray, time: float) -> Verdict:
        """Judge a sample taken at ``time`` s; accepted and restarting samples become the reference."""
        verdict = Verdict.RESTART
        if self._position is not None:
            dt = max(time - self._time, 1e-3)
            jump = float(np.linalg.norm(position - self._position))
            cosine = (np.trace(self._rotation.T @ rotation) - 1.0) / 2.0
            turn = float(np.arccos(np.clip(cosine, -1.0, 1.0)))
            self._time = time
            if jump <= self.max_speed * dt and turn <= self.max_angular_speed * dt:
                verdict = Verdict.ACCEPT
            elif self._rejected < self.patience:
                self._rejected += 1
                return Verdict.REJECT
        self._position = np.array(position, dtype=float)
        self._rotation = np.array(rotation, dtype=float)
        self._time = time
        self._rejected = 0
        return verdict
