"""The camera teach pendant: a handheld tool with ArUco markers steers the arm (issue 7).

Relative mode: each step the tool's filtered pose change since the last step, rotated from the
camera frame into the robot base frame (see :mod:`~mjteleop.devices.marker.calibration`),
becomes the twist, one to one in metres and radians times the sensitivities. The clutch
(Insert) releases the arm so the tool can be repositioned; re-zero (Home) takes the current
pose as the new origin. A motion faster than the per-step maximum is spread over the next
steps. When the tool marker is not seen the arm holds still and ``connected`` is False; it
picks up from wherever the tool reappears. The gripper follows the jaw markers; Enter toggles
it by hand.

Keys arrive as presses through :meth:`MarkerDevice.key_pressed` (the viewer's key callback or any
listener may call it, from any thread) and take effect at the next :meth:`~MarkerDevice.read`.
They avoid every key the MuJoCo viewer uses, and the episode keys match the keyboard device's.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np

from mjteleop.command import MAX_STEP_ROTATION, MAX_STEP_TRANSLATION, Command, Event
from mjteleop.devices.device import Device, Observation
from mjteleop.devices.marker.calibration import Calibration, load_calibration
from mjteleop.devices.marker.detector import MarkerDetector, MarkerPose
from mjteleop.devices.marker.filter import OneEuroFilter, RotationFilter
from mjteleop.devices.marker.jaw import Jaws
from mjteleop.devices.marker.limiter import RateLimiter
from mjteleop.devices.marker.opencv import require_cv2
from mjteleop.devices.marker.outlier import OutlierGate, Verdict
from mjteleop.devices.marker.plot import LivePlot
from mjteleop.devices.marker.source import FrameSource, open_source

EEF_POSITION = "robot0_eef_pos"  # observation key of the TCP position, for the tracking error


class MarkerDevice(Device):
    """Turns the tracked tool's motion into twists, its jaws into the gripper command."""

    name = "marker"
    # key name (pynput's spelling) -> (action, what it does)
    keys = {
        "insert": ("clutch", "engage / release the clutch"),
        "home": ("rezero", "re-zero on the tool's current pose"),
        "enter": ("gripper", "toggle the gripper"),
        "9": ("reset", "reset the episode"),
        "8": ("pause", "pause"),
        "f12": ("quit", "quit"),
        "6": ("rewind", "rewind 1 s"),
    }
    _EVENTS = {"reset": Event.RESET, "pause": Event.PAUSE, "quit": Event.QUIT, "rewind": Event.REWIND}

    def __init__(
        self,
        source: FrameSource,
        calibration: Calibration | None = None,
        pos_sensitivity: float = 1.0,
        rot_sensitivity: float = 1.0,
        max_gap: float = 0.3,
        plot: LivePlot | None = None,
    ) -> None:
        super().__init__(pos_sensitivity, rot_sensitivity)
        self._cv2 = require_cv2()
        self.calibration = calibration if calibration is not None else load_calibration(None)
        self.source = source
        self.detector = MarkerDetector(self.calibration)
        self.position_filter = OneEuroFilter()
        self.rotation_filter = RotationFilter()
        self.gate = OutlierGate()
        self.limiter = RateLimiter()
        ids = self.calibration.jaw_ids
        self.jaws = Jaws((ids[0], ids[1]), self.calibration.jaw_closed_below, self.calibration.jaw_open_above) if ids else None
        self.max_gap = max_gap
        self.plot = plot
        self.engaged = True
        self.visible = False
        self.rejected = 0  # outlier poses dropped so far
        self.tracking_error = np.zeros(3)
        self._to_base = self.calibration.rotation
        self._motion = np.zeros(6)
        self._anchor_position: np.ndarray | None = None
        self._anchor_rotation = np.eye(3)
        self._last_seen = -np.inf
        self._jaw_state: bool | None = None
        self._goal: np.ndarray | None = None
        self._pressed: deque[str] = deque()

    @classmethod
    def open(
        cls,
        camera_id: int = 0,
        video: str | Path | None = None,
        calibration: str | Path | None = None,
        plot: bool = False,
        pos_sensitivity: float = 1.0,
        rot_sensitivity: float = 1.0,
    ) -> MarkerDevice:
        """The device as the CLI options describe it; raises DeviceError with a one-line reason."""
        require_cv2()
        setup = load_calibration(calibration)
        source = open_source(camera_id, video)
        try:
            return cls(source, setup, pos_sensitivity, rot_sensitivity, plot=LivePlot() if plot else None)
        except BaseException:
            source.close()
            raise

    def read(self, observation: Observation) -> Command:
        command = self.command
        command.events = Event.NONE
        while self._pressed:
            self._apply_key(self._pressed.popleft())
        self._motion[:] = 0.0
        frame = self.source.read()
        if frame is not None:
            image, time = frame
            poses = self.detector.detect(image)
            self._track(poses.get(self.calibration.tool_id), time)
            if self.jaws is not None:
                state = self.jaws.update(poses)
                if state is not None and state != self._jaw_state:
                    self._jaw_state = state
                    command.gripper = 1.0 if state else -1.0
        elif self.source.ended:
            self.visible = False
        if not (self.engaged and self.visible):
            self.limiter.clear()
        # Limits before scaling, so what _set_twist scales and clips is never clipped.
        linear_limit = 1.0 / max(self.pos_sensitivity, 1e-9)
        angular_limit = 1.0 / max(self.rot_sensitivity, 1e-9)
        sent = self.limiter.step(self._motion, linear_limit, angular_limit)
        self._set_twist(sent[:3], sent[3:])
        self._follow(observation)
        if self.plot is not None:
            self.plot.update(command.twist, self.tracking_error)
        return command

    def _track(self, pose: MarkerPose | None, time: float) -> None:
        """Fold one detection of the tool marker (or its absence) into this step's motion."""
        if pose is None:
            self.visible = False
            return
        verdict = self.gate.check(pose.position, pose.rotation, time)
        if verdict is Verdict.REJECT:
            self.rejected += 1
            return
        if verdict is Verdict.RESTART or time - self._last_seen > self.max_gap:
            self._restart()
        self.visible = True
        self._last_seen = time
        position = self.position_filter(pose.position, time)
        rotation = self.rotation_filter(pose.rotation, time)
        if self._anchor_position is not None and self.engaged:
            self._motion[:3] = self._to_base @ (position - self._anchor_position) / MAX_STEP_TRANSLATION
            turn = self._cv2.Rodrigues(rotation @ self._anchor_rotation.T)[0].ravel()
            self._motion[3:] = self._to_base @ turn / MAX_STEP_ROTATION
        self._anchor_position = position
        self._anchor_rotation = rotation

    def _restart(self) -> None:
        """Start tracking afresh from the next pose, without moving the arm to it."""
        self._anchor_position = None
        self.position_filter.reset()
        self.rotation_filter.reset()
        self.limiter.clear()

    def _follow(self, observation: Observation) -> None:
        """Tracking error: where the commands so far should have put the TCP minus where it is."""
        tcp = observation.get(EEF_POSITION)
        if tcp is None:
            return
        if self._goal is None:
            self._goal = np.array(tcp, dtype=float)
        np.subtract(self._goal, tcp, out=self.tracking_error)
        self._goal += self.command.twist[:3] * MAX_STEP_TRANSLATION

    def engage(self, engaged: bool = True) -> None:
        """Engage (arm follows the tool from its pose now) or release the clutch (tool moves freely)."""
        if engaged and not self.engaged:
            self._restart()  # the filter's catching up with the free motion is not arm motion
        self.engaged = engaged

    def rezero(self) -> None:
        """Take the tool's next pose as the new origin; nothing still owed is sent."""
        self._restart()
        self.gate.reset()
        self.detector.reset()

    def toggle_gripper(self) -> None:
        """Key fallback for a tool without jaw markers, or to override them until they move."""
        self.command.gripper = -1.0 if self.command.gripper > 0 else 1.0

    def key_pressed(self, key: str) -> bool:
        """Queue a key press named as in :attr:`keys`; True if it is one of this device's."""
        if key not in self.keys:
            return False
        self._pressed.append(key)
        return True

    def _apply_key(self, key: str) -> None:
        """Carry out one queued key press, in the control thread."""
        action = self.keys[key][0]
        if action == "clutch":
            self.engage(not self.engaged)
        elif action == "rezero":
            self.rezero()
        elif action == "gripper":
            self.toggle_gripper()
        else:
            self.command.events |= self._EVENTS[action]

    def snapshot(self) -> object:
        """Gripper, jaw state and the tracking-error integrator."""
        goal = None if self._goal is None else self._goal.copy()
        return self.command.gripper, self._jaw_state, goal

    def restore(self, state: object) -> None:
        """Back to an earlier moment; the tool in the hand was not rewound, so the filters, the rate
        limiter and the anchor start afresh from its next pose (the arm does not jump to it)."""
        self.command.gripper, self._jaw_state, goal = state  # type: ignore[misc]
        self._goal = None if goal is None else goal.copy()
        self._restart()

    def reset(self) -> None:
        super().reset()
        self._pressed.clear()
        self.rezero()
        self._jaw_state = None
        self._goal = None
        self.tracking_error[:] = 0.0

    def close(self) -> None:
        self.source.close()
        if self.plot is not None:
            self.plot.close()

    @property
    def connected(self) -> bool:
        return self.visible and not self.source.ended

    @property
    def status(self) -> str:
        if self.source.ended:
            return f"{self.name}: {self.source.description} ended"
        if not self.visible:
            return f"{self.name}: tool marker {self.calibration.tool_id} not visible, holding still"
        if not self.engaged:
            return f"{self.name}: clutch released (Insert to engage)"
        return f"{self.name}: tracking"

    def bindings(self) -> list[tuple[str, str]]:
        controls = [("move the tool", "move the gripper"), ("turn the tool", "turn the gripper")]
        if self.jaws is not None:
            controls.append(("close / open the jaws", "close / open the gripper"))
        return controls + [(key, effect) for key, (_, effect) in self.keys.items()]
