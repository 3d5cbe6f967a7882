"""Showing the simulation: the native viewer, the offscreen renderer and video files.

Modules are imported by :func:`open_display` only when needed, so ``--render none`` loads no
viewer and no renderer.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from mjteleop.errors import MjteleopError

if TYPE_CHECKING:
    from mjteleop.devices.device import Device
    from mjteleop.display.native import NativeViewer
    from mjteleop.display.offscreen import OffscreenVideo
    from mjteleop.env import TeleopEnv

RENDER_MODES = ("native", "offscreen", "none")


class DisplayError(MjteleopError):
    """A display cannot be opened, or does not fit the other choices (device, camera, video)."""


def prepare_gl(mode: str) -> None:
    """Call before MuJoCo is imported: on Linux, offscreen rendering uses EGL (no display needed)
    unless ``MUJOCO_GL`` already says otherwise."""
    if mode == "offscreen" and sys.platform.startswith("linux") and not os.environ.get("MUJOCO_GL"):
        os.environ["MUJOCO_GL"] = "egl"


def prepare_headless_gl() -> None:
    """Call before MuJoCo is imported: on Linux without a display (no ``DISPLAY``, no
    ``WAYLAND_DISPLAY``), offscreen rendering uses EGL unless ``MUJOCO_GL`` already says otherwise."""
    headless = not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if headless and sys.platform.startswith("linux") and not os.environ.get("MUJOCO_GL"):
        os.environ["MUJOCO_GL"] = "egl"


def viewer_window_system(environ: Mapping[str, str] | None = None, platform: str | None = None) -> str:
    """The window system of the viewer window: "x11", "wayland", "cocoa" or "win32".

    In a Wayland session with XWayland (``DISPLAY`` set too) the viewer is an X11 window, so
    that the keyboard's pynput hook, which hears X11 clients only, sees its keys; a native
    Wayland window only where there is no XWayland, or where ``PYGLFW_LIBRARY_VARIANT`` asks.
    """
    environ = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    if platform == "darwin":
        return "cocoa"
    if platform == "win32":
        return "win32"
    chosen = environ.get("PYGLFW_LIBRARY_VARIANT", "").lower()
    if chosen in ("x11", "wayland"):
        return chosen
    if environ.get("WAYLAND_DISPLAY") and not environ.get("DISPLAY"):
        return "wayland"
    return "x11"


def prepare_viewer() -> str:
    """Call before MuJoCo is imported: point pyGLFW at the library of :func:`viewer_window_system`
    (its own default follows ``XDG_SESSION_TYPE``, which would make a native Wayland window even
    where XWayland is there). Returns the window system."""
    system = viewer_window_system()
    if system in ("x11", "wayland"):
        os.environ["PYGLFW_LIBRARY_VARIANT"] = system
    return system


def open_display(
    mode: str,
    env: TeleopEnv,
    device: Device,
    camera: str | None = None,
    video: str | Path | None = None,
) -> NativeViewer | OffscreenVideo | None:
    """The display for ``mode`` ("native", "offscreen" or "none"); close it when the session ends."""
    from mjteleop.devices.mouse import MouseTarget

    if video is not None and mode != "offscreen":
        raise DisplayError("--video records the offscreen renderer: use it with --render offscreen")
    if isinstance(device, MouseTarget) and mode != "native":
        raise DisplayError("the mouse device drags a target in the viewer window: use --render native")
    if mode == "native":
        from mjteleop.display.native import NativeViewer

        return NativeViewer(env, device, camera)
    if mode == "offscreen":
        from mjteleop.display.offscreen import DEFAULT_CAMERA, OffscreenVideo

        if video is None:
            raise DisplayError("--render offscreen writes a video: add --video OUT.mp4")
        return OffscreenVideo(env, video, camera or DEFAULT_CAMERA)
    if mode == "none":
        if camera is not None:
            from mjteleop.display.camera import camera_id

            camera_id(env.model, camera)  # a wrong name is still an error worth seeing
        return None
    raise DisplayError(f"unknown render mode {mode!r}; choose one of: {', '.join(RENDER_MODES)}")
