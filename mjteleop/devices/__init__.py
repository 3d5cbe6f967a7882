"""Input devices: each turns operator input into a :class:`~mjteleop.command.Command`.

Devices are imported lazily by :func:`make_device`, so a session pays only for the one it uses
and optional extras (hidapi, pynput, OpenCV) are needed only by their own device.
"""

from __future__ import annotations

from typing import Any

from mjteleop.devices.device import Device, DeviceError, Observation

DEVICES = ("scripted", "xbox", "gamepad", "keyboard", "spacemouse", "mouse", "marker")


def make_device(
    name: str,
    *,
    task: str = "lift",
    seed: int | None = 0,
    pos_sensitivity: float = 1.0,
    rot_sensitivity: float = 1.0,
    **options: Any,
) -> Device:
    """Open the device called ``name``; ``options`` are that device's own settings.

    ``viewer`` (the window system of a viewer window that will forward its key presses, see
    :func:`mjteleop.display.viewer_window_system`, or None) lets the keyboard fall back to them.
    """
    sensitivity = {"pos_sensitivity": pos_sensitivity, "rot_sensitivity": rot_sensitivity}
    if name == "scripted":
        from mjteleop.devices.scripted import ScriptedExpert

        return ScriptedExpert(task, seed=seed, **sensitivity)
    if name in ("xbox", "gamepad"):
        from mjteleop.devices.gamepad import Gamepad

        return Gamepad(by_type=name == "gamepad", mapping_file=options.get("mapping"), **sensitivity)
    if name == "keyboard":
        from mjteleop.devices.keyboard import Keyboard

        return Keyboard(mapping_file=options.get("mapping"), viewer=options.get("viewer"), **sensitivity)
    if name == "spacemouse":
        from mjteleop.devices.spacemouse import SpaceMouse

        return SpaceMouse(**sensitivity)
    if name == "mouse":
        from mjteleop.devices.mouse import MouseTarget

        return MouseTarget(**sensitivity)
    if name == "marker":
        from mjteleop.devices.marker import MarkerDevice

        return MarkerDevice.open(
            camera_id=options.get("camera_id", 0),
            video=options.get("marker_video"),
            calibration=options.get("marker_calibration"),
            plot=options.get("plot", False),
            **sensitivity,
        )
    raise DeviceError(f"unknown device {name!r}; choose one of: {', '.join(DEVICES)}")


__all__ = ["DEVICES", "Device", "DeviceError", "Observation", "make_device"]
