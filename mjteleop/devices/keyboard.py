"""Hold-to-move keyboard that keeps working while the MuJoCo viewer window has focus.

The viewer's key callback reports presses only, so key up/down comes from pynput's global
listener instead (imported only when the keyboard is used; on Linux it needs an X display). It
hears keys in every window of the desktop, not only in the viewer.

The default keys avoid every key the MuJoCo viewer uses (all letters, digits 0-5, Space,
Backspace, Tab, Esc, F1-F7, the left/right arrows, Page Up, ``[ ] - = , ; ' ` \\ /``, and
Ctrl/Alt with letters):

=====================  =================================================
Up / Down              move forward (+x, away from the base) / back
Delete / Page Down     move left (+y) / right
Home / End             move up (+z) / down
Shift + those keys     rotate about the same axis (+ / -, right-handed)
Enter                  toggle gripper
9 / 8 / 7 / F12        reset episode / pause / switch arm / quit
6                      rewind 1 s (hold: keep rewinding)
=====================  =================================================

A mapping file (same format as the gamepad's, ``[axes]`` and ``[buttons]`` tables) rebinds
any of them; key names are pynput's (``up``, ``page_down``, ``f12``, ``enter``) or a single
character, optionally prefixed ``shift+``.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

from mjteleop.command import Command, Event
from mjteleop.devices.device import Device, DeviceError, HoldRepeat, Observation
from mjteleop.devices.gamepad_mapping import (
    ACTIONS,
    TWIST,
    AxisBinding,
    Bindings,
    MappingError,
    apply_overrides,
    read_mapping_file,
)

SPECIAL_KEYS = frozenset({
    "up", "down", "left", "right", "home", "end", "page_up", "page_down", "insert", "delete",
    "enter", "space", "tab", "backspace", "esc", "menu", "pause", "print_screen", "scroll_lock",
    *(f"f{i}" for i in range(1, 21)),
})
SHIFT_KEYS = frozenset({"shift", "shift_l", "shift_r"})
_ACTION_EVENTS = {"reset": Event.RESET, "pause": Event.PAUSE, "quit": Event.QUIT, "switch_arm": Event.SWITCH_ARM,
                  "rewind": Event.REWIND}

DEFAULT_BINDINGS = Bindings(
    axes={
        "x": AxisBinding("up", negative="down"),
        "y": AxisBinding("delete", negative="page_down"),
        "z": AxisBinding("home", negative="end"),
        "roll": AxisBinding("shift+up", negative="shift+down"),
        "pitch": AxisBinding("shift+delete", negative="shift+page_down"),
        "yaw": AxisBinding("shift+home", negative="shift+end"),
    },
    buttons={"gripper": "enter", "reset": "9", "pause": "8", "quit": "f12", "switch_arm": "7", "rewind": "6"},
)


class _KeyNames:
    """Membership test for bindable names: special keys, single characters, ``shift+`` either."""

    def __contains__(self, name: object) -> bool:
        if not isinstance(name, str):
            return False
        key = name.removeprefix("shift+")
        return key in SPECIAL_KEYS or (len(key) == 1 and key.isprintable() and key == key.lower())


def load_bindings(path: str | Path | None) -> Bindings:
    """The default bindings, with a mapping file's ``[axes]``/``[buttons]`` overrides if given."""
    if path is None:
        return DEFAULT_BINDINGS
    data = read_mapping_file(path)
    where = Path(path).name
    for key in data:
        if key not in ("axes", "buttons"):
            raise MappingError(f"{where}: unknown key {key} (expected one of axes, buttons)")
    return apply_overrides(data, DEFAULT_BINDINGS, _KeyNames(), _KeyNames(), where)


def _split(binding: str) -> tuple[str, bool]:
    """``"shift+home"`` -> (``"home"``, True); empty stays unbound."""
    return binding.removeprefix("shift+"), binding.startswith("shift+")


class Keyboard(Device):
    """Keys held down move the arm; each press of an action key fires once (auto-repeat ignored)."""

    name = "keyboard"

    def __init__(
        self,
        pos_sensitivity: float = 1.0,
        rot_sensitivity: float = 1.0,
        *,
        mapping_file: str | Path | None = None,
    ) -> None:
        super().__init__(pos_sensitivity, rot_sensitivity)
        self.key_bindings = load_bindings(mapping_file)
        axes = self.key_bindings.axes
        self._axes = [
            (_split(axes[c].source), _split(axes[c].negative) if axes[c].negative else None,
             -axes[c].gain if axes[c].invert else axes[c].gain)
            for c in TWIST
        ]
        self._actions = {_split(k)[0]: a for a, k in self.key_bindings.buttons.items() if k}
        self._held: set[str] = set()
        rewind = self.key_bindings.buttons.get("rewind")
        self._rewind_key = _split(rewind)[0] if rewind else ""
        self._rewind_repeat = HoldRepeat()
        self._toggles = 0
        self._events = Event.NONE
        self._lock = threading.Lock()
        self._linear = [0.0, 0.0, 0.0]
        self._angular = [0.0, 0.0, 0.0]
        self._listener = _start_listener(self._on_press, self._on_release)

    def read(self, observation: Observation) -> Command:
        """Twist from the keys held right now; toggles and events pressed since the last read."""
        command = self.command
        with self._lock:
            held = self._held
            shift = not SHIFT_KEYS.isdisjoint(held)
            for i, (positive, negative, gain) in enumerate(self._axes):
                value = gain * (_active(positive, held, shift) - _active(negative, held, shift))
                if i < 3:
                    self._linear[i] = value
                else:
                    self._angular[i - 3] = value
            toggles, self._toggles = self._toggles, 0
            command.events, self._events = self._events, Event.NONE
            if self._rewind_repeat.fires(self._rewind_key in held, time.monotonic()):
                command.events |= Event.REWIND
        if toggles % 2:
            command.gripper = -command.gripper
        self._set_twist(self._linear, self._angular)
        return command

    def reset(self) -> None:
        """New episode: gripper open; presses from the last episode are dropped."""
        with self._lock:
            self._toggles = 0
            self._events = Event.NONE
        super().reset()

    def close(self) -> None:
        """Stop the key listener (a daemon thread; on X11 it exits at the next key event)."""
        if self._listener is not None:
            self._listener.stop()
            self._listener = None

    def bindings(self) -> list[tuple[str, str]]:
        """Keys and what they do, printed at start."""
        effects = {
            "x": ("move forward, away from the base (+x)", "back"),
            "y": ("move left (+y)", "right"),
            "z": ("move up (+z)", "down"),
            "roll": ("roll about +x", "opposite"),
            "pitch": ("pitch about +y", "opposite"),
            "yaw": ("yaw about +z (counter-clockwise from above)", "opposite"),
        }
        rows = []
        for component in TWIST:
            binding = self.key_bindings.axes[component]
            positive, negative = binding.source, binding.negative or "-"
            if binding.invert:
                positive, negative = negative, positive
            effect, opposite = effects[component]
            rows.append((f"{positive} / {negative}", f"{effect} / {opposite}"))
        labels = {"gripper": "toggle gripper", "reset": "reset episode", "pause": "pause",
                  "quit": "quit", "switch_arm": "switch arm", "rewind": "rewind 1 s (hold: keep rewinding)"}
        for action in ACTIONS:
            key = self.key_bindings.buttons[action]
            if key:
                rows.append((key, labels[action]))
        return rows

    # -- listener thread -------------------------------------------------------------------

    def _on_press(self, key: Any) -> None:
        name = _key_name(key)
        with self._lock:
            if name in self._held:  # auto-repeat of a held key
                return
            self._held.add(name)
            action = self._actions.get(name)
            if action == "gripper":
                self._toggles += 1
            elif action is not None:
                self._events |= _ACTION_EVENTS[action]
                if action == "rewind":
                    self._rewind_repeat.pressed(time.monotonic())

    def _on_release(self, key: Any) -> None:
        name = _key_name(key)
        with self._lock:
            if name in self._held:
                self._held.discard(name)
            elif len(name) == 1:
                # Shift changed between press and release ("9" pressed, "(" released):
                # drop every held character so none stays stuck.
                self._held = {k for k in self._held if len(k) != 1}


def _active(key: tuple[str, bool] | None, held: set[str], shift: bool) -> float:
    """1.0 if the bound key is down with the shift state the binding asks for."""
    if key is None:
        return 0.0
    name, needs_shift = key
    return 1.0 if name in held and shift == needs_shift else 0.0


def _key_name(key: Any) -> str:
    """pynput key -> binding name: ``Key.page_down`` -> ``page_down``, ``'A'`` -> ``a``."""
    name = getattr(key, "name", None)
    if name:
        return name
    char = getattr(key, "char", None)
    return char.lower() if char else f"<{getattr(key, 'vk', '?')}>"


def _start_listener(on_press: Any, on_release: Any) -> Any:
    """Start pynput's keyboard listener, or raise a one-line :class:`DeviceError`."""
    try:
        from pynput import keyboard
    except ModuleNotFoundError as error:
        if error.name and error.name.split(".")[0] == "pynput":
            raise DeviceError("the keyboard needs pynput: pip install pynput") from None
        raise
    except ImportError as error:
        reason = str(error).splitlines()[0]
        raise DeviceError(f"keyboard input unavailable (pynput: {reason})") from None
    listener = keyboard.Listener(on_press=on_press, on_release=on_release)
    listener.start()
    listener.wait()
    if not listener.running:
        raise DeviceError("keyboard input unavailable: pynput's listener did not start")
    return listener
