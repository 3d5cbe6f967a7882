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
    except SyntaxError as exc:
        raise PolicyError(f"--policy {spec!r}: {exc.filename}, line {exc.lineno}: SyntaxError: {exc.msg}") from None
    except Exception as exc:  # the user's module ran and failed: say what, not where in our code
        raise PolicyError(f"--policy {spec!r}: importing {module_name} failed: {_failure(exc)}") from None
    for part in attribute.split("."):
        if not hasattr(value, part):
            raise PolicyError(f"--policy {spec!r}: {module_name} has no attribute {attribute!r}")
        value = getattr(value, part)
    if not callable(value):
        raise PolicyError(f"--policy {spec!r}: {attribute} is not callable")
    return value


def _failure(exc: BaseException) -> str:
    """An exception as ``Type: first line of its message``."""
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__


class PolicyDevice(Device):
    """Drives with ``policy(observation)``: twist and gripper, clipped to [-1, 1], no events.

    The policy gets its own copy of each observation, so one that edits it in place (normalising,
    say) changes neither the simulation's observation nor what is recorded. Any exception it
    raises stops the session as one :class:`PolicyError` naming the policy, episode and step.
    """

    def __init__(self, policy: Policy, name: str) -> None:
        super().__init__()
        self.policy = policy
        self.name = name
        self._action = np.zeros(ACTION_SIZE)
        self._episode = -1  # episodes started (reset) so far, minus one
        self._step = 0  # reads in this episode

    def read(self, observation: Observation) -> Command:
        where = f"policy {self.name} at step {self._step} of episode {max(self._episode, 0)}"
        self._step += 1
        own = {key: np.array(value) for key, value in observation.items()}
        try:
            returned = self.policy(own)
        except Exception as exc:  # the user's code: one line, the finished episodes stay recorded
            raise PolicyError(f"{where} raised {_failure(exc)}") from None
        try:
            action = np.asarray(returned, dtype=float).reshape(-1)
        except Exception as exc:  # e.g. a torch tensor that requires grad raises RuntimeError here
            raise PolicyError(f"{where} did not return numbers ({_failure(exc)})") from None
        if action.shape != (ACTION_SIZE,) or not np.isfinite(action).all():
            raise PolicyError(f"policy {self.name} returned {action.shape[0]} values {np.round(action, 3).tolist()[:8]}; "
                              f"expected {ACTION_SIZE} finite numbers (twist and gripper)")
        np.clip(action, -1.0, 1.0, out=self._action)
        self.command.twist[:] = self._action[:6]
        self.command.gripper = float(self._action[6])
        return self.command

    def reset(self) -> None:
        super().reset()
        self._episode += 1
        self._step = 0
        reset = getattr(self.policy, "reset", None)
        if callable(reset):
            try:
                reset()
            except Exception as exc:
                raise PolicyError(f"policy {self.name}: reset() before episode {self._episode} raised {_failure(exc)}") from None

    def snapshot(self) -> object:
        """The gripper command and the step count (a rewind takes both back)."""
        return super().snapshot(), self._step

    def restore(self, state: object) -> None:
        own, self._step = state  # type: ignore[misc]
        super().restore(own)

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
