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

Where key releases cannot be observed (pynput without a working backend, e.g. a Wayland
session without XWayland, or a viewer that is a native Wayland window) and a viewer window
forwards its key presses, the keyboard falls back to them, press-to-nudge instead of
hold-to-move: each press of a motion key moves the target by ``NUDGE`` of a full step (2 cm or
0.2 rad), Shift pressed just before a key makes it rotate, and the action keys work as before.
It says so in one warning line. Without a viewer it stays a one-line :class:`DeviceError`.

A mapping file (same format as the gamepad's, ``[axes]`` and ``[buttons]`` tables) rebinds
any of them; key names are pynput's (``up``, ``page_down``, ``f12``, ``enter``) or a single
character, optionally prefixed ``shift+``.
"""

from __future__ import annotations

import threading
import time
import warnings
from pathlib import Path
from typing import Any

from mjteleop.command import MAX_STEP_ROTATION, MAX_STEP_TRANSLATION, Command, Event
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
NUDGE = 0.4  # press-to-nudge: one press moves the target this share of a full control step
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
    buttons={"gripper": "enter", "reset": "9", "pause": "8", "quit": "f12", "switch_arm": "7", "rewind": "6", "takeover": ""},
)


class KeyboardFallbackWarning(UserWarning):
    """Key releases cannot be observed: the keyboard nudges on the viewer's key presses instead."""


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
    """Keys held down move the arm; each press of an action key fires once (auto-repeat ignored).

    ``viewer`` is the window system of the viewer window that forwards its key presses to
    :meth:`key_pressed` ("x11", "wayland", ...; None: no viewer): the fallback where pynput
    cannot observe key releases. ``presses_only`` says whether that fallback is in use.
    """

    name = "keyboard"

    def __init__(
        self,
        pos_sensitivity: float = 1.0,
        rot_sensitivity: float = 1.0,
        *,
        mapping_file: str | Path | None = None,
        viewer: str | None = None,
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
        self._nudges = [0.0] * 6  # press-to-nudge: presses since the last read, per twist component
        self._shift_pressed = False
        self._stamp = 0.0  # when the oldest key change not yet read arrived (perf_counter; 0.0: none)
        reason = ""
        try:
            self._listener = _start_listener(self._on_press, self._on_release)
        except DeviceError as error:
            if viewer is None:
                raise
            self._listener, reason = None, str(error)
        if self._listener is not None and viewer == "wayland":
            self.close()
            reason = "keyboard input unavailable: pynput cannot hear the viewer, a native Wayland window"
        self.presses_only = self._listener is None
        if self.presses_only:
            step_cm = NUDGE * MAX_STEP_TRANSLATION * self.pos_sensitivity * 100
            step_rad = NUDGE * MAX_STEP_ROTATION * self.rot_sensitivity
            warnings.warn(
                f"{reason}; the keyboard uses the viewer's key presses instead, press-to-nudge instead "
                f"of hold-to-move: each key press in the viewer window moves {step_cm:.3g} cm or "
                f"{step_rad:.3g} rad (Shift just before a key rotates), holding a key does not repeat",
                KeyboardFallbackWarning, stacklevel=2,
            )

    def read(self, observation: Observation) -> Command:
        """Twist from the keys held right now; toggles and events pressed since the last read."""
        command = self.command
        if self.presses_only:
            return self._read_nudges()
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
            command.stamp, self._stamp = self._stamp, 0.0
            if self._rewind_repeat.fires(self._rewind_key in held, time.monotonic()):
                command.events |= Event.REWIND
        if toggles % 2:
            command.gripper = -command.gripper
        self._set_twist(self._linear, self._angular)
        return command

    @property
    def has_takeover_button(self) -> bool:
        return bool(self.key_bindings.buttons["takeover"])

    @property
    def takeover_held(self) -> bool:
        """Whether the mapping's ``takeover`` key is down now."""
        key = self.key_bindings.buttons["takeover"]
        if not key:
            return False
        with self._lock:
            return _split(key)[0] in self._held

    def reset(self) -> None:
        """New episode: gripper open; presses from the last episode are dropped."""
        with self._lock:
            self._toggles = 0
            self._events = Event.NONE
            self._nudges = [0.0] * 6
            self._shift_pressed = False
            self._stamp = 0.0
        super().reset()

    @property
    def status(self) -> str:
        """``keyboard``, or ``keyboard: press-to-nudge`` in the fallback."""
        return f"{self.name}: press-to-nudge" if self.presses_only else self.name

    def key_pressed(self, key: str) -> bool:
        """A key pressed in the viewer window: used only by press-to-nudge (pynput hears keys itself)."""
        if not self.presses_only:
            return False
        now = time.perf_counter()
        with self._lock:
            self._stamp = self._stamp or now
            if key in SHIFT_KEYS:
                self._shift_pressed = True
                return True
            shift, self._shift_pressed = self._shift_pressed, False
            used = False
            for i, (positive, negative, gain) in enumerate(self._axes):
                if positive == (key, shift):
                    self._nudges[i] += gain
                    used = True
                elif negative == (key, shift):
                    self._nudges[i] -= gain
                    used = True
            action = self._actions.get(key)
            if action == "gripper":
                self._toggles += 1
            elif action is not None:
                self._events |= _ACTION_EVENTS[action]
            return used or action is not None

    def _read_nudges(self) -> Command:
        """Press-to-nudge: the presses since the last read, ``NUDGE`` of a full step each."""
        command = self.command
        with self._lock:
            nudges, self._nudges = self._nudges, [0.0] * 6
            toggles, self._toggles = self._toggles, 0
            command.events, self._events = self._events, Event.NONE
            command.stamp, self._stamp = self._stamp, 0.0
        if toggles % 2:
            command.gripper = -command.gripper
        self._set_twist([NUDGE * n for n in nudges[:3]], [NUDGE * n for n in nudges[3:]])
        return command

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
                  "quit": "quit", "switch_arm": "switch arm", "rewind": "rewind 1 s (hold: keep rewinding)",
                  "takeover": "hold: take over from the policy"}
        for action in ACTIONS:
            key = self.key_bindings.buttons[action]
            if key:
                rows.append((key, labels[action]))
        return rows

    # -- listener thread -------------------------------------------------------------------

    # pynput passes no event time: the listener thread hears each key as the X server sends it,
    # so the time it runs is when the key arrived.
    def _on_press(self, key: Any) -> None:
        now = time.perf_counter()
        name = _key_name(key)
        with self._lock:
            if name in self._held:  # auto-repeat of a held key
                return
            self._held.add(name)
            self._stamp = self._stamp or now
            action = self._actions.get(name)
            if action == "gripper":
                self._toggles += 1
            elif action in _ACTION_EVENTS:
                self._events |= _ACTION_EVENTS[action]
                if action == "rewind":
                    self._rewind_repeat.pressed(time.monotonic())

    def _on_release(self, key: Any) -> None:
        now = time.perf_counter()
        name = _key_name(key)
        with self._lock:
            self._stamp = self._stamp or now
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
        reason = next(iter(str(error).splitlines()), "") or "no working backend"  # pynput may say nothing
        raise DeviceError(f"keyboard input unavailable (pynput: {reason})") from None
    listener = keyboard.Listener(on_press=on_press, on_release=on_release)
    listener.start()
    listener.wait()
    if getattr(listener, "IS_TRUSTED", True) is False:  # macOS, pynput's darwin backend only
        listener.stop()
        raise DeviceError("keyboard input unavailable: macOS does not let this terminal watch keys "
                          "(allow it in System Settings > Privacy & Security > Accessibility and Input Monitoring)")
    if not listener.running:
        raise DeviceError("keyboard input unavailable: pynput's listener did not start")
    return listener
