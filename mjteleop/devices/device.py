"""The interface every input device implements; devices know nothing about MuJoCo."""

from __future__ import annotations

import abc
import math
from collections.abc import Mapping, Sequence

import numpy as np

from mjteleop.command import Command, Feedback
from mjteleop.errors import MjteleopError

Observation = Mapping[str, np.ndarray]


REPEAT_DELAY = 0.4  # s a held repeating button waits before it fires again, then again each period
REPEAT_PERIOD = 0.25  # s


class HoldRepeat:
    """Fires again while a button stays held (rewind: hold to keep going back), like key auto-repeat."""

    def __init__(self, delay: float = REPEAT_DELAY, period: float = REPEAT_PERIOD) -> None:
        self.delay = delay
        self.period = period
        self._next = math.inf

    def pressed(self, now: float) -> None:
        """The button went down at ``now`` (its first firing is the press itself)."""
        self._next = now + self.delay

    def fires(self, held: bool, now: float) -> bool:
        """Whether a button that is ``held`` at ``now`` fires a repeat."""
        if not held:
            self._next = math.inf
            return False
        if now < self._next:
            return False
        self._next = now + self.period
        return True


class DeviceError(MjteleopError):
    """A device cannot be opened or used (missing driver, no hardware, bad mapping)."""


class Device(abc.ABC):
    """Turns operator input into one :class:`Command` per control step.

    Subclasses fill ``self.command`` in :meth:`read`. Sensitivities scale the linear and angular
    parts of the twist before it is clipped to [-1, 1], the same for every device.
    """

    name: str = "device"

    def __init__(self, pos_sensitivity: float = 1.0, rot_sensitivity: float = 1.0) -> None:
        self.pos_sensitivity = float(pos_sensitivity)
        self.rot_sensitivity = float(rot_sensitivity)
        self.command = Command()

    @abc.abstractmethod
    def read(self, observation: Observation) -> Command:
        """Return this step's command; ``observation`` is the task's low-dim observation dict."""

    def poll(self) -> None:
        """Between control steps: take input that waits in a queue now, so that its arrival time is
        known (``Command.stamp``); devices whose input arrives on its own thread need not."""

    def reset(self) -> None:
        """Start a new episode: gripper open, no motion, no pending events."""
        self.command.clear()
        self.command.gripper = -1.0

    def close(self) -> None:
        """Release the hardware; safe to call twice."""

    def snapshot(self) -> object:
        """What this device's next commands depend on, for rewind: here the gripper command.

        Devices that integrate their input (filters, scripted phases) keep more.
        """
        return self.command.gripper

    def restore(self, state: object) -> None:
        """Go back to a :meth:`snapshot` taken earlier in this episode."""
        self.command.gripper = float(state)  # type: ignore[arg-type]

    def feedback(self, feedback: Feedback) -> None:
        """Events to feel this step (rumble); devices without haptics ignore them."""

    @property
    def connected(self) -> bool:
        """Whether input can arrive now (a gamepad that was unplugged reports False)."""
        return True

    @property
    def has_takeover_button(self) -> bool:
        """Whether a ``takeover`` button is bound: then only holding it hands control over from a policy."""
        return False

    @property
    def takeover_held(self) -> bool:
        """Whether a held takeover button asks to drive instead of a policy (devices with one override)."""
        return False

    @property
    def status(self) -> str:
        """One short line for the status overlay."""
        return self.name if self.connected else f"{self.name}: waiting for device"

    def key_pressed(self, key: str) -> bool:
        """A key pressed in the viewer window (``"enter"``, ``"9"``, ``"f12"``, ...); True if used.

        The viewer reports presses only, no releases; devices with viewer keys override this.
        """
        return False

    def bindings(self) -> list[tuple[str, str]]:
        """(control, effect) pairs, printed at start and shown as the help overlay."""
        return []

    def _set_twist(self, linear: Sequence[float], angular: Sequence[float]) -> None:
        """Scale raw [-1, 1] input by the sensitivities and clip it into ``command.twist``.

        On six Python floats: as exact as numpy's element-wise multiply and clip, at a fraction of their cost per call.
        """
        p, r = self.pos_sensitivity, self.rot_sensitivity
        x, y, z = linear
        a, b, c = angular
        self.command.twist[:] = (_unit(float(x) * p), _unit(float(y) * p), _unit(float(z) * p),
                                 _unit(float(a) * r), _unit(float(b) * r), _unit(float(c) * r))


def _unit(value: float) -> float:
    """``value`` clipped to [-1, 1] as np.clip clips it (NaN passes)."""
    return -1.0 if value < -1.0 else (1.0 if value > 1.0 else value)
