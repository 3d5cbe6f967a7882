"""The operator's latency: from a device's input to the control step that acts on it and to the frame that shows it.

A device stamps each :class:`~mjteleop.command.Command` with the time its oldest new input
arrived (``Command.stamp``, ``time.perf_counter`` seconds; 0.0 when nothing new came). The
session tells the meter when the control step that writes ``data.ctrl`` for that command begins
and when the display has the frame after it; the meter keeps the recent times and gives their
median and 95th percentile for the HUD's speed line.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

WINDOW = 100  # recent inputs the HUD's percentiles cover (5 s of a stick held moving at 20 Hz)


def percentiles(values: list[float] | np.ndarray) -> tuple[float, float]:
    """(median, 95th percentile) of ``values``, linearly interpolated as numpy's default."""
    p50, p95 = np.percentile(np.asarray(values, dtype=float), (50.0, 95.0))
    return float(p50), float(p95)


@dataclass
class LatencySample:
    """One input's way through the loop, in ``time.perf_counter`` seconds."""

    stamp: float  # the device's input arrived
    ctrl: float  # the control step that writes data.ctrl for it began
    frame: float = math.nan  # the display had the frame drawn after that step (nan: no display)


class LatencyMeter:
    """Input-to-ctrl and input-to-frame times of the last ``window`` commands that carried new input.

    ``keep`` also keeps every sample (benchmarks match them to the input they injected).
    """

    def __init__(self, window: int = WINDOW, keep: bool = False) -> None:
        self.to_ctrl: deque[float] = deque(maxlen=window)
        self.to_frame: deque[float] = deque(maxlen=window)
        self.samples: list[LatencySample] | None = [] if keep else None
        self._pending: LatencySample | None = None
        self._summary: tuple[float, float] | None = None
        self._fresh = True  # the summary is of the samples there are

    def stepped(self, stamp: float, now: float) -> None:
        """A control step acting on a command stamped ``stamp`` (0.0: no new input) begins at ``now``."""
        if stamp <= 0.0:
            return
        sample = LatencySample(stamp, now)
        self.to_ctrl.append(now - stamp)
        self._pending = sample
        self._fresh = False
        if self.samples is not None:
            self.samples.append(sample)

    def drawn(self, now: float) -> None:
        """The display has the frame after the last control step."""
        sample, self._pending = self._pending, None
        if sample is not None:
            sample.frame = now
            self.to_frame.append(now - sample.stamp)
            self._fresh = False

    def summary(self) -> tuple[float, float] | None:
        """(p50, p95) in seconds of input to frame, or of input to ctrl without a display; None before any input."""
        if not self._fresh:
            times = self.to_frame or self.to_ctrl
            self._summary, self._fresh = percentiles(times), True
        return self._summary
