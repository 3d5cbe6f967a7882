"""Mouse-drag target: the operator drags a marker in the MuJoCo viewer and the arm follows it.

The native viewer (:mod:`mjteleop.display.native`) shows the marker as a mocap body that the
viewer's own perturbation moves (Ctrl + right drag moves it, Ctrl + left drag turns it) and
hands its world pose to :meth:`MouseTarget.drag` after every frame; keys pressed in the viewer
arrive through :meth:`MouseTarget.press`. The device itself only sees numbers: it sends the
latest pose as an absolute :attr:`~mjteleop.command.Command.target`, which the session turns into
the delta twist the IK applies (that delta, in [-1, 1], is what gets recorded).

The sensitivities do not apply: the marker is where the arm should go, not a speed.
"""

from __future__ import annotations

import threading

import numpy as np

from mjteleop.command import Command, Event
from mjteleop.devices.device import Device, Observation

# Viewer keys, named as mjteleop.display.native names them; the same as the keyboard's defaults
# and none of them a MuJoCo viewer key.
KEYS = {"enter": "gripper", "9": "reset", "8": "pause", "f12": "quit", "6": "rewind"}
_EVENTS = {"reset": Event.RESET, "pause": Event.PAUSE, "quit": Event.QUIT, "rewind": Event.REWIND}


class MouseTarget(Device):
    """The pose of a marker dragged in the viewer, as an absolute end-effector target."""

    name = "mouse"

    def __init__(self, pos_sensitivity: float = 1.0, rot_sensitivity: float = 1.0) -> None:
        super().__init__(pos_sensitivity, rot_sensitivity)
        self._pose = np.zeros(7)  # x, y, z, qw, qx, qy, qz in the world frame
        self._has_pose = False
        self._lock = threading.Lock()  # press() runs on the viewer's thread
        self._toggles = 0
        self._events = Event.NONE

    def drag(self, position: np.ndarray, quat: np.ndarray) -> None:
        """The marker's current world pose (xyz, wxyz), from the display after each frame."""
        self._pose[:3] = position
        self._pose[3:] = quat
        self._has_pose = True

    def key_pressed(self, key: str) -> bool:
        action = KEYS.get(key)
        if action is None:
            return False
        with self._lock:
            if action == "gripper":
                self._toggles += 1
            else:
                self._events |= _EVENTS[action]
        return True

    def read(self, observation: Observation) -> Command:
        """Target the marker's latest pose (none yet: hold still); toggles and keys since the last read."""
        command = self.command
        with self._lock:
            toggles, self._toggles = self._toggles, 0
            command.events, self._events = self._events, Event.NONE
        if toggles % 2:
            command.gripper = -command.gripper
        command.target = self._pose if self._has_pose else None
        return command

    def reset(self) -> None:
        """New episode: gripper open, no target until the display reports the marker again."""
        with self._lock:
            self._toggles = 0
            self._events = Event.NONE
        self._has_pose = False
        super().reset()

    def bindings(self) -> list[tuple[str, str]]:
        return [
            ("Ctrl + right drag", "move the target (yellow ball)"),
            ("Ctrl + left drag", "turn the target"),
            ("double-click the ball", "select it again after selecting something else"),
            ("Enter", "toggle gripper"),
            ("9 / 8 / F12", "reset episode / pause / quit"),
            ("6", "rewind 1 s"),
        ]
