"""Which gamepad input drives which twist component and action, loadable from a TOML or JSON file.

Inputs are named as in SDL's GameController API (``leftx``, ``righttrigger``, ``x``, ``start`` ...),
so a mapping means the same physical control on every OS and driver; there are no raw joystick
indices anywhere. A file overrides a base mapping field by field, for example::

    expo = 0.5
    rumble = 0.6
    [axes.z]
    source = "dpup"
    negative = "dpdown"
    gain = 0.5
    [buttons]
    gripper = "a"
    switch_arm = "rightstick"

A twist component is ``gain * (input(source) - input(negative))``, negated if ``invert``; sticks
give [-1, 1] after the radial deadzone and expo curve, triggers and buttons give [0, 1].
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Container, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from mjteleop.devices.device import DeviceError
from mjteleop.paths import read_limited

# SDL_GameControllerAxis and SDL_GameControllerButton values, by SDL's own mapping-string names.
SDL_AXES: dict[str, int] = {
    "leftx": 0,
    "lefty": 1,
    "rightx": 2,
    "righty": 3,
    "lefttrigger": 4,
    "righttrigger": 5,
}
SDL_BUTTONS: dict[str, int] = {
    "a": 0,
    "b": 1,
    "x": 2,
    "y": 3,
    "back": 4,
    "guide": 5,
    "start": 6,
    "leftstick": 7,
    "rightstick": 8,
    "leftshoulder": 9,
    "rightshoulder": 10,
    "dpup": 11,
    "dpdown": 12,
    "dpleft": 13,
    "dpright": 14,
}
TWIST = ("x", "y", "z", "roll", "pitch", "yaw")
ACTIONS = ("gripper", "reset", "pause", "quit", "switch_arm", "rewind", "takeover")  # takeover: held, see devices.takeover
NINTENDO_TYPES = frozenset({"switchpro", "joyconleft", "joyconright", "joyconpair"})


class MappingError(DeviceError):
    """A mapping file is unreadable or has a bad key; the message is one line naming the key."""


@dataclass(frozen=True)
class AxisBinding:
    """One twist component: ``gain * (source - negative)``, negated when ``invert``."""

    source: str
    negative: str = ""
    invert: bool = False
    gain: float = 1.0


@dataclass(frozen=True)
class Bindings:
    """Inputs for the six twist components and the actions; an empty name means unbound."""

    axes: Mapping[str, AxisBinding]
    buttons: Mapping[str, str]


@dataclass(frozen=True)
class GamepadMapping:
    """Bindings plus the stick/trigger shaping: radial deadzone, trigger deadzone, expo curve."""

    bindings: Bindings
    deadzone: float = 0.1
    trigger_deadzone: float = 0.05
    expo: float = 0.3
    rumble: float = 1.0  # strength of the haptic pulses, 0 (off) .. 1

    @classmethod
    def xbox(cls) -> GamepadMapping:
        """The default layout, named by Xbox labels; see :class:`~mjteleop.devices.gamepad.Gamepad`."""
        return cls(bindings=Bindings(axes=dict(_XBOX_AXES), buttons=dict(_XBOX_BUTTONS)))

    @classmethod
    def for_controller_type(cls, controller_type: str) -> GamepadMapping:
        """The default layout by button position for an SDL controller type.

        SDL names PlayStation buttons by position already (Square is ``x``), but Nintendo pads by
        label (the top button is ``x``), so for those the face buttons are swapped back to
        position: the left face button toggles the gripper on every pad.
        """
        mapping = cls.xbox()
        if controller_type not in NINTENDO_TYPES:
            return mapping
        swap = {"a": "b", "b": "a", "x": "y", "y": "x"}
        buttons = {action: swap.get(name, name) for action, name in mapping.bindings.buttons.items()}
        return replace(mapping, bindings=replace(mapping.bindings, buttons=buttons))

    def with_file(self, path: str | Path) -> GamepadMapping:
        """This mapping with the overrides from a TOML or JSON file applied."""
        data = read_mapping_file(path)
        where = Path(path).name
        shaping = {"deadzone": (0.0, 0.95), "trigger_deadzone": (0.0, 0.95), "expo": (0.0, 1.0), "rumble": (0.0, 1.0)}
        _check_keys(data, {"axes", "buttons", *shaping}, where, "")
        values = {}
        for key, (low, high) in shaping.items():
            if key in data:
                value = _number(data[key], where, key)
                if not low <= value <= high:
                    raise MappingError(f"{where}: {key}: {value} is outside [{low}, {high}]")
                values[key] = value
        inputs = {*SDL_AXES, *SDL_BUTTONS}
        bindings = apply_overrides(data, self.bindings, inputs, set(SDL_BUTTONS), where)
        return replace(self, bindings=bindings, **values)


_XBOX_AXES = {
    "x": AxisBinding("lefty", invert=True),  # stick forward (SDL y < 0) moves away from the base
    "y": AxisBinding("leftx", invert=True),  # stick left moves left
    "z": AxisBinding("righttrigger", negative="lefttrigger"),  # RT up, LT down
    "roll": AxisBinding("rightshoulder", negative="leftshoulder"),  # RB rolls right side down
    "pitch": AxisBinding("righty", invert=True),  # stick forward tips the tool forward/down
    "yaw": AxisBinding("rightx", invert=True),  # stick right turns clockwise seen from above
}
_XBOX_BUTTONS = {"gripper": "x", "reset": "y", "pause": "start", "quit": "back", "switch_arm": "", "rewind": "dpleft", "takeover": ""}


MAX_MAPPING_BYTES = 1 << 20  # a mapping is a few hundred bytes; /dev/zero or a log file is not one


def read_mapping_file(path: str | Path) -> dict[str, Any]:
    """Parse a ``.toml`` or ``.json`` mapping file into a table, or raise :class:`MappingError`."""
    path = Path(path)
    if not path.exists():
        raise MappingError(f"cannot read mapping file {path}: No such file or directory")
    try:
        text = read_limited(path, MAX_MAPPING_BYTES, MappingError, "mapping file ").decode("utf-8")
    except UnicodeDecodeError:
        raise MappingError(f"{path.name}: not UTF-8 text (mapping files are TOML or JSON)") from None
    suffix = path.suffix.lower()
    try:
        if suffix == ".toml":
            data = tomllib.loads(text)
        elif suffix == ".json":
            data = json.loads(text)
        else:
            raise MappingError(f"{path.name}: mapping files must end in .toml or .json")
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as error:
        message = str(error).splitlines()[0]
        raise MappingError(f"{path.name}: not valid {suffix[1:].upper()}: {message}") from None
    except ValueError as error:  # beyond the JSON errors: an integer of more than sys.get_int_max_str_digits() digits
        reason = str(error).splitlines()[0].split(";")[0]  # Python's own advice after ";" is for programmers
        raise MappingError(f"{path.name}: not valid {suffix[1:].upper()}: {reason}") from None
    except RecursionError:
        raise MappingError(f"{path.name}: nested too deeply to be a mapping") from None
    if not isinstance(data, dict):
        raise MappingError(f"{path.name}: the top level must be a table")
    return data


def apply_overrides(
    data: Mapping[str, Any],
    base: Bindings,
    inputs: Container[str],
    buttons: Container[str],
    where: str,
) -> Bindings:
    """``base`` with the ``axes`` and ``buttons`` tables of a mapping file applied, validated.

    ``inputs`` are the names an axis may use, ``buttons`` the names an action may use.
    """
    axes = dict(base.axes)
    axes_table = _table(data.get("axes", {}), where, "axes")
    _check_keys(axes_table, set(TWIST), where, "axes.")
    for name, entry in axes_table.items():
        key = f"axes.{name}"
        entry = _table(entry, where, key)
        _check_keys(entry, {"source", "negative", "invert", "gain"}, where, key + ".")
        changes: dict[str, Any] = {}
        for field_name in ("source", "negative"):
            if field_name in entry:
                value = _string(entry[field_name], where, f"{key}.{field_name}")
                if value and value not in inputs:
                    raise MappingError(f"{where}: {key}.{field_name}: unknown input {value!r}")
                changes[field_name] = value
        if "invert" in entry:
            if not isinstance(entry["invert"], bool):
                raise MappingError(f"{where}: {key}.invert: must be true or false")
            changes["invert"] = entry["invert"]
        if "gain" in entry:
            changes["gain"] = _number(entry["gain"], where, f"{key}.gain")
        axes[name] = replace(axes[name], **changes)
    actions = dict(base.buttons)
    buttons_table = _table(data.get("buttons", {}), where, "buttons")
    _check_keys(buttons_table, set(ACTIONS), where, "buttons.")
    for action, value in buttons_table.items():
        value = _string(value, where, f"buttons.{action}")
        if value and value not in buttons:
            raise MappingError(f"{where}: buttons.{action}: unknown button {value!r}")
        actions[action] = value
    seen: dict[str, str] = {}
    for action in ACTIONS:
        name = actions[action]
        if name and name in seen:
            raise MappingError(f"{where}: buttons.{action}: {name!r} is already bound to {seen[name]}")
        seen[name] = action
    return Bindings(axes=axes, buttons=actions)


def _check_keys(table: Mapping[str, Any], allowed: set[str], where: str, prefix: str) -> None:
    for key in table:
        if key not in allowed:
            known = ", ".join(sorted(allowed))
            raise MappingError(f"{where}: unknown key {prefix}{key!s} (expected one of {known})")


def _table(value: Any, where: str, key: str) -> Mapping[str, Any]:
    if not isinstance(value, dict):
        raise MappingError(f"{where}: {key}: must be a table")
    return value


def _string(value: Any, where: str, key: str) -> str:
    if not isinstance(value, str):
        raise MappingError(f"{where}: {key}: must be a string")
    return value


def _number(value: Any, where: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise MappingError(f"{where}: {key}: must be a finite number")
    return float(value)


__all__ = [
    "ACTIONS",
    "SDL_AXES",
    "SDL_BUTTONS",
    "TWIST",
    "AxisBinding",
    "Bindings",
    "GamepadMapping",
    "MappingError",
    "apply_overrides",
    "read_mapping_file",
]
