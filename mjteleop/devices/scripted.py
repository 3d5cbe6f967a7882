"""A scripted expert for Lift and Stack that emits the same twist and gripper commands a person would."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mjteleop.command import MAX_STEP_ROTATION, MAX_STEP_TRANSLATION, Command
from mjteleop.devices.device import Device, Observation

# The expert computes on Python floats: on 3- and 4-vectors numpy's cost per call outweighs the arithmetic,
# and float +, -, * round as numpy's element-wise ones do, so the commands are the same to the bit.
Vec3 = tuple[float, float, float]

# TCP orientation with the fingers pointing at the table (x forward, z down), as xyzw.
POINTING_DOWN = (1.0, 0.0, 0.0, 0.0)
LINEAR_GAIN = 0.5 / MAX_STEP_TRANSLATION  # twist per metre of position error
ANGULAR_GAIN = 0.5 / MAX_STEP_ROTATION  # twist per radian of orientation error


def _multiply(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float, float]:
    """Hamilton product of two xyzw quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def _yaw(q: Sequence[float]) -> float:
    """Heading of the frame's x axis about world z, for an xyzw quaternion."""
    x, y, z, w = q
    return math.atan2(2 * (x * y + z * w), 1 - 2 * (y * y + z * z))


def _about_z(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def _rotation_to(goal: Sequence[float], current: Sequence[float]) -> Vec3:
    """World-frame rotation vector taking ``current`` to ``goal`` (both xyzw)."""
    x, y, z, w = _multiply(goal, (-current[0], -current[1], -current[2], current[3]))
    if w < 0:
        x, y, z, w = -x, -y, -z, -w
    norm = math.sqrt(x * x + y * y + z * z)
    if norm < 1e-12:
        return (0.0, 0.0, 0.0)
    scale = 2.0 * math.atan2(norm, w) / norm
    return (x * scale, y * scale, z * scale)


def _offset(p: Sequence[float], dx: float, dy: float, dz: float) -> Vec3:
    """``p`` moved by (dx, dy, dz)."""
    return (p[0] + dx, p[1] + dy, p[2] + dz)


def _clamp(value: float, bound: float) -> float:
    """``value`` limited to [-bound, bound] as np.clip limits it (NaN passes), without its per-call cost."""
    return -bound if value < -bound else (bound if value > bound else value)


@dataclass
class _Style:
    """Per-episode variation: how this 'person' moves."""

    speed: float
    hover: float
    grasp_depth: float
    grasp_offset: tuple[float, float]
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
        obj = "cube" if task == "lift" else "cubeA"
        self._obj_keys = f"{obj}_pos", f"{obj}_quat"  # the observations of the object to grasp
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
            grasp_offset=tuple(rng.uniform(-0.003, 0.003, size=2).tolist()),
            hold_steps=int(rng.integers(6, 11)),
            noise=float(rng.uniform(0.0, 0.03)),
        )
        self.phase = 0
        self._phase_steps = 0
        self._anchor: Vec3 | None = None  # the TCP position where the current phase started

    def snapshot(self) -> object:
        """Phase, its step count and anchor, the noise generator and the gripper."""
        return self.phase, self._phase_steps, self._anchor, self._rng.bit_generator.state, self.command.gripper

    def restore(self, state: object) -> None:
        self.phase, self._phase_steps, self._anchor, rng, self.command.gripper = state  # type: ignore[misc]
        self._rng.bit_generator.state = rng

    @property
    def phase_name(self) -> str:
        """Name of the current phase (for status and tests)."""
        return self._phases[self.phase].name

    def bindings(self) -> list[tuple[str, str]]:
        return [("scripted", f"built-in {self.task} expert: " + " -> ".join(p.name for p in self._phases))]

    def read(self, observation: Observation) -> Command:
        eef: Vec3 = tuple(observation["robot0_eef_pos"].tolist())
        quat = observation["robot0_eef_quat"].tolist()
        pos_key, quat_key = self._obj_keys
        obj: Vec3 = tuple(observation[pos_key].tolist())
        obj_yaw = _yaw(observation[quat_key].tolist())
        if self._anchor is None:
            self._anchor = eef
        goal, yaw_goal, done = self._goal(observation, eef, obj, obj_yaw, quat)
        if done and self.phase < len(self._phases) - 1:
            self.phase += 1
            self._phase_steps = 0
            self._anchor = eef
            goal, yaw_goal, _ = self._goal(observation, eef, obj, obj_yaw, quat)
        self._phase_steps += 1

        (gx, gy, gz), (ex, ey, ez) = goal, eef
        wx, wy, wz = _rotation_to(_multiply(_about_z(yaw_goal), POINTING_DOWN), quat)
        twist = [(gx - ex) * LINEAR_GAIN, (gy - ey) * LINEAR_GAIN, (gz - ez) * LINEAR_GAIN,
                 wx * ANGULAR_GAIN, wy * ANGULAR_GAIN, wz * ANGULAR_GAIN]
        style = self.style
        if style.noise:
            for i, n in enumerate(self._rng.normal(0.0, style.noise, 6).tolist()):
                twist[i] += n
        speed = style.speed
        for i in range(6):
            twist[i] = _clamp(twist[i], speed)
        self._set_twist(twist[:3], twist[3:])
        self.command.gripper = self._phases[self.phase].gripper
        return self.command

    def _goal(self, obs: Observation, eef: Vec3, obj: Vec3, obj_yaw: float, quat: Sequence[float]) -> tuple[Vec3, float, bool]:
        """This phase's goal position and yaw, and whether the phase is complete."""
        name = self._phases[self.phase].name
        style = self.style
        yaw = _yaw(quat)
        yaw_goal = self._face_yaw(obj_yaw, yaw)
        grasp = _offset(obj, *style.grasp_offset, style.grasp_depth)
        if name == "approach":
            goal = _offset(grasp, 0.0, 0.0, style.hover)
            yaw_err = abs(yaw_goal - yaw) % (2 * math.pi)
            return goal, yaw_goal, math.dist(goal, eef) < 0.012 and min(yaw_err, 2 * math.pi - yaw_err) < 0.08
        if name == "descend":
            return grasp, yaw_goal, math.dist(grasp, eef) < 0.006
        anchor = self._anchor
        if name in ("close", "release"):
            return anchor, yaw, self._phase_steps >= style.hold_steps
        if name == "lift":
            goal = _offset(anchor, 0.0, 0.0, 0.15 if self.task == "lift" else 0.12)
            return goal, yaw, math.dist(goal, eef) < 0.02
        # Stack: carry A over B at lift height, aligned with B's faces, then lower it onto B.
        base = obs["cubeB_pos"].tolist()
        held = [b + (e - o) for b, e, o in zip(base, eef, obj)]  # keep the grasp offset
        above_b = _offset(held, 0.0, 0.0, 0.025 + 0.02 + 0.001)
        place_yaw = self._face_yaw(_yaw(obs["cubeB_quat"].tolist()), yaw)
        if name == "carry":
            goal = (above_b[0], above_b[1], anchor[2])
            return goal, place_yaw, math.dist(goal[:2], eef[:2]) < 0.006
        if name == "lower":
            return above_b, place_yaw, math.dist(above_b, eef) < 0.006 or self._phase_steps > 60
        return _offset(anchor, 0.0, 0.0, 0.1), yaw, False  # retreat

    @staticmethod
    def _face_yaw(obj_yaw: float, yaw: float) -> float:
        """The yaw, among the object's four face-aligned ones, closest to the hand's current yaw."""
        return obj_yaw + round((yaw - obj_yaw) / (math.pi / 2)) * (math.pi / 2)
