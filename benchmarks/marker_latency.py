"""Marker device timing: detection per frame, a whole read(), and the one-euro filter's lag.

Run: python benchmarks/marker_latency.py  (uses the synthetic scenes of tests/marker_scene.py)
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from marker_scene import Camera, render, tool  # noqa: E402

from mjteleop.devices.marker.detector import MarkerDetector  # noqa: E402
from mjteleop.devices.marker.device import MarkerDevice  # noqa: E402
from mjteleop.devices.marker.filter import OneEuroFilter, RotationFilter  # noqa: E402
from mjteleop.devices.marker.source import SequenceSource  # noqa: E402


def per_call(function, repeats: int) -> float:
    """Median wall time (ms) of ``function()``."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return 1000 * float(np.median(times))


def lag(speed: float, rate: float, rotation: bool = False) -> float:
    """Steady-state delay (ms) of the filter behind a constant-speed motion sampled at ``rate`` Hz."""
    from marker_scene import rotation as turn, rotvec

    smoother = RotationFilter() if rotation else OneEuroFilter()
    for step in range(400):
        t = step / rate
        sample = turn([0.0, 0.0, speed * t]) if rotation else np.array([speed * t, 0.0, 0.0])
        value = smoother(sample, t)
    behind = np.linalg.norm(rotvec(sample @ value.T)) if rotation else sample[0] - value[0]
    return 1000 * behind / speed


def main() -> None:
    for camera in (Camera(), Camera(width=1280, height=720, f=900.0)):
        image = render(camera, tool([0.0, 0.02, 0.45]), noise=2.0)
        detector = MarkerDetector(camera.calibration())
        detect = per_call(lambda: detector.detect(image), 50)
        images = [image] * 60
        device = MarkerDevice(SequenceSource(images), camera.calibration())
        read = per_call(lambda: device.read({}), 50)
        print(f"{camera.width}x{camera.height}: detect 3 markers {detect:.2f} ms, device.read {read:.2f} ms")
    for rate in (20.0, 30.0):
        position = ", ".join(f"{v} m/s {lag(v, rate):.0f} ms" for v in (0.02, 0.05, 0.1, 0.2, 0.5))
        turning = ", ".join(f"{w} rad/s {lag(w, rate, rotation=True):.0f} ms" for w in (0.2, 0.5, 1.0, 2.0))
        print(f"filter lag at {rate:g} Hz: position {position}; rotation {turning}")


if __name__ == "__main__":
    main()
