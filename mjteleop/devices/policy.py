"""A policy as a device: a callable from the observation dict to a 7-vector action drives the arm.

``--policy MODULE:CALLABLE`` names any importable callable (the working directory is importable,
like ``python -m``); ``--policy scripted`` is the built-in expert, ``--policy robomimic:PATH.pth``
a robomimic checkpoint. A callable with a ``reset()`` method has it called at each episode start.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable
from typing import Any

import numpy as np

from mjteleop.command import Command
from mjteleop.devices.device import Device, DeviceError, Observation

Policy = Callable[[Observation], Any]
ACTION_SIZE = 7  # dx, dy, dz, drx, dry, drz, gripper


class PolicyError(DeviceError):
    """A policy cannot be loaded, or returned something that is not a finite 7-vector."""


def load_callable(spec: str) -> Policy:
    """The callable that ``MODULE:CALLABLE`` names (attributes may be dotted: ``pkg.mod:obj.act``)."""
    module_name, sep, attribute = spec.partition(":")
    if not sep or not module_name or not attribute:
        raise PolicyError(f"--policy {spec!r}: expected MODULE:CALLABLE, scripted, or robomimic:PATH.pth")
    if os.getcwd() not in sys.path and "" not in sys.path:
        sys.path.insert(0, os.getcwd())
    try:
        value: Any = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        raise PolicyError(f"--policy {spec!r}: no module named {exc.name!r}") from None
    for part in attribute.split("."):
        if not hasattr(value, part):
            raise PolicyError(f"--policy {spec!r}: {module_name} has no attribute {attribute!r}")
        value = getattr(value, part)
    if not callable(value):
        raise PolicyError(f"--policy {spec!r}: {attribute} is not callable")
    return value


class PolicyDevice(Device):
    """Drives with ``policy(observation)``: twist and gripper, clipped to [-1, 1], no events."""

    def __init__(self, policy: Policy, name: str) -> None:
        super().__init__()
        self.policy = policy
        self.name = name
        self._action = np.zeros(ACTION_SIZE)

    def read(self, observation: Observation) -> Command:
        try:
            action = np.asarray(self.policy(observation), dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise PolicyError(f"policy {self.name} did not return numbers ({exc})") from None
        if action.shape != (ACTION_SIZE,) or not np.isfinite(action).all():
            raise PolicyError(f"policy {self.name} returned {action.shape[0]} values {np.round(action, 3).tolist()[:8]}; "
                              f"expected {ACTION_SIZE} finite numbers (twist and gripper)")
        np.clip(action, -1.0, 1.0, out=self._action)
        self.command.twist[:] = self._action[:6]
        self.command.gripper = float(self._action[6])
        return self.command

    def reset(self) -> None:
        super().reset()
        reset = getattr(self.policy, "reset", None)
        if callable(reset):
            reset()

    def bindings(self) -> list[tuple[str, str]]:
        return [("policy", f"{self.name} drives")]


def make_policy(spec: str, *, task: str = "lift", seed: int | None = 0) -> Device:
    """The device that ``--policy SPEC`` names: scripted, robomimic:PATH.pth or MODULE:CALLABLE."""
    if spec == "scripted":
        from mjteleop.devices.scripted import ScriptedExpert

        return ScriptedExpert(task, seed=seed)
    if spec.startswith("robomimic:"):
        from mjteleop.devices.robomimic_policy import RobomimicPolicy

        return PolicyDevice(RobomimicPolicy(spec.removeprefix("robomimic:")), spec)
    return PolicyDevice(load_callable(spec), spec)
