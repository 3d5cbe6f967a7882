"""The MuJoCo viewer window (``--render native``): the scene, the IK target and the session's status.

The viewer is :func:`mujoco.viewer.launch_passive`: the session steps the physics and calls
:meth:`NativeViewer.render` once per control step, which draws the ghost target and the leash
into the viewer's ``user_scn`` and syncs. The viewer shows a copy of the simulation data, made
each frame, so nothing done in the window (dragging the mouse target, pushing a body, the
viewer's reset or sliders) changes the simulation: only the device does, through its actions. The status text goes to the viewer from a small thread,
because ``set_texts`` waits for the viewer to draw a frame (~0.2 s with a software renderer). The session's own keys are
F9 (help), and Enter / Backspace while an episode waits for review (keep / discard); every
other key press goes to the device's ``key_pressed`` (the mouse and marker devices use it, and the
keyboard where pynput cannot hear keys). Closing the window
ends the session.
"""

from __future__ import annotations

import os
import threading
import time
import warnings

import mujoco
import mujoco.viewer
import numpy as np

from mjteleop.devices.device import Device
from mjteleop.devices.mouse import MouseTarget
from mjteleop.display import DisplayError, viewer_window_system
from mjteleop.display.camera import camera_id
from mjteleop.display.drag_target import DragTarget
from mjteleop.display.markers import TargetMarkers
from mjteleop.display.overlay import DISCARD_KEY, HELP_KEY, KEEP_KEY, help_columns, status_columns
from mjteleop.env import TeleopEnv
from mjteleop.session import LoopStatus

# The free camera's first view: the table from the front right, the arm on the left.
TEXT_PERIOD = 0.25  # s between status text updates
DEFAULT_VIEW = {"lookat": np.array([-0.2, 0.0, 1.0]), "distance": 1.8, "azimuth": 145.0, "elevation": -22.0}


class NoDisplayError(DisplayError):
    """No window can be opened (no X server, no GL)."""


def _key_names() -> dict[int, str]:
    """GLFW key codes -> the names devices use (pynput's spelling: ``enter``, ``page_down``, ``f9``)."""
    import glfw

    names = {code: chr(code).lower() for code in range(glfw.KEY_SPACE + 1, glfw.KEY_GRAVE_ACCENT + 1)}
    names.update({glfw.KEY_F1 + i: f"f{i + 1}" for i in range(25)})
    names.update({
        glfw.KEY_ENTER: "enter", glfw.KEY_KP_ENTER: "enter", glfw.KEY_SPACE: "space", glfw.KEY_TAB: "tab",
        glfw.KEY_BACKSPACE: "backspace", glfw.KEY_ESCAPE: "esc", glfw.KEY_INSERT: "insert",
        glfw.KEY_DELETE: "delete", glfw.KEY_HOME: "home", glfw.KEY_END: "end", glfw.KEY_PAGE_UP: "page_up",
        glfw.KEY_PAGE_DOWN: "page_down", glfw.KEY_UP: "up", glfw.KEY_DOWN: "down", glfw.KEY_LEFT: "left",
        glfw.KEY_RIGHT: "right", glfw.KEY_LEFT_SHIFT: "shift", glfw.KEY_RIGHT_SHIFT: "shift",
    })
    return names


CLI_WAY_OUT = "use --render offscreen --video OUT.mp4, or --render none"


def check_display(way_out: str = CLI_WAY_OUT) -> None:
    """Raise :class:`NoDisplayError` (one line, ending with ``way_out``) if GLFW cannot reach a display."""
    import glfw

    reason = _no_wayland_socket() if viewer_window_system() == "wayland" else None
    if reason is None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # pyGLFW reports its errors as warnings; we report them once
            if glfw.init():
                return
            _, description = glfw.get_error()
        reason = description.decode() if isinstance(description, bytes) else str(description or "GLFW cannot start")
    raise NoDisplayError(
        f"no display for the viewer window ({reason.rstrip('.')}); {way_out}"
    )


def _no_wayland_socket() -> str | None:
    """Why no Wayland compositor can be reached, found before libwayland prints its own lines."""
    name = os.environ.get("WAYLAND_DISPLAY") or "wayland-0"
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if not os.path.isabs(name) and not runtime:
        return f"Wayland: XDG_RUNTIME_DIR is not set, so there is no socket for WAYLAND_DISPLAY={name}"
    socket = name if os.path.isabs(name) else os.path.join(runtime, name)
    return None if os.path.exists(socket) else f"Wayland: no compositor socket at {socket}"


class _TextFeed:
    """Hands the newest overlay text to the viewer from its own thread, a few times a second.

    ``set_texts`` first waits until the viewer has drawn the previous text; calling it rarely
    keeps that wait (and its busy loop) away, and the control loop never waits at all.
    """

    def __init__(self, handle: mujoco.viewer.Handle) -> None:
        self.handle = handle
        self._texts: list | None = None
        self._wake = threading.Event()
        self._stop = False
        self._thread = threading.Thread(target=self._run, name="mjteleop-viewer-text", daemon=True)
        self._thread.start()

    def put(self, texts: list) -> None:
        """Replace the text to show next (older, unshown text is dropped)."""
        self._texts = texts
        self._wake.set()

    def close(self) -> None:
        """Stop after the text in hand, while the viewer can still take it (a viewer that is gone
        releases the waiting call itself when it is destroyed)."""
        self._stop = True
        self._wake.set()
        self._thread.join(timeout=1.0)

    def _run(self) -> None:
        while True:
            self._wake.wait()
            self._wake.clear()
            if self._stop or not self.handle.is_running():
                return
            self.handle.set_texts(self._texts)
            time.sleep(TEXT_PERIOD)  # by then the viewer has taken it: the next call returns at once


class NativeViewer:
    """A passive MuJoCo viewer showing ``env`` with the target, the leash and the status overlay."""

    live = True  # render() hands the viewer this step's state; it draws it with its next frame

    def __init__(self, env: TeleopEnv, device: Device, camera: str | None = None) -> None:
        fixed_camera = camera_id(env.model, camera) if camera is not None else -1
        check_display()
        self.env = env
        self.device = device
        self.task = env.task.name + ("   robosuite OSC controller" if env.osc is not None else "")  # the HUD's task line
        self.markers = TargetMarkers(env)
        self.drag = DragTarget(env.model, device) if isinstance(device, MouseTarget) else None
        self.show_help = False
        self.view = mujoco.MjData(env.model)  # what the viewer shows and its perturbation moves
        mujoco.mj_copyData(self.view, env.model, env.data)
        self._episode = -1
        self._marker = np.zeros(7)
        self._names = _key_names()
        self._reviewing = False
        self._decision: bool | None = None  # set by Enter / Backspace during a review
        self.handle = mujoco.viewer.launch_passive(
            env.model, self.view, key_callback=self._on_key, show_left_ui=False, show_right_ui=False
        )
        # the thread that runs the window; joined on close so the process never exits under it
        self._thread = next((t for t in threading.enumerate() if "_launch_internal" in t.name), None)
        self.texts = _TextFeed(self.handle)
        with self.handle.lock():
            cam = self.handle.cam
            if fixed_camera >= 0:
                cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
                cam.fixedcamid = fixed_camera
            else:
                cam.lookat[:] = DEFAULT_VIEW["lookat"]
                cam.distance = DEFAULT_VIEW["distance"]
                cam.azimuth = DEFAULT_VIEW["azimuth"]
                cam.elevation = DEFAULT_VIEW["elevation"]

    def render(self, status: LoopStatus) -> bool:
        """Draw this step; False once the window has been closed."""
        handle = self.handle
        if not handle.is_running():
            return False
        self._reviewing = status.reviewing
        with handle.lock():
            self._mirror(status.episode)
            scene = handle.user_scn
            scene.ngeom = 0
            self.markers.draw(scene)
            if self.drag is not None:
                self.drag.keep_selected(handle.perturb)
        font, grid = mujoco.mjtFontScale.mjFONTSCALE_150, mujoco.mjtGridPos
        texts = [(font, grid.mjGRID_TOPLEFT, *status_columns(status, self.device, self.task, self.env.task.horizon))]
        if self.show_help:
            texts.append((font, grid.mjGRID_TOPRIGHT, *help_columns(self.device)))
        self.texts.put(texts)
        handle.sync()  # applies the viewer's perturbation: a dragged target moves here
        if self.drag is not None:
            self.drag.feed(self.view)
        return handle.is_running()

    def _mirror(self, episode: int) -> None:
        """Copy the simulation into the viewer's data, keeping the dragged marker within an episode."""
        model, view, drag = self.env.model, self.view, self.drag
        keep = drag is not None and episode == self._episode
        if keep:
            self._marker[:3] = view.mocap_pos[drag.mocap_id]
            self._marker[3:] = view.mocap_quat[drag.mocap_id]
        mujoco.mj_copyData(view, model, self.env.data)
        if keep:
            view.mocap_pos[drag.mocap_id] = self._marker[:3]
            view.mocap_quat[drag.mocap_id] = self._marker[3:]
            mujoco.mj_kinematics(model, view)  # the marker is drawn where it was dragged
        self._episode = episode

    def decision(self) -> bool | None:
        """Keep (Enter, True) or discard (Backspace, False) of the episode under review, once; None if neither."""
        decision, self._decision = self._decision, None
        return decision

    def close(self) -> None:
        """Close the window and wait for the viewer's threads; safe to call twice."""
        self.texts.close()
        self.handle.close()
        if self._thread is not None:
            self._thread.join(timeout=10.0)
            self._thread = None

    def _on_key(self, code: int) -> None:
        """Runs on the viewer's thread for every key press (GLFW reports no releases)."""
        name = self._names.get(code)
        if name == HELP_KEY.lower():
            self.show_help = not self.show_help
        elif self._reviewing and name in (KEEP_KEY.lower(), DISCARD_KEY.lower()):
            self._decision = name == KEEP_KEY.lower()
        elif name is not None:
            self.device.key_pressed(name)
