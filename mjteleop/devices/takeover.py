"""A policy drives and a person takes over: the composite device behind ``--policy ... --device NAME``.

The human device is read every step. Any input from it (a twist past its own deadzone, a gripper
toggle, an absolute target) hands control to the person at once; once the input stops, control
goes back to the policy after ``grace_steps`` quiet steps, during which the person's (zero)
command holds the arm. If the device's mapping binds a ``takeover`` button, only holding that
button hands over (input without it is ignored), like LeRobot's gym-hil intervention button.
The policy is read every step too, so stateful policies keep seeing the episode.
"""

from __future__ import annotations

import numpy as np

from mjteleop.command import Command, Feedback
from mjteleop.devices.device import Device, Observation

GRACE_STEPS = 10  # 0.5 s at 20 Hz


class Takeover(Device):
    """Sends the policy's command, or the human's while they intervene; says who drives."""

    def __init__(self, policy: Device, human: Device, grace_steps: int = GRACE_STEPS, button: bool = False) -> None:
        super().__init__()
        self.policy = policy
        self.human = human
        self.grace_steps = int(grace_steps)
        self.button = button  # True: only the held takeover button hands control over
        self.name = f"{policy.name} + {human.name}"
        self.intervening = False  # whether this step's command is the human's
        self._quiet = 0

    def read(self, observation: Observation) -> Command:
        human, command = self.human, self.command
        if not self.intervening:
            human.command.gripper = command.gripper  # a toggle then flips what the arm is doing now
        gripper_before = human.command.gripper
        theirs = human.read(observation)
        ours = self.policy.read(observation)
        if self.button:
            active = human.takeover_held
        else:
            active = bool(np.any(theirs.twist)) or theirs.gripper != gripper_before or theirs.target is not None
        if active:
            self.intervening, self._quiet = True, 0
        elif self.intervening:
            self._quiet += 1
            if self._quiet > self.grace_steps:
                self.intervening = False
        source = theirs if self.intervening else ours
        command.twist[:] = source.twist
        command.gripper = source.gripper
        command.target = source.target
        command.events = theirs.events | ours.events
        command.stamp = theirs.stamp if self.intervening else 0.0
        return command

    def poll(self) -> None:
        self.human.poll()

    def reset(self) -> None:
        super().reset()
        self.policy.reset()
        self.human.reset()
        self.intervening, self._quiet = False, 0

    def close(self) -> None:
        self.human.close()
        self.policy.close()

    def snapshot(self) -> object:
        """Both devices' states and who drove, so a rewind hands control back as it was."""
        return (super().snapshot(), self.policy.snapshot(), self.human.snapshot(), self.intervening, self._quiet)

    def restore(self, state: object) -> None:
        own, policy, human, self.intervening, self._quiet = state  # type: ignore[misc]
        super().restore(own)
        self.policy.restore(policy)
        self.human.restore(human)

    def feedback(self, feedback: Feedback) -> None:
        """The person feels the arm whoever drives it."""
        self.human.feedback(feedback)

    @property
    def connected(self) -> bool:
        return self.human.connected

    @property
    def status(self) -> str:
        """Who drives: ``policy X drives (xbox standing by)`` or ``xbox drives (took over from X)``."""
        if self.intervening:
            return f"{self.human.status} drives (took over from {self.policy.name})"
        return f"policy {self.policy.name} drives ({self.human.status} standing by)"

    def key_pressed(self, key: str) -> bool:
        return self.human.key_pressed(key)

    def bindings(self) -> list[tuple[str, str]]:
        how = "hold the takeover button" if self.button else "any input"
        return [*self.policy.bindings(), *self.human.bindings(),
                ("takeover", f"{how} hands control to {self.human.name}; {self.grace_steps} quiet steps hand it back")]
