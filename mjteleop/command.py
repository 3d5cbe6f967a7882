"""The one message every device sends each control step: a twist, a gripper value and edge events."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

# What twist = 1 means, per control step: robosuite's OSC_POSE delta scale.
MAX_STEP_TRANSLATION = 0.05  # m
MAX_STEP_ROTATION = 0.5  # rad


class Event(enum.Flag):
    """Edge-triggered requests from the operator; each fires once per press."""

    NONE = 0
    RESET = enum.auto()  # end the current episode early and start the next one
    QUIT = enum.auto()  # end the session, keeping finished episodes
    PAUSE = enum.auto()  # toggle pause
    SWITCH_ARM = enum.auto()  # control the next arm (multi-arm scenes)
    REWIND = enum.auto()  # go back one second of the episode (fires again while held)


@dataclass(frozen=True)
class Feedback:
    """What the simulation tells the operator's hand this step: events a flat screen hides.

    Each flag is True only on the step the event begins (an edge), so a device pulses once.
    """

    grasp: bool = False  # both finger pads started touching an object
    leash: bool = False  # the target reached the end of its leash (the arm is pressed against something)
    joint_limit: bool = False  # an arm joint came within the margin of its limit
    success: bool = False  # the task started succeeding

    def any(self) -> bool:
        """Whether there is anything to tell."""
        return self.grasp or self.leash or self.joint_limit or self.success


@dataclass
class Command:
    """Operator intent for one control step, in the robot base frame.

    ``twist`` is (dx, dy, dz, drx, dry, drz) in [-1, 1]; 1 means the per-step maximum (0.05 m,
    0.5 rad). ``gripper`` is in [-1, 1], -1 open, +1 closed. ``target`` is an optional absolute
    end-effector pose (x, y, z, qw, qx, qy, qz) for absolute-mode devices; when set it overrides
    the twist. Devices own one Command and update it in place, so reading allocates nothing.
    ``stamp`` is when the oldest input this command is the first to reflect arrived
    (``time.perf_counter`` seconds; 0.0: nothing new since the last command), for the latency
    the session measures from it (:mod:`mjteleop.latency`).
    """

    twist: np.ndarray = field(default_factory=lambda: np.zeros(6))
    gripper: float = -1.0
    events: Event = Event.NONE
    target: np.ndarray | None = None
    stamp: float = 0.0

    def clear(self) -> None:
        """Zero the motion and drop events and the input stamp; the gripper keeps its value."""
        self.twist[:] = 0.0
        self.events = Event.NONE
        self.target = None
        self.stamp = 0.0
