"""The README's viewer picture: ``mjteleop lift --device scripted`` in the real MuJoCo viewer under Xvfb, one screenshot.

Run: python benchmarks/viewer_screenshot.py [--wait S] [--out docs/viewer.png]. Needs Xvfb, xdotool, xwd and
ImageMagick (apt). It starts a fresh X server, runs the scripted Lift expert in the native viewer (the default
look, the default free camera), waits S seconds into its episodes, and writes the viewer window's pixels.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

import imageio.v3 as iio  # noqa: E402
import numpy as np  # noqa: E402
from test_display_native import SCREEN, Screen, reaped  # noqa: E402


def xvfb() -> tuple[subprocess.Popen, dict[str, str]]:
    """A fresh Xvfb server and the environment of processes that draw on it."""
    read_fd, write_fd = os.pipe()
    server = subprocess.Popen(["Xvfb", "-displayfd", str(write_fd), "-screen", "0", f"{SCREEN[0]}x{SCREEN[1]}x24",
                               "-nolisten", "tcp"], pass_fds=(write_fd,), stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    os.close(write_fd)
    with os.fdopen(read_fd) as pipe:
        number = pipe.readline().strip()
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "WAYLAND_DISPLAY")}
    return server, {**env, "DISPLAY": f":{number}"}


def drawn(screen: Screen, window: tuple[int, int, int, int, int], timeout: float = 120.0) -> np.ndarray:
    """The window's RGB pixels once the scene is drawn (software OpenGL on a busy machine takes a while)."""
    xwd, png = screen.folder / "shot.xwd", screen.folder / "shot.png"
    _, x, y, w, h = window
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        screen.run("xwd", "-root", "-silent", "-out", str(xwd))
        screen.run(*screen.convert, str(xwd), f"PNG24:{png}")  # RGB even while the screen is still black
        pixels = iio.imread(png)[y : y + h, x : x + w, :3]
        if pixels.std() > 20:
            return pixels
        time.sleep(1.0)
    raise SystemExit("the viewer window stayed blank")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--wait", type=float, default=1.0, help="seconds after the window appears (default 1)")
    parser.add_argument("--out", default=str(ROOT / "docs" / "viewer.png"))
    args = parser.parse_args()
    server, env = xvfb()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            screen = Screen(env, Path(tmp))
            command = [sys.executable, "-m", "mjteleop", "lift", "--device", "scripted", "--episodes", "20", "--seed", "1"]
            proc = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            with reaped(proc):
                window = screen.wait_for_window(proc)
                time.sleep(args.wait)
                pixels = drawn(screen, window)
        iio.imwrite(args.out, pixels)
        print(f"{args.out}: {pixels.shape[1]}x{pixels.shape[0]} px of `{' '.join(command[1:])}`")
    finally:
        server.terminate()
        server.wait(timeout=10)


if __name__ == "__main__":
    main()
