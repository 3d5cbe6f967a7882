"""ctypes access to the SDL 2 library that pygame itself loaded, for calls pygame does not wrap."""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import os
from pathlib import Path

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import pygame  # noqa: E402

SDL_INIT_JOYSTICK = 0x200
SDL_HINT_OVERRIDE = 2

CONTROLLER_TYPES = {
    0: "unknown",
    1: "xbox360",
    2: "xboxone",
    3: "ps3",
    4: "ps4",
    5: "switchpro",
    6: "virtual",
    7: "ps5",
    8: "amazonluna",
    9: "googlestadia",
    10: "nvidiashield",
    11: "joyconleft",
    12: "joyconright",
    13: "joyconpair",
}


class _Guid(ctypes.Structure):
    """SDL_JoystickGUID: 16 bytes, returned by value."""

    _fields_ = [("data", ctypes.c_uint8 * 16)]


def _candidates() -> list[Path]:
    """Where pygame wheels keep their bundled SDL (Linux, macOS, Windows), then the system one."""
    package = Path(pygame.__file__).parent
    paths = sorted(package.parent.glob("pygame.libs/libSDL2-*.so*"))
    paths += sorted(package.glob(".dylibs/libSDL2*.dylib")) + sorted(package.glob("SDL2.dll"))
    system = ctypes.util.find_library("SDL2") or ctypes.util.find_library("SDL2-2.0")
    return paths + ([Path(system)] if system else [])


@functools.cache
def library() -> ctypes.CDLL | None:
    """pygame's SDL library, or None when it cannot be found in this installation."""
    for path in _candidates():
        try:
            lib = ctypes.CDLL(str(path))
        except OSError:
            continue
        lib.SDL_WasInit.restype = ctypes.c_uint32
        lib.SDL_WasInit.argtypes = [ctypes.c_uint32]
        lib.SDL_GameControllerTypeForIndex.restype = ctypes.c_int
        lib.SDL_GameControllerTypeForIndex.argtypes = [ctypes.c_int]
        lib.SDL_JoystickNameForIndex.restype = ctypes.c_char_p
        lib.SDL_JoystickNameForIndex.argtypes = [ctypes.c_int]
        lib.SDL_JoystickGetDeviceGUID.restype = _Guid
        lib.SDL_JoystickGetDeviceGUID.argtypes = [ctypes.c_int]
        lib.SDL_SetHintWithPriority.restype = ctypes.c_int
        lib.SDL_SetHintWithPriority.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_int]
        return lib
    return None


def _joystick_library() -> ctypes.CDLL | None:
    """The library, if it is the SDL instance pygame started (same joystick subsystem)."""
    lib = library()
    return lib if lib is not None and lib.SDL_WasInit(SDL_INIT_JOYSTICK) else None


def controller_type(device_index: int) -> str:
    """SDL's controller type name for a joystick index (e.g. ``xboxone``, ``ps5``, ``switchpro``)."""
    lib = _joystick_library()
    if lib is None:
        return "unknown"
    return CONTROLLER_TYPES.get(lib.SDL_GameControllerTypeForIndex(device_index), "unknown")


def joystick_name_and_guid(device_index: int) -> tuple[str, str]:
    """Name and GUID (32 hex digits) of a joystick index, without opening the device."""
    lib = _joystick_library()
    if lib is None:
        return "?", "?"
    name = lib.SDL_JoystickNameForIndex(device_index)
    guid = bytes(lib.SDL_JoystickGetDeviceGUID(device_index).data).hex()
    return (name.decode(errors="replace") if name else "?"), guid


def set_hint(name: str, value: str) -> None:
    """Set an SDL hint for an SDL not started yet (environment) and a running one (its callback).

    Override priority, because SDL refuses a normal-priority hint that the environment also sets.
    """
    os.environ[name] = value
    lib = library()
    if lib is not None:
        lib.SDL_SetHintWithPriority(name.encode(), value.encode(), SDL_HINT_OVERRIDE)
