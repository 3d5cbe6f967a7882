"""The optional live plot of commanded input and tracking error (``--plot``)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from mjteleop.devices.device import DeviceError
from mjteleop.devices.marker.plot import LivePlot


def test_plot_draws_the_last_steps_of_input_and_error_in_mm(tmp_path):
    plot = LivePlot(history=10, redraw_interval=0.0, show=False)
    for step in range(15):
        plot.update(np.array([0.1 * step, -0.2, 0.0, 0.0, 0.0, 0.0]), np.array([0.001 * step, 0.0, -0.002]))
    lines = [line for axis in plot.figure.axes for line in axis.get_lines()]
    np.testing.assert_allclose(lines[0].get_ydata(), 0.1 * np.arange(5, 15))
    np.testing.assert_allclose(lines[3].get_ydata(), np.arange(5, 15))  # mm
    np.testing.assert_allclose(lines[5].get_ydata(), np.full(10, -2.0))
    assert plot.figure.axes[1].get_ylim()[1] >= 14.0
    path = tmp_path / "plot.png"
    plot.figure.savefig(path)
    assert path.stat().st_size > 10_000
    plot.close()
    plot.close()


def test_redraws_are_throttled():
    plot = LivePlot(history=10, redraw_interval=3600.0, show=False)
    draws = []
    plot.draw = lambda: draws.append(1)
    for _ in range(50):
        plot.update(np.zeros(6), np.zeros(3))
    assert len(draws) == 1
    plot.close()


def test_a_plot_window_needs_a_gui_backend():
    with pytest.raises(DeviceError, match="--plot needs a display; matplotlib chose the non-GUI backend 'agg'"):
        LivePlot(show=True)


def test_without_matplotlib_it_is_a_one_line_device_error():
    script = textwrap.dedent(
        """
        import sys
        sys.modules["matplotlib"] = None
        from mjteleop.devices.device import DeviceError
        from mjteleop.devices.marker.plot import LivePlot
        try:
            LivePlot()
        except DeviceError as error:
            print(error, file=sys.stderr)
            sys.exit(2)
        """
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert result.stderr.splitlines() == ["--plot needs matplotlib >= 3.9: pip install 'mjteleop[plot]'"]


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs Xvfb")
def test_a_real_window_opens_and_updates_under_xvfb():
    script = textwrap.dedent(
        """
        import numpy as np
        from mjteleop.devices.marker.plot import LivePlot
        plot = LivePlot(history=30, redraw_interval=0.0)
        window = plot.figure.canvas.manager.window
        for step in range(40):
            plot.update(np.full(6, 0.01 * step), np.full(3, 0.0005 * step))
        window.update()
        print(plot._plt.get_backend(), window.winfo_ismapped(), window.winfo_width() > 300,
              plot.figure.axes[0].get_lines()[0].get_ydata()[-1])
        plot.close()
        """
    )
    env = dict(os.environ, MPLBACKEND="TkAgg")
    result = subprocess.run(
        ["xvfb-run", "-a", sys.executable, "-c", script], capture_output=True, text=True, timeout=120, env=env
    )
    assert result.returncode == 0, result.stderr
    backend, mapped, wide, last = result.stdout.split()
    assert backend.lower() == "tkagg" and mapped == "1" and wide == "True"
    assert float(last) == pytest.approx(0.39)
