"""Rewind and retake: a snapshot of every control step of the episode, and going back to one.

Each snapshot holds everything the episode's future depends on: the simulation's full
integration state and the controller's IK and driver state (:meth:`TeleopEnv.snapshot`), the
device's own integrators (:meth:`Device.snapshot`) and the session's bookkeeping (the
success-hold counter). Restoring one and continuing is bit-exact: the recorder drops the rewound
steps, and the kept episode replays from its actions as if the mistake had never been made.
"""

from __future__ import annotations

from dataclasses import dataclass

from mjteleop.devices.device import Device
from mjteleop.env import EnvSnapshot, TeleopEnv

REWIND_SECONDS = 1.0  # how far one press goes back


@dataclass(frozen=True)
class Moment:
    """The state before one control step's device read."""

    env: EnvSnapshot
    device: object
    held: int  # steps the task had held success


class Rewinder:
    """Keeps a :class:`Moment` per control step of the current episode and restores any of them."""

    def __init__(self, env: TeleopEnv, device: Device, seconds: float = REWIND_SECONDS) -> None:
        self.env = env
        self.device = device
        self.steps_per_press = max(1, round(seconds / env.control_dt))
        self.moments: list[Moment] = []

    def begin(self) -> None:
        """A new episode has been reset: forget the last one."""
        self.moments.clear()

    def capture(self, held: int) -> None:
        """Before the device is read for step ``env.steps``: keep that moment (once per step)."""
        if len(self.moments) == self.env.steps:
            self.moments.append(Moment(self.env.snapshot(), self.device.snapshot(), held))

    def rewind(self, presses: int = 1) -> Moment:
        """Go back ``presses`` seconds (not past the episode's start); returns the moment restored."""
        step = max(0, min(self.env.steps, len(self.moments) - 1) - presses * self.steps_per_press)
        moment = self.moments[step]
        del self.moments[step + 1 :]
        self.env.restore(moment.env)
        self.device.restore(moment.device)
        return moment
