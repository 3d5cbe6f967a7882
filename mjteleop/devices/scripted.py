"""A scripted expert for Lift and Stack that emits the same twist and gripper commands a person would."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjteleop.command import Command
from mjteleop.devices.device import Device, Observation

MAX_TRANSLATION = 0.05  # m per control step at twist 1 (the engine's scale)
MAX_ROTATION = 0.5  # rad per control step at twist 1
POINTING_DOWN = np.diag([1.0, -1.0, -1.0])  # TCP frame with the fingers pointing at the table


def _quat_xyzw_to_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _rotation_vector(rot: np.ndarray) -> np.ndarray:
    """Axis-angle vector of a rotation matrix (angle below pi)."""
    cos = np.clip((np.trace(rot) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(cos)
    axis = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    norm = np.linalg.norm(axis)
    return axis * (angle / norm) if norm > 1e-9 else np.zeros(3)


def _yaw_about_z(rot: np.ndarray) -> float:
    return float(np.arctan2(rot[1, 0], rot[0, 0]))


@dataclass
class _Style:
    """Per-episode variation: how this 'person' moves."""

    speed: float
    hover: float
    grasp_depth: float
    grasp_offset: np.ndarray
    hold_steps: int
    noise: float


@dataclass(frozen=True)
class _Phase:
    name: str
    gripper: float


class ScriptedExpert(Device):
    """Approach, grasp and lift (Lift), then carry, place and release (Stack), from observations.

    A proportional controller on the observed TCP pose turns each phase's goal into a twist; the
    episode's ``seed`` varies speed, hover height, grasp depth and offset, timing and input noise.
    """

    name = "scripted"

    def __init__(self, task: str = "lift", seed: int | None = 0, pos_sensitivity: float = 1.0, rot_sensitivity: float = 1.0) -> None:
        super().__init__(pos_sensitivity, rot_sensitivity)
        if task not in ("lift", "stack"):
            raise ValueError(f"the scripted expert knows lift and stack, not {task!r}")
        self.task = task
        self._rng = np.random.default_rng(seed)
        self._phases = self._plan()
        self.reset()

    def _plan(self) -> list[_Phase]:
        grab = [_Phase("approach", -1.0), _Phase("descend", -1.0), _Phase("close", 1.0), _Phase("lift", 1.0)]
        if self.task == "lift":
            return grab
        return grab + [_Phase("carry", 1.0), _Phase("lower", 1.0), _Phase("release", -1.0), _Phase("retreat", -1.0)]

    def reset(self) -> None:
        super().reset()
        rng = self._rng
        self.style = _Style(
            speed=float(rng.uniform(0.3, 0.6)),
            hover=float(rng.uniform(0.06, 0.10)),
            grasp_depth=float(rng.uniform(-0.004, 0.004)),
            grasp_offset=rng.uniform(-0.003, 0.003, size=2),
            hold_steps=int(rng.integers(6, 11)),
            noise=float(rng.uniform(0.0, 0.03)),
        )
        self.phase = 0
        self._phase_steps = 0
        self._anchor = None  # the TCP position where the current phase started

    @property
    def phase_name(self) -> str:
        """Name of the current phase (for status and tests)."""
        return self._phases[self.phase].name

    def bindings(self) -> list[tuple[str, str]]:
        return [("scripted", f"built-in {self.task} expert: " + " -> ".join(p.name for p in self._phases))]

    def read(self, observation: Observation) -> Command:
        eef = observation["robot0_eef_pos"]
        rot = _quat_xyzw_to_matrix(observation["robot0_eef_quat"])
        obj_key = "cube" if self.task == "lift" else "cubeA"
        obj = observation[f"{obj_key}_pos"]
        obj_rot = _quat_xyzw_to_matrix(observation[f"{obj_key}_quat"])
        if self._anchor is None:
            self._anchor = eef.copy()
        goal, yaw_goal, done = self._goal(observation, eef, obj, obj_rot, rot)
        if done and self.phase < len(self._phases) - 1:
            self.phase += 1
            self._phase_steps = 0
            self._anchor = eef.copy()
            goal, yaw_goal, _ = self._goal(observation, eef, obj, obj_rot, rot)
        self._phase_steps += 1

        speed = self.style.speed
        linear = np.clip(0.5 * (goal - eef) / MAX_TRANSLATION, -speed, speed)
        desired = np.array([[np.cos(yaw_goal), -np.sin(yaw_goal), 0.0], [np.sin(yaw_goal), np.cos(yaw_goal), 0.0], [0, 0, 1]]) @ POINTING_DOWN
        angular = np.clip(0.5 * _rotation_vector(desired @ rot.T) / MAX_ROTATION, -speed, speed)
        if self.style.noise:
            linear = linear + self._rng.normal(0.0, self.style.noise, 3)
            angular = angular + self._rng.normal(0.0, self.style.noise, 3)
        self._set_twist(linear, angular)
        self.command.gripper = self._phases[self.phase].gripper
        return self.command

    def _goal(self, obs: Observation, eef: np.ndarray, obj: np.ndarray, obj_rot: np.ndarray, rot: np.ndarray) -> tuple[np.ndarray, float, bool]:
        """This phase's goal position and yaw, and whether the phase is complete."""
        name = self._phases[self.phase].name
        style = self.style
        yaw_goal = self._face_yaw(obj_rot, rot)
        grasp = obj + np.array([*style.grasp_offset, style.grasp_depth])
        err = lambda goal: float(np.linalg.norm(goal - eef))  # noqa: E731
        if name == "approach":
            goal = grasp + np.array([0.0, 0.0, style.hover])
            yaw_err = abs(yaw_goal - _yaw_about_z(rot))
            return goal, yaw_goal, err(goal) < 0.012 and min(yaw_err, 2 * np.pi - yaw_err) < 0.08
        if name == "descend":
            return grasp, yaw_goal, err(grasp) < 0.006
        if name in ("close", "release"):
            return self._anchor, _yaw_about_z(rot), self._phase_steps >= style.hold_steps
        if name == "lift":
            lift_to = 0.15 if self.task == "lift" else 0.12
            goal = self._anchor + np.array([0.0, 0.0, lift_to])
            return goal, _yaw_about_z(rot), err(goal) < 0.02
        base = obs["cubeB_pos"]
        base_rot = _quat_xyzw_to_matrix(obs["cubeB_quat"])
        # Stack: carry A over B at lift height, aligned with B's faces, then lower it onto B.
        held_offset = eef - obj  # keep the grasp offset while carrying
        above_b = base + held_offset + np.array([0.0, 0.0, 0.025 + 0.02 + 0.001])
        place_yaw = self._face_yaw(base_rot, rot)
        if name == "carry":
            goal = np.array([above_b[0], above_b[1], self._anchor[2]])
            return goal, place_yaw, float(np.linalg.norm(goal[:2] - eef[:2])) < 0.006
        if name == "lower":
            return above_b, place_yaw, err(above_b) < 0.006 or self._phase_steps > 60
        goal = self._anchor + np.array([0.0, 0.0, 0.1])  # retreat
        return goal, _yaw_about_z(rot), False

    @staticmethod
    def _face_yaw(obj_rot: np.ndarray, rot: np.ndarray) -> float:
        """The yaw, among the object's four face-aligned ones, closest to the hand's current yaw."""
        current = _yaw_about_z(rot)
        obj_yaw = _yaw_about_z(obj_rot)
        k = np.round((current - obj_yaw) / (np.pi / 2))
        return float(obj_yaw + k * np.pi / 2)
