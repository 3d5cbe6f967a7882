"""The native MuJoCo viewer in a real X window under Xvfb: screenshots, keys, a real mouse drag, closing.

Each session runs in a subprocess with a timeout (a process may hang after its viewer closed, facts
section 6). Screenshots are ``xwd -root`` converted by ImageMagick; the window is closed the way a
window manager's close button does it (a WM_DELETE_WINDOW message).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from mjteleop.display.drag_target import drag_target_scene

SCREEN = (1280, 960)
OVERLAY_ROWS = 170  # the status and help text boxes sit in the window's top rows
WAIT = 600.0  # s: a bound for a window to appear or draw, far beyond what a loaded machine needs; waits end sooner


def _imagemagick() -> list[str]:
    """The real ImageMagick converter (a stand-in ``convert`` may come first on PATH)."""
    for name in ("magick", "convert"):
        for folder in os.environ.get("PATH", "").split(os.pathsep):
            exe = Path(folder) / name
            if exe.is_file() and os.access(exe, os.X_OK):
                probe = subprocess.run([exe, "-version"], capture_output=True, text=True, timeout=30)
                if "ImageMagick" in probe.stdout:
                    return [str(exe)]
    pytest.fail("ImageMagick is missing: apt-get install imagemagick")


@pytest.fixture(scope="module")
def xserver():
    """A fresh Xvfb server; yields the environment for processes that should use it."""
    if shutil.which("Xvfb") is None:
        pytest.skip("needs an X server for a real window: apt-get install xvfb")
    for tool, package in (("xdotool", "xdotool"), ("xwd", "x11-apps")):
        if shutil.which(tool) is None:
            pytest.fail(f"{tool} is missing: apt-get install {package}")
    read_fd, write_fd = os.pipe()
    server = subprocess.Popen(
        ["Xvfb", "-displayfd", str(write_fd), "-screen", "0", f"{SCREEN[0]}x{SCREEN[1]}x24", "-nolisten", "tcp"],
        pass_fds=(write_fd,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    os.close(write_fd)
    with os.fdopen(read_fd) as pipe:
        number = pipe.readline().strip()
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "WAYLAND_DISPLAY")}
    env["DISPLAY"] = f":{number}"
    yield env
    server.terminate()
    server.wait(timeout=10)


@contextlib.contextmanager
def reaped(proc: subprocess.Popen):  # noqa: ANN201 - a context manager
    """Run the block; whatever happens in it, leave no viewer process behind."""
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


class Screen:
    """xdotool, screenshots and window closing on one X display."""

    def __init__(self, env: dict[str, str], folder: Path) -> None:
        self.env, self.folder, self.shots = env, folder, 0
        self.convert = _imagemagick()

    def run(self, *args: str) -> str:
        return subprocess.run(args, env=self.env, check=True, capture_output=True, text=True, timeout=30).stdout

    def wait_for_window(self, proc: subprocess.Popen, timeout: float = WAIT) -> tuple[int, int, int, int, int]:
        """(id, x, y, width, height) of the viewer window once it is mapped."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            assert proc.poll() is None, proc.communicate()[1]
            found = subprocess.run(["xdotool", "search", "--onlyvisible", "--name", "^MuJoCo"], env=self.env,
                                   capture_output=True, text=True, timeout=30).stdout.split()
            if found:
                wid = int(found[0])
                shell = self.run("xdotool", "getwindowgeometry", "--shell", str(wid))
                geometry = dict(line.split("=") for line in shell.split())
                return wid, *(int(geometry[k]) for k in ("X", "Y", "WIDTH", "HEIGHT"))
            time.sleep(0.2)
        raise AssertionError("the viewer window did not appear")

    def shot(self, window: tuple[int, int, int, int, int]) -> np.ndarray:
        """RGB pixels of the window, from a screenshot of the whole screen."""
        self.shots += 1
        xwd, png = self.folder / f"shot{self.shots}.xwd", self.folder / f"shot{self.shots}.png"
        self.run("xwd", "-root", "-silent", "-out", str(xwd))
        self.run(*self.convert, str(xwd), str(png))
        _, x, y, w, h = window
        return iio.imread(png, mode="RGB")[y : y + h, x : x + w].astype(np.int16)  # RGB even while the screen is one colour

    def shot_until(self, window: tuple[int, int, int, int, int], ready, timeout: float = WAIT) -> np.ndarray:
        """Screenshots of the window until ``ready(pixels)``: waits for the drawing, not for a fixed time."""
        end = time.monotonic() + timeout
        while True:
            pixels = self.shot(window)
            if ready(pixels) or time.monotonic() > end:
                return pixels  # the caller's assertion says what was not drawn
            time.sleep(0.3)

    def close(self, wid: int, proc: subprocess.Popen) -> tuple[int, float]:
        """Close the window as a window manager's close button does: (requests sent, seconds to exit).

        On a fresh Xvfb, GLFW now and then lets a close request pass unseen (a person would click
        again), so the request is repeated every 2 s, for at most 120 s.
        """
        start = time.monotonic()
        for sent in range(1, 61):
            self._send_close(wid)
            try:
                proc.wait(timeout=2.0)
                return sent, time.monotonic() - start
            except subprocess.TimeoutExpired:
                continue
        raise AssertionError("the session did not end after 60 close requests")

    def _send_close(self, wid: int) -> None:
        from Xlib import X, display, protocol

        conn = display.Display(self.env["DISPLAY"])
        window = conn.create_resource_object("window", wid)
        message = protocol.event.ClientMessage(
            window=window, client_type=conn.intern_atom("WM_PROTOCOLS"),
            data=(32, [conn.intern_atom("WM_DELETE_WINDOW"), X.CurrentTime, 0, 0, 0]),
        )
        window.send_event(message, event_mask=X.NoEventMask)
        conn.flush()
        conn.close()


@pytest.fixture
def screen(xserver, tmp_path):
    return Screen(xserver, tmp_path)


def not_blank(pixels: np.ndarray) -> None:
    colours = np.unique(pixels.reshape(-1, 3), axis=0).shape[0]
    assert pixels.std() > 20 and colours > 500, (pixels.std(), colours)


def test_viewer_shows_the_moving_arm_toggles_help_and_closes_cleanly(screen):
    proc = subprocess.Popen(
        [sys.executable, "-m", "mjteleop", "lift", "--device", "scripted", "--episodes", "1000", "--seed", "1"],
        env=screen.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    right = slice(None)  # set from the window's width below
    bright = lambda img: int((img[:OVERLAY_ROWS, right].min(axis=2) > 200).sum())  # noqa: E731
    with reaped(proc):
        window = screen.wait_for_window(proc)
        wid, _, _, width, height = window
        # The right quarter of the top rows: the help box is right-aligned there, and the arm, which
        # can rise into the top rows further left, never reaches it (a screenshot there was flaky).
        right = slice(3 * width // 4, width)
        # Each wait is for something to be drawn, however slowly a loaded machine draws it.
        first = screen.shot_until(window, _is_scene)
        second = screen.shot_until(window, lambda img: _moved(first, img) > 0.002)
        screen.run("xdotool", "mousemove", "--window", str(wid), str(width // 2), str(height // 2))
        screen.run("xdotool", "key", "F9")  # XTEST, to the focused window, like a real key press
        with_help = screen.shot_until(window, lambda img: bright(img) > bright(second) + 100)
        requests, exit_seconds = screen.close(wid, proc)
        out, err = proc.communicate(timeout=60)

    assert proc.returncode == 0 and "Traceback" not in err, err
    episodes = [line for line in out.splitlines() if line.startswith("episode ")]
    assert episodes and episodes[-1].endswith("(quit)"), out  # the close ended the running episode
    assert f"{len(episodes)} episodes, success rate" in out  # and the finished ones were kept

    not_blank(first)
    print(f"\nviewer: {_moved(first, second):.2%} of the scene's pixels changed between two screenshots; "
          f"closed after {requests} close request(s), exit {exit_seconds:.2f} s after the first")
    assert _moved(first, second) > 0.002  # the arm moved (text rows excluded)
    print(f"bright help pixels: {bright(with_help)} with F9, {bright(second)} before")
    assert bright(with_help) > bright(second) + 100  # F9 put the help text in the top right corner


def _is_scene(pixels: np.ndarray) -> bool:
    colours = np.unique(pixels.reshape(-1, 3), axis=0).shape[0]
    return bool(pixels.std() > 20 and colours > 500)


def _moved(a: np.ndarray, b: np.ndarray) -> float:
    """Share of the scene's pixels (text rows excluded) that differ between two screenshots."""
    return float((np.abs(a[OVERLAY_ROWS:] - b[OVERLAY_ROWS:]).max(axis=2) > 30).mean())


DRIVER = textwrap.dedent("""
    import json
    from mjteleop.devices.mouse import MouseTarget
    from mjteleop.display.drag_target import drag_target_scene
    from mjteleop.display.native import NativeViewer
    from mjteleop.env import TeleopEnv
    from mjteleop.session import Session

    env = TeleopEnv("lift", scene=drag_target_scene("lift"))
    device = MouseTarget()
    viewer = NativeViewer(env, device, camera="frontview")
    start = env.reset(0)["robot0_eef_pos"].copy()
    session = Session(env, device, max_fr=20, display=viewer)
    results = session.run(1, seed=0)
    viewer.close()
    marker = viewer.view.mocap_pos[viewer.drag.mocap_id]
    print(json.dumps({"start": start.tolist(), "tcp": env.obs["robot0_eef_pos"].tolist(), "marker": marker.tolist(),
                      "sim_marker": env.data.mocap_pos[0].tolist(), "gripper": device.command.gripper,
                      "ended_by": results[0].ended_by}))
""")


def pixel_of(model: mujoco.MjModel, camera: str, point: np.ndarray, width: int, height: int) -> tuple[int, int]:
    """Where a world point appears in a window showing a fixed camera."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cam = model.camera(camera).id
    local = data.cam_xmat[cam].reshape(3, 3).T @ (point - data.cam_xpos[cam])
    focal = (height / 2) / np.tan(np.radians(model.cam_fovy[cam]) / 2)
    return round(width / 2 + focal * local[0] / -local[2]), round(height / 2 - focal * local[1] / -local[2])


def test_a_real_mouse_drag_moves_the_target_and_the_arm_follows(screen):
    # The pointer starts off the window (an earlier test may have left it where this window opens), so the drag
    # below begins as a person's does: the pointer enters the window, then the button goes down.
    screen.run("xdotool", "mousemove", str(SCREEN[0] - 1), str(SCREEN[1] - 1))
    proc = subprocess.Popen([sys.executable, "-c", DRIVER], env=screen.env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    with reaped(proc):
        window = screen.wait_for_window(proc)
        wid, _, _, width, height = window
        screen.shot_until(window, _is_scene)  # the viewer draws, so it also takes the mouse
        model = drag_target_scene("lift").model
        home = model.body("mjteleop_drag_target").pos
        x, y = pixel_of(model, "frontview", home, width, height)
        xdo = lambda *args: screen.run("xdotool", *args)  # noqa: E731
        xdo("mousemove", "--window", str(wid), str(x), str(y))
        xdo("keydown", "ctrl")
        xdo("mousedown", "3")
        for _ in range(10):  # Ctrl + right drag, 100 px to the left: the camera's -x is the world's -y
            xdo("mousemove_relative", "--", "-10", "0")
            time.sleep(0.05)
        xdo("mouseup", "3")
        xdo("keyup", "ctrl")
        time.sleep(4.0)  # the arm catches up (a loaded machine runs the 20 Hz loop behind real time)
        xdo("key", "Return")  # toggle the gripper: closed
        time.sleep(0.5)
        screen.close(wid, proc)
        out, err = proc.communicate(timeout=30)

    assert proc.returncode == 0 and "Traceback" not in err, err
    report = json.loads(out.splitlines()[-1])
    start, tcp, marker = (np.array(report[k]) for k in ("start", "tcp", "marker"))
    print(f"\nmouse drag: marker moved {np.round((marker - start) * 1e3, 1)} mm, TCP {np.linalg.norm(tcp - marker) * 1e3:.2f} mm from it")
    assert marker[1] - start[1] < -0.05 and abs(marker[0] - start[0]) < 0.01  # dragged along -y
    assert np.linalg.norm(tcp - marker) < 0.005  # the arm followed
    assert np.allclose(report["sim_marker"], start, atol=1e-6)  # the simulation's own mocap never moved
    assert report["gripper"] == 1.0 and report["ended_by"] == "quit"
