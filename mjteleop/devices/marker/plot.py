"""Optional live plot (``--plot``) of the commanded motion and the tracking error, as in the seed.

Updating the data is cheap and happens every step; the window redraws at most every
``redraw_interval`` seconds so the plot never slows the control loop down to its own pace.
"""

from __future__ import annotations

import math
import time

import numpy as np

from mjteleop.devices.device import DeviceError

AXES = ("x", "y", "z")


class LivePlot:
    """Two panels over the last ``history`` steps: linear twist input and TCP tracking error (mm)."""

    def __init__(self, history: int = 100, redraw_interval: float = 0.1, show: bool = True) -> None:
        try:
            import matplotlib.pyplot as plt
            from matplotlib.backends import BackendFilter, backend_registry
        except ImportError:
            raise DeviceError("--plot needs matplotlib >= 3.9: pip install 'mjteleop[plot]'") from None
        backend = plt.get_backend().lower()
        if show and backend in backend_registry.list_builtin(BackendFilter.NON_INTERACTIVE):
            raise DeviceError(f"--plot needs a display; matplotlib chose the non-GUI backend {backend!r}")
        self._plt = plt
        self.redraw_interval = redraw_interval
        self.commanded = np.zeros((history, 3))
        self.error = np.zeros((history, 3))
        self.figure, (left, right) = plt.subplots(1, 2, figsize=(9.0, 3.5), num="mjteleop marker input")
        steps = np.arange(-history + 1, 1)
        self._lines = []
        for axis, data, title, unit in ((left, self.commanded, "input", "twist"), (right, self.error, "error", "mm")):
            for column, name in enumerate(AXES):
                (line,) = axis.plot(steps, data[:, column], label=name)
                self._lines.append((line, data, column))
            axis.set_title(title)
            axis.set_xlabel("step")
            axis.set_ylabel(unit)
            axis.legend(loc="upper left")
        left.set_ylim(-1.05, 1.05)
        self.figure.tight_layout()
        self._drawn = -math.inf
        if show:
            plt.show(block=False)

    def update(self, twist: np.ndarray, error: np.ndarray) -> None:
        """Append one step: the commanded twist (6,) and the tracking error (3,) in metres."""
        self.commanded[:-1] = self.commanded[1:]
        self.commanded[-1] = twist[:3]
        self.error[:-1] = self.error[1:]
        self.error[-1] = error
        self.error[-1] *= 1000.0
        now = time.monotonic()
        if now - self._drawn >= self.redraw_interval:
            self._drawn = now
            self.draw()

    def draw(self) -> None:
        """Redraw the window with the current data."""
        for line, data, column in self._lines:
            line.set_ydata(data[:, column])
        right = self.figure.axes[1]
        span = max(1.0, float(np.abs(self.error).max()) * 1.1)
        right.set_ylim(-span, span)
        self.figure.canvas.draw_idle()
        self.figure.canvas.flush_events()

    def close(self) -> None:
        """Close the window; safe to call twice."""
        self._plt.close(self.figure)
