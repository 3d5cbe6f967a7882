"""Game controllers (Xbox, PlayStation, Switch Pro, ...) through SDL's GameController API.

pygame's ``_sdl2.controller`` names every axis and button the same way on Linux, Windows and
macOS and for every pad in SDL's mapping database, so the mapping never sees a raw joystick
index. Input is read synchronously in :meth:`Gamepad.read`: an axis change shows up in the very
next command, and button presses arrive as SDL events, so even a tap shorter than a control step
toggles exactly once.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mjteleop.command import Command, Event, Feedback
from mjteleop.devices import sdl
from mjteleop.devices.device import Device, DeviceError, HoldRepeat, Observation
from mjteleop.devices.gamepad_mapping import (
    ACTIONS,
    NINTENDO_TYPES,
    SDL_AXES,
    SDL_BUTTONS,
    TWIST,
    AxisBinding,
    GamepadMapping,
)

import pygame  # noqa: E402  (sdl hides the banner before this import)
from pygame._sdl2 import controller  # noqa: E402

_STICKS = (("leftx", "lefty"), ("rightx", "righty"))
_TRIGGERS = ("lefttrigger", "righttrigger")
_INPUTS = (*SDL_AXES, *SDL_BUTTONS)  # layout of the per-step input vector; one extra 0 slot after
_INPUT_INDEX = {name: i for i, name in enumerate(_INPUTS)}
_NONE = len(_INPUTS)
_AXIS_SCALE = 1.0 / 32767.0
# Some drivers report a trigger at a placeholder (SDL: half travel) until it is first touched:
# a trigger whose first reading is above this counts as released until it moves this far.
_TRIGGER_TOUCH = 0.02
_ACTION_EVENTS = {"reset": Event.RESET, "pause": Event.PAUSE, "quit": Event.QUIT, "switch_arm": Event.SWITCH_ARM,
                  "rewind": Event.REWIND}
_EVENT_TYPES = [
    pygame.CONTROLLERDEVICEADDED,
    pygame.CONTROLLERDEVICEREMOVED,
    pygame.CONTROLLERDEVICEREMAPPED,
    pygame.CONTROLLERAXISMOTION,
    pygame.CONTROLLERBUTTONDOWN,
    pygame.CONTROLLERBUTTONUP,
    pygame.JOYDEVICEADDED,
    pygame.JOYDEVICEREMOVED,
    pygame.JOYAXISMOTION,
    pygame.JOYBALLMOTION,
    pygame.JOYHATMOTION,
    pygame.JOYBUTTONDOWN,
    pygame.JOYBUTTONUP,
]
_INPUT_EVENTS = (pygame.CONTROLLERAXISMOTION, pygame.CONTROLLERBUTTONDOWN, pygame.CONTROLLERBUTTONUP)

# (low-frequency motor, high-frequency motor, ms) per event, strongest first: one pulse per step.
PULSES = (
    ("success", (1.0, 1.0, 300)),
    ("grasp", (0.7, 0.0, 120)),
    ("leash", (0.0, 0.6, 80)),
    ("joint_limit", (0.4, 0.8, 150)),
)

_LABELS = {
    "xbox": {"a": "A", "b": "B", "x": "X", "y": "Y", "back": "Back", "guide": "Guide",
             "start": "Start", "leftstick": "LS click", "rightstick": "RS click",
             "leftshoulder": "LB", "rightshoulder": "RB", "lefttrigger": "LT", "righttrigger": "RT"},
    "playstation": {"a": "Cross", "b": "Circle", "x": "Square", "y": "Triangle",
                    "back": "Share", "guide": "PS", "start": "Options", "leftstick": "L3",
                    "rightstick": "R3", "leftshoulder": "L1", "rightshoulder": "R1",
                    "lefttrigger": "L2", "righttrigger": "R2"},
    "nintendo": {"a": "A", "b": "B", "x": "X", "y": "Y", "back": "-", "guide": "Home",
                 "start": "+", "leftstick": "L stick click", "rightstick": "R stick click",
                 "leftshoulder": "L", "rightshoulder": "R", "lefttrigger": "ZL", "righttrigger": "ZR"},
}
_DPAD = {"dpup": "D-pad up", "dpdown": "D-pad down", "dpleft": "D-pad left", "dpright": "D-pad right"}
_EFFECTS = {
    "x": ("move forward, away from the base (+x)", "back"),
    "y": ("move left (+y)", "right"),
    "z": ("move up (+z)", "down"),
    "roll": ("roll about +x: right side down", "left side down"),
    "pitch": ("pitch about +y: tool tips forward/down", "back/up"),
    "yaw": ("yaw about +z: counter-clockwise seen from above", "clockwise"),
}


@dataclass(frozen=True)
class ControllerInfo:
    """One joystick as SDL sees it, for ``mjteleop devices``."""

    index: int
    name: str
    controller_type: str
    guid: str
    has_mapping: bool

    def line(self) -> str:
        """One row of the device listing."""
        mapping = "mapped" if self.has_mapping else "no SDL mapping"
        return f"{self.index}: {self.name} (type {self.controller_type}, guid {self.guid}, {mapping})"


def init_sdl() -> None:
    """Start SDL's joystick, controller and event machinery the way the gamepad needs it.

    The background-events hint keeps input flowing while another window (the MuJoCo viewer) has
    keyboard focus. Events need SDL's video subsystem; the dummy driver provides it without a
    window. SDL must not take over SIGINT/SIGTERM from Python.
    """
    sdl.set_hint("SDL_JOYSTICK_ALLOW_BACKGROUND_EVENTS", "1")
    os.environ.setdefault("SDL_NO_SIGNAL_HANDLERS", "1")
    if not pygame.display.get_init():
        os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
        pygame.display.init()
    if not pygame.joystick.get_init():
        pygame.joystick.init()
    if not controller.get_init():
        controller.init()


def list_controllers() -> list[ControllerInfo]:
    """Every joystick SDL sees now: index, name, SDL controller type, GUID, mapping known."""
    init_sdl()
    pygame.event.get(_EVENT_TYPES)  # let SDL finish device detection
    infos = []
    for index in range(pygame.joystick.get_count()):
        name, guid = sdl.joystick_name_and_guid(index)
        infos.append(ControllerInfo(
            index=index,
            name=name,
            controller_type=sdl.controller_type(index),
            guid=guid,
            has_mapping=bool(controller.is_controller(index)),
        ))
    return infos


def label_family(controller_type: str) -> str:
    """Which button labels a controller type prints: ``xbox``, ``playstation`` or ``nintendo``."""
    if controller_type.startswith("ps"):
        return "playstation"
    return "nintendo" if controller_type in NINTENDO_TYPES else "xbox"


class Gamepad(Device):
    """A game controller as a 6-DoF twist with a gripper toggle and episode buttons.

    Default layout (Xbox labels; PlayStation and Switch pads use the buttons in the same places),
    in the robot base frame seen from behind the robot (+x forward away from the base, +y left,
    +z up): left stick = x/y in the plane (forward = +x, left = +y), RT up / LT down = z, right
    stick forward/back = pitch (forward tips the tool forward), right stick left/right = yaw
    (left = counter-clockwise from above), RB/LB = roll (RB = right side down), X = toggle
    gripper, Y = reset episode, Start = pause, Back = quit.

    ``by_type`` picks the layout from the SDL controller type (``--device gamepad``); otherwise
    the Xbox mapping is used as is (``--device xbox``). ``mapping_file`` overrides either.
    Unplugging zeroes the twist at once and :attr:`connected` turns False; the first controller
    plugged in afterwards resumes control.
    """

    name = "gamepad"

    def __init__(
        self,
        pos_sensitivity: float = 1.0,
        rot_sensitivity: float = 1.0,
        *,
        by_type: bool = False,
        mapping_file: str | Path | None = None,
        index: int | None = None,
    ) -> None:
        super().__init__(pos_sensitivity, rot_sensitivity)
        init_sdl()
        if index is None:
            index = _first_controller()
        elif not (0 <= index < pygame.joystick.get_count() and controller.is_controller(index)):
            raise DeviceError(f"joystick {index} is not a game controller; {_what_sdl_sees()}")
        controller_type = sdl.controller_type(index)
        mapping = GamepadMapping.for_controller_type(controller_type) if by_type else GamepadMapping.xbox()
        self.mapping = mapping.with_file(mapping_file) if mapping_file is not None else mapping
        self.name = "gamepad" if by_type else "xbox"
        self._labels = {**_LABELS[label_family(controller_type)], **_DPAD}
        bindings = self.mapping.bindings
        self._source = np.array([_INPUT_INDEX[bindings.axes[c].source] for c in TWIST])
        self._negative = np.array([_INPUT_INDEX.get(bindings.axes[c].negative, _NONE) for c in TWIST])
        self._scale = np.array([_signed_gain(bindings.axes[c]) for c in TWIST])
        self._actions = {SDL_BUTTONS[b]: a for a, b in bindings.buttons.items() if b}
        self.rumble_strength = self.mapping.rumble
        self.pulses = 0  # rumble pulses sent so far
        rewind = bindings.buttons.get("rewind")
        self._rewind_input = _INPUT_INDEX[rewind] if rewind else _NONE
        self._rewind_repeat = HoldRepeat()
        self._inputs = np.zeros(len(_INPUTS) + 1)
        self._positive_part = np.zeros(6)
        self._negative_part = np.zeros(6)
        self._trigger_rest = [math.nan, math.nan]  # first value seen after open; nan = not yet
        self._pad: controller.Controller | None = None
        self._queued: list[pygame.event.Event] = []  # taken by poll(), handled by the next read()
        self._stamp = 0.0  # when the oldest input of this pad not yet read was taken from SDL (0.0: none)
        self._instance_id = -1
        self._pad_name = ""
        self._open(index)

    # -- Device interface ------------------------------------------------------------------

    def read(self, observation: Observation) -> Command:
        """Apply queued hotplug and button events, then sample the sticks and triggers."""
        command = self.command
        command.events = Event.NONE
        self.poll()
        events, self._queued = self._queued, []
        command.stamp, self._stamp = self._stamp, 0.0
        for event in events:
            if event.type == pygame.CONTROLLERBUTTONDOWN and event.instance_id == self._instance_id:
                self._press(event.button)
            elif event.type == pygame.CONTROLLERDEVICEREMOVED and event.instance_id == self._instance_id:
                self._lose()
            elif event.type == pygame.CONTROLLERDEVICEADDED and self._pad is None:
                self._open(event.device_index)
        if self._pad is None:
            command.twist[:] = 0.0
            return command
        self._sample(self._pad)
        if self._rewind_repeat.fires(self._inputs[self._rewind_input] > 0.5, time.monotonic()):
            command.events |= Event.REWIND
        np.take(self._inputs, self._source, out=self._positive_part)
        np.take(self._inputs, self._negative, out=self._negative_part)
        np.subtract(self._positive_part, self._negative_part, out=self._positive_part)
        self._positive_part *= self._scale
        self._set_twist(self._positive_part[:3], self._positive_part[3:])
        return command

    def poll(self) -> None:
        """Take SDL's queued events now. pygame passes on no event time, and SDL stamps an event when
        it is pumped anyway (here), so input is timed to within the period between polls."""
        events = pygame.event.get(_EVENT_TYPES)
        if not events:
            return
        self._queued += events
        if not self._stamp and any(e.type in _INPUT_EVENTS and e.instance_id == self._instance_id for e in events):
            self._stamp = time.perf_counter()

    def feedback(self, feedback: Feedback) -> None:
        """One rumble pulse for the strongest event of this step; pads without rumble: nothing."""
        strength = self.rumble_strength
        if self._pad is None or strength <= 0.0 or not feedback.any():
            return
        for event, (low, high, ms) in PULSES:
            if getattr(feedback, event):
                self._pad.rumble(low * strength, high * strength, ms)
                self.pulses += 1
                return

    def close(self) -> None:
        """Close the controller; SDL itself stays up for other users in the process."""
        if self._pad is not None:
            self._pad.quit()
            self._pad = None
        self._instance_id = -1

    @property
    def connected(self) -> bool:
        """False from the moment the controller is unplugged until one is plugged in again."""
        return self._pad is not None

    @property
    def has_takeover_button(self) -> bool:
        return bool(self.mapping.bindings.buttons["takeover"])

    @property
    def takeover_held(self) -> bool:
        """Whether the mapping's ``takeover`` button was down at the last read."""
        button = self.mapping.bindings.buttons["takeover"]
        return bool(button) and self._pad is not None and self._inputs[_INPUT_INDEX[button]] > 0.0

    @property
    def status(self) -> str:
        """``xbox: <pad name>`` or a waiting notice while unplugged."""
        if self._pad is None:
            return f"{self.name}: controller unplugged, waiting for a controller"
        return f"{self.name}: {self._pad_name}"

    def bindings(self) -> list[tuple[str, str]]:
        """Control and effect for every bound axis and button, with this pad's labels."""
        rows = [("frame", "robot base, seen from behind: +x forward, +y left, +z up")]
        for component in TWIST:
            positive, negative = self._describe(self.mapping.bindings.axes[component])
            effect, opposite = _EFFECTS[component]
            rows.append((f"{positive} / {negative}", f"{effect} / {opposite}"))
        effects = {"gripper": "toggle gripper", "reset": "reset episode", "pause": "pause",
                   "quit": "quit", "switch_arm": "switch arm", "rewind": "rewind 1 s (hold: keep rewinding)",
                   "takeover": "hold: take over from the policy"}
        for action in ACTIONS:
            button = self.mapping.bindings.buttons[action]
            if button:
                rows.append((self._labels[button], effects[action]))
        return rows

    # -- internals -------------------------------------------------------------------------

    def _open(self, index: int) -> None:
        """Open controller ``index`` and remember it by instance id (indices shift on hotplug)."""
        if not (0 <= index < pygame.joystick.get_count() and controller.is_controller(index)):
            return
        pad = controller.Controller(index)
        self._pad = pad
        joystick = pad.as_joystick()
        self._instance_id = joystick.get_instance_id()
        self._pad_name = joystick.get_name()
        self._trigger_rest = [math.nan, math.nan]

    def _lose(self) -> None:
        """The controller was unplugged: stop at once and wait for another one."""
        if self._pad is not None:
            self._pad.quit()
        self._pad = None
        self._instance_id = -1
        self.command.twist[:] = 0.0

    def _press(self, button: int) -> None:
        action = self._actions.get(button)
        if action == "gripper":
            self.command.gripper = -self.command.gripper
        elif action in _ACTION_EVENTS:
            self.command.events |= _ACTION_EVENTS[action]
            if action == "rewind":
                self._rewind_repeat.pressed(time.monotonic())

    def _sample(self, pad: controller.Controller) -> None:
        """Fill the input vector: shaped sticks and triggers, then buttons as 0/1."""
        inputs = self._inputs
        mapping = self.mapping
        for name_x, name_y in _STICKS:
            i, j = SDL_AXES[name_x], SDL_AXES[name_y]
            x = pad.get_axis(i) * _AXIS_SCALE
            y = pad.get_axis(j) * _AXIS_SCALE
            gain = radial_gain(math.hypot(x, y), mapping.deadzone, mapping.expo)
            inputs[i] = x * gain
            inputs[j] = y * gain
        for slot, name in enumerate(_TRIGGERS):
            i = SDL_AXES[name]
            value = pad.get_axis(i) * _AXIS_SCALE
            rest = self._trigger_rest[slot]
            if math.isnan(rest):
                rest = self._trigger_rest[slot] = value if value > _TRIGGER_TOUCH else 0.0
            if rest:  # not touched since open: the driver's placeholder reads as released
                if abs(value - rest) <= _TRIGGER_TOUCH:
                    value = 0.0
                else:
                    self._trigger_rest[slot] = 0.0
            inputs[i] = value * radial_gain(value, mapping.trigger_deadzone, mapping.expo)
        for name, button in SDL_BUTTONS.items():
            inputs[_INPUT_INDEX[name]] = 1.0 if pad.get_button(button) else 0.0

    def _describe(self, binding: AxisBinding) -> tuple[str, str]:
        """Labels of the controls that give +1 and -1 on a twist component."""
        if binding.source in SDL_AXES and not binding.source.endswith("trigger"):
            stick = "left stick" if binding.source.startswith("left") else "right stick"
            low, high = ("left", "right") if binding.source.endswith("x") else ("up", "down")
            if binding.invert:
                low, high = high, low
            return f"{stick} {high}", low
        positive = self._labels[binding.source]
        negative = self._labels[binding.negative] if binding.negative else "-"
        return (negative, positive) if binding.invert else (positive, negative)


def radial_gain(magnitude: float, deadzone: float, expo: float) -> float:
    """Factor that maps an input of this magnitude to its shaped magnitude, direction kept.

    Inside the deadzone the output is 0; outside, the magnitude is rescaled so it rises
    continuously from 0 at the deadzone edge to 1 at full deflection (clamped), then passed
    through the expo curve ``(1 - e) r + e r^3`` for fine control near the centre. Applied to
    the stick vector as a whole, the deadzone is a circle, not a square.
    """
    if magnitude <= deadzone:
        return 0.0
    r = (min(magnitude, 1.0) - deadzone) / (1.0 - deadzone)
    return ((1.0 - expo) * r + expo * r * r * r) / magnitude


def _signed_gain(binding: AxisBinding) -> float:
    return -binding.gain if binding.invert else binding.gain


def _first_controller() -> int:
    pygame.event.get(_EVENT_TYPES)  # let SDL finish device detection
    for index in range(pygame.joystick.get_count()):
        if controller.is_controller(index):
            return index
    raise DeviceError(f"no game controller found; {_what_sdl_sees()}")


def _what_sdl_sees() -> str:
    infos = list_controllers()
    if not infos:
        return "SDL sees no joysticks"
    return "SDL sees " + "; ".join(info.line() for info in infos)
