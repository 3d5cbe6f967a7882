"""mjteleop: teleoperate a MuJoCo arm from a gamepad, keyboard, SpaceMouse or script, and record demonstrations.

The library API is importable from here; each name loads its module on first use, so
``import mjteleop`` stays fast (no MuJoCo, mink or device libraries until they are needed).

    controller = mjteleop.TeleopController(model, site="tcp")
    controller.reset(data)
    controller.step(data, device.read(observation))   # or apply() + update() in your own loop
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from mjteleop.command import Command, Event
    from mjteleop.controller import TeleopController
    from mjteleop.devices import make_device
    from mjteleop.errors import MjteleopError
    from mjteleop.ik.pose_target import Leash, Workspace
    from mjteleop.ik.solver import IKSettings
    from mjteleop.osc import OSCConfig, OSCController
    from mjteleop.sim.actuation import PDGains

_EXPORTS = {
    "TeleopController": "mjteleop.controller",
    "Command": "mjteleop.command",
    "Event": "mjteleop.command",
    "make_device": "mjteleop.devices",
    "MjteleopError": "mjteleop.errors",
    "Workspace": "mjteleop.ik.pose_target",
    "Leash": "mjteleop.ik.pose_target",
    "IKSettings": "mjteleop.ik.solver",
    "OSCController": "mjteleop.osc",
    "OSCConfig": "mjteleop.osc",
    "PDGains": "mjteleop.sim.actuation",
}

__all__ = ["Command", "Event", "IKSettings", "Leash", "MjteleopError", "OSCConfig", "OSCController", "PDGains", "TeleopController",
           "Workspace", "make_device"]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'mjteleop' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(list(globals()) + __all__)
