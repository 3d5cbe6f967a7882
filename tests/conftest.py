"""Test-wide settings: offscreen rendering through EGL, SDL without a screen, no network."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import pytest  # noqa: E402  (after the settings above: SDL reads them when it starts)


@pytest.fixture
def xbox():
    """A virtual Xbox 360 controller in SDL and the Gamepad device reading it: (pad, device)."""
    from virtual_gamepad import VirtualGamepad

    from mjteleop.devices.gamepad import Gamepad

    pad = VirtualGamepad(name="Xbox 360 Controller").attach()
    device = Gamepad()
    yield pad, device
    device.close()
    pad.detach()
