"""A virtual game controller inside pygame's own SDL, driven from tests like a real pad.

SDL's virtual joystick driver (facts section 5) makes a device with the standard layout that the
GameController API maps automatically: virtual axis i is SDL controller axis i and virtual button i
is SDL controller button i, so tests address inputs by SDL's names ("leftx", "x", "start").
"""

from __future__ import annotations

import ctypes
import os
from collections.abc import Callable

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import pygame  # noqa: E402

from mjteleop.devices import sdl  # noqa: E402
from mjteleop.devices.gamepad_mapping import SDL_AXES, SDL_BUTTONS  # noqa: E402

_GAMECONTROLLER = 1  # SDL_JOYSTICK_TYPE_GAMECONTROLLER
_RUMBLE_SLOT = 2  # callbacks: Update, SetPlayerIndex, Rumble, RumbleTriggers, SetLED, SendEffect
# int Rumble(void *userdata, Uint16 low_frequency_rumble, Uint16 high_frequency_rumble)
RUMBLE_CALLBACK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_uint16, ctypes.c_uint16)
_NAXES, _NBUTTONS, _NHATS = 6, 15, 1


class _Desc(ctypes.Structure):
    """SDL_VirtualJoystickDesc, version 1 (SDL 2.24+)."""

    _fields_ = [
        ("version", ctypes.c_uint16),
        ("type", ctypes.c_uint16),
        ("naxes", ctypes.c_uint16),
        ("nbuttons", ctypes.c_uint16),
        ("nhats", ctypes.c_uint16),
        ("vendor_id", ctypes.c_uint16),
        ("product_id", ctypes.c_uint16),
        ("padding", ctypes.c_uint16),
        ("button_mask", ctypes.c_uint32),
        ("axis_mask", ctypes.c_uint32),
        ("name", ctypes.c_char_p),
        ("userdata", ctypes.c_void_p),
        ("callbacks", ctypes.c_void_p * 6),
    ]


def _lib() -> ctypes.CDLL:
    lib = sdl.library()
    if lib is None:
        raise RuntimeError("pygame's SDL library not found")
    lib.SDL_JoystickAttachVirtualEx.restype = ctypes.c_int
    lib.SDL_JoystickAttachVirtualEx.argtypes = [ctypes.POINTER(_Desc)]
    lib.SDL_JoystickDetachVirtual.restype = ctypes.c_int
    lib.SDL_JoystickDetachVirtual.argtypes = [ctypes.c_int]
    lib.SDL_JoystickOpen.restype = ctypes.c_void_p
    lib.SDL_JoystickOpen.argtypes = [ctypes.c_int]
    lib.SDL_JoystickClose.argtypes = [ctypes.c_void_p]
    lib.SDL_JoystickInstanceID.restype = ctypes.c_int32
    lib.SDL_JoystickInstanceID.argtypes = [ctypes.c_void_p]
    lib.SDL_JoystickGetDeviceInstanceID.restype = ctypes.c_int32
    lib.SDL_JoystickGetDeviceInstanceID.argtypes = [ctypes.c_int]
    lib.SDL_NumJoysticks.restype = ctypes.c_int
    lib.SDL_JoystickSetVirtualAxis.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int16]
    lib.SDL_JoystickSetVirtualButton.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint8]
    lib.SDL_JoystickSetVirtualHat.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint8]
    lib.SDL_JoystickUpdate.restype = None
    lib.SDL_GetError.restype = ctypes.c_char_p
    return lib


class VirtualGamepad:
    """One virtual controller: ``attach()``, ``set_axis``/``press``/``release``, ``detach()``.

    ``joystick_type`` 1 is SDL_JOYSTICK_TYPE_GAMECONTROLLER (mapped automatically); another
    type, such as 4 (flight stick) with a vendor SDL does not know, gives a joystick with no
    controller mapping. ``vendor_id``/``product_id`` make SDL see a specific pad (0x054C/0x0CE6 is a DualSense,
    0x057E/0x2009 a Switch Pro), which sets the SDL controller type. ``rumble`` makes it a pad with
    rumble motors: SDL calls it with both motor strengths on every rumble change. Axis values are SDL's
    joystick ints (-32768..32767); triggers rest at -32768 (SDL maps them to 0..32767).
    """

    def __init__(
        self,
        name: str = "mjteleop virtual pad",
        vendor_id: int = 0x045E,
        product_id: int = 0x028E,
        joystick_type: int = _GAMECONTROLLER,
        rumble: Callable[[int, int], None] | None = None,
    ):
        self.name = name
        self.joystick_type = joystick_type
        self.vendor_id = vendor_id
        self.product_id = product_id
        self._handle: int | None = None
        self.instance_id = -1
        # SDL calls this with the motor strengths (0..65535) of each rumble, and (0, 0) when it ends
        self._rumble = None if rumble is None else RUMBLE_CALLBACK(lambda _userdata, low, high: rumble(low, high) or 0)

    def attach(self) -> VirtualGamepad:
        """Plug the pad in (SDL posts the device-added events); sticks centred, triggers released."""
        if not pygame.joystick.get_init():
            pygame.joystick.init()
        lib = _lib()
        desc = _Desc(version=1, type=self.joystick_type, naxes=_NAXES, nbuttons=_NBUTTONS, nhats=_NHATS,
                     vendor_id=self.vendor_id, product_id=self.product_id, name=self.name.encode())
        if self._rumble is not None:
            desc.callbacks[_RUMBLE_SLOT] = ctypes.cast(self._rumble, ctypes.c_void_p)
        index = lib.SDL_JoystickAttachVirtualEx(ctypes.byref(desc))
        if index < 0:
            raise RuntimeError(f"SDL_JoystickAttachVirtualEx failed: {lib.SDL_GetError().decode()}")
        self._handle = lib.SDL_JoystickOpen(index)
        if not self._handle:
            raise RuntimeError(f"SDL_JoystickOpen failed: {lib.SDL_GetError().decode()}")
        self.instance_id = lib.SDL_JoystickInstanceID(self._handle)
        return self

    @property
    def device_index(self) -> int:
        """Current SDL device index of this pad (indices shift as devices come and go)."""
        lib = _lib()
        for index in range(lib.SDL_NumJoysticks()):
            if lib.SDL_JoystickGetDeviceInstanceID(index) == self.instance_id:
                return index
        raise RuntimeError("virtual pad is not attached")

    def detach(self) -> None:
        """Unplug the pad (SDL posts the device-removed events)."""
        if self._handle is None:
            return
        lib = _lib()
        index = self.device_index
        lib.SDL_JoystickClose(self._handle)
        self._handle = None
        if lib.SDL_JoystickDetachVirtual(index) < 0:
            raise RuntimeError(f"SDL_JoystickDetachVirtual failed: {lib.SDL_GetError().decode()}")

    def set_axis(self, name: str, value: int) -> None:
        """Set an SDL controller axis (``leftx`` ... ``righttrigger``) to a raw joystick value."""
        _lib().SDL_JoystickSetVirtualAxis(self._require(), SDL_AXES[name], int(value))

    def set_trigger(self, name: str, fraction: float) -> None:
        """Pull a trigger to ``fraction`` of its travel (0 released, 1 fully pulled)."""
        self.set_axis(name, round(-32768 + fraction * 65535))

    def press(self, name: str) -> None:
        """Hold an SDL controller button (``a``, ``x``, ``start``, ``leftshoulder`` ...)."""
        _lib().SDL_JoystickSetVirtualButton(self._require(), SDL_BUTTONS[name], 1)

    def release(self, name: str) -> None:
        """Let go of an SDL controller button."""
        _lib().SDL_JoystickSetVirtualButton(self._require(), SDL_BUTTONS[name], 0)

    def tap(self, name: str) -> None:
        """Press and release a button within one control step, as two driver reports."""
        self.press(name)
        _lib().SDL_JoystickUpdate()
        self.release(name)
        _lib().SDL_JoystickUpdate()

    def _require(self) -> int:
        if self._handle is None:
            raise RuntimeError("virtual pad is not attached")
        return self._handle

    def __enter__(self) -> VirtualGamepad:
        return self.attach()

    def __exit__(self, *exc: object) -> None:
        self.detach()
