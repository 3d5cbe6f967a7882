"""3Dconnexion SpaceMouse over raw HID (optional ``hidapi`` package: ``mjteleop[spacemouse]``).

Two report layouts exist. Older devices (SpaceNavigator, SpaceMouse Compact, SpaceMouse Pro,
SpacePilot) send translation in report 1 and rotation in report 2, three little-endian int16
each; newer ones (SpaceMouse Wireless, Pro Wireless, Enterprise, Universal Receiver) send all six
in one 12-byte report 1. Report 3 carries the buttons as a bit mask. :func:`decode_report` tells
them apart by report id and length, so it needs no product table.
"""

from __future__ import annotations

import struct
from typing import NamedTuple, Protocol

import numpy as np

from mjteleop.command import Command, Event
from mjteleop.devices.device import Device, DeviceError, Observation

PRODUCTS: dict[tuple[int, int], str] = {
    (0x046D, 0xC625): "SpacePilot",
    (0x046D, 0xC626): "SpaceNavigator",
    (0x046D, 0xC627): "SpaceExplorer",
    (0x046D, 0xC628): "SpaceNavigator for Notebooks",
    (0x046D, 0xC629): "SpacePilot Pro",
    (0x046D, 0xC62B): "SpaceMouse Pro",
    (0x256F, 0xC62E): "SpaceMouse Wireless (cable)",
    (0x256F, 0xC62F): "SpaceMouse Wireless",
    (0x256F, 0xC631): "SpaceMouse Pro Wireless (cable)",
    (0x256F, 0xC632): "SpaceMouse Pro Wireless",
    (0x256F, 0xC633): "SpaceMouse Enterprise",
    (0x256F, 0xC635): "SpaceMouse Compact",
    (0x256F, 0xC652): "3Dconnexion Universal Receiver",
}
FULL_SCALE = 350.0  # counts at full deflection on these devices
LEFT_BUTTON, RIGHT_BUTTON = 0x01, 0x02
# Device HID frame: x right, y toward the user, z down; rotations right-handed about those axes.
# Robot base frame with the user behind the robot: +x forward = -y_hid, +y left = -x_hid,
# +z up = -z_hid; the same proper rotation maps the rotation axes.
_HID_TO_ROBOT = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


class HidReport(NamedTuple):
    """What one HID input report says; None for the parts it does not carry."""

    translation: tuple[int, int, int] | None = None
    rotation: tuple[int, int, int] | None = None
    buttons: int | None = None


class HidDevice(Protocol):
    """The part of ``hid.device`` (hidapi) the SpaceMouse uses."""

    def read(self, max_length: int, timeout_ms: int = 0) -> list[int]: ...

    def close(self) -> None: ...


def decode_report(data: bytes | bytearray | list[int]) -> HidReport:
    """Decode one HID input report (report id first) from any supported 3Dconnexion device."""
    data = bytes(data)
    if len(data) >= 13 and data[0] == 1:
        values = struct.unpack_from("<6h", data, 1)
        return HidReport(translation=values[:3], rotation=values[3:])
    if len(data) >= 7 and data[0] == 1:
        return HidReport(translation=struct.unpack_from("<3h", data, 1))
    if len(data) >= 7 and data[0] == 2:
        return HidReport(rotation=struct.unpack_from("<3h", data, 1))
    if len(data) >= 2 and data[0] == 3:
        return HidReport(buttons=int.from_bytes(data[1:], "little"))
    return HidReport()


def open_spacemouse() -> tuple[HidDevice, str]:
    """Open the first 3Dconnexion device hidapi finds; returns the handle and the product name."""
    try:
        import hid
    except ImportError:
        raise DeviceError("the SpaceMouse needs hidapi: pip install 'mjteleop[spacemouse]'") from None
    entries = hid.enumerate()
    found = [e for e in entries if (e["vendor_id"], e["product_id"]) in PRODUCTS]
    if not found:
        raise DeviceError(f"no 3Dconnexion SpaceMouse found (hidapi sees {len(entries)} HID devices)")
    # A receiver exposes several interfaces: prefer the multi-axis controller (page 1, usage 8).
    found.sort(key=lambda e: (e.get("usage_page"), e.get("usage")) != (1, 8))
    entry = found[0]
    name = PRODUCTS[(entry["vendor_id"], entry["product_id"])]
    handle = hid.device()
    try:
        handle.open_path(entry["path"])
    except OSError as error:
        raise DeviceError(
            f"cannot open {name} at {entry['path'].decode(errors='replace')}: {error}"
            " (on Linux, allow access to its /dev/hidraw node with a udev rule)"
        ) from None
    handle.set_nonblocking(1)
    return handle, name


REWIND_KEY = "6"  # not a MuJoCo viewer key


class SpaceMouse(Device):
    """A 3Dconnexion 6-DoF mouse: push/pull the cap to move, tilt/twist it to rotate.

    In the robot base frame seen from behind the robot: push forward = +x, push left = +y,
    pull up = +z; tilt right = +roll (about x), tilt forward = +pitch (about y), twist
    counter-clockwise = +yaw (about z). Left button toggles the gripper, right button resets the
    episode. ``hid_device`` is an already opened hidapi handle; by default the first device found.
    """

    name = "spacemouse"

    def __init__(
        self,
        pos_sensitivity: float = 1.0,
        rot_sensitivity: float = 1.0,
        *,
        hid_device: HidDevice | None = None,
        product_name: str = "SpaceMouse",
    ) -> None:
        super().__init__(pos_sensitivity, rot_sensitivity)
        if hid_device is None:
            hid_device, product_name = open_spacemouse()
        self._hid: HidDevice | None = hid_device
        self._product = product_name
        self._raw = np.zeros(6)  # hid frame: translation then rotation, in counts
        self._scaled = np.zeros(6)
        self._linear = np.zeros(3)
        self._angular = np.zeros(3)
        self._buttons = 0
        self._pending = Event.NONE  # viewer key presses since the last read

    def read(self, observation: Observation) -> Command:
        """Drain every pending HID report, then map the latest axes into the twist."""
        command = self.command
        command.events, self._pending = self._pending, Event.NONE
        if self._hid is None:
            return command
        try:
            report = self._hid.read(64, 0)
            while report:
                self._apply(decode_report(report))
                report = self._hid.read(64, 0)
        except OSError:  # unplugged: stop at once
            self._hid = None
            command.twist[:] = 0.0
            return command
        np.multiply(self._raw, 1.0 / FULL_SCALE, out=self._scaled)
        np.clip(self._scaled, -1.0, 1.0, out=self._scaled)
        np.matmul(_HID_TO_ROBOT, self._scaled[:3], out=self._linear)
        np.matmul(_HID_TO_ROBOT, self._scaled[3:], out=self._angular)
        self._set_twist(self._linear, self._angular)
        return command

    def close(self) -> None:
        """Close the HID handle; safe to call twice."""
        if self._hid is not None:
            self._hid.close()
            self._hid = None

    @property
    def connected(self) -> bool:
        """False once a read failed (device unplugged)."""
        return self._hid is not None

    @property
    def status(self) -> str:
        """Product name, or a notice that the device is gone."""
        if self._hid is None:
            return f"{self.name}: {self._product} unplugged, restart to reconnect"
        return f"{self.name}: {self._product}"

    def bindings(self) -> list[tuple[str, str]]:
        """Cap motions and buttons, in the robot base frame seen from behind."""
        return [
            ("push cap forward / back", "move forward, away from the base (+x) / back"),
            ("push cap left / right", "move left (+y) / right"),
            ("pull cap up / push down", "move up (+z) / down"),
            ("tilt cap right / left", "roll about +x: right side down / left side down"),
            ("tilt cap forward / back", "pitch about +y: tool tips forward/down / back/up"),
            ("twist cap counter-clockwise / clockwise", "yaw about +z / opposite"),
            ("left button", "toggle gripper"),
            ("right button", "reset episode"),
            (REWIND_KEY, "rewind 1 s (a key in the viewer window)"),
        ]

    def key_pressed(self, key: str) -> bool:
        """The viewer key that rewinds (the cap has only two buttons, both taken)."""
        if key != REWIND_KEY:
            return False
        self._pending |= Event.REWIND
        return True

    def _apply(self, report: HidReport) -> None:
        if report.translation is not None:
            self._raw[:3] = report.translation
        if report.rotation is not None:
            self._raw[3:] = report.rotation
        if report.buttons is not None:
            pressed = report.buttons & ~self._buttons
            self._buttons = report.buttons
            if pressed & LEFT_BUTTON:
                self.command.gripper = -self.command.gripper
            if pressed & RIGHT_BUTTON:
                self.command.events |= Event.RESET
