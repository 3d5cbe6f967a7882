"""robosuite's Stack: put the red cube A on the green cube B and let go."""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from mjteleop.sim.arm import Arm
from mjteleop.tasks.task import FreeObject, Task, TaskParams, yaw_quat

PLACEMENT_RANGE = 0.08  # m, |x|, |y| around the table centre
MIN_SEPARATION = 0.1  # m between the cube centres, so they never overlap at reset
HALF_A, HALF_B = 0.02, 0.025


class Stack(Task):
    """Two cubes at random, non-overlapping positions and yaws."""

    name = "Stack"
    scene = "stack"
    # robosuite's order of the "object" modality
    object_keys = ("cubeA_pos", "cubeA_quat", "cubeB_pos", "cubeB_quat", "cubeA_to_cubeB", "gripper_to_cubeA", "gripper_to_cubeB")

    def __init__(self, model: mujoco.MjModel, arm: Arm, gripper_actuators: Sequence[int] | None = None) -> None:
        super().__init__(model, arm, gripper_actuators)
        self.cube_a = FreeObject(model, "cubeA_main", "cubeA_g0")
        self.cube_b = FreeObject(model, "cubeB_main", "cubeB_g0")

    def _shapes(self) -> dict[str, int]:
        return {k: (4 if k.endswith("quat") else 3) for k in self.object_keys}

    def sample(self, rng: np.random.Generator) -> TaskParams:
        while True:
            xy = rng.uniform(-PLACEMENT_RANGE, PLACEMENT_RANGE, size=(2, 2))
            if np.linalg.norm(xy[0] - xy[1]) >= MIN_SEPARATION:
                break
        yaws = rng.uniform(0, 2 * np.pi, size=2)
        return {"cubeA_xy": xy[0].tolist(), "cubeB_xy": xy[1].tolist(), "cubeA_yaw": float(yaws[0]), "cubeB_yaw": float(yaws[1])}

    def apply(self, model: mujoco.MjModel, params: TaskParams) -> None:
        """Stack's cube sizes are fixed; nothing in the model changes per episode."""

    def place(self, data: mujoco.MjData, params: TaskParams) -> None:
        for cube, key, half in ((self.cube_a, "cubeA", HALF_A), (self.cube_b, "cubeB", HALF_B)):
            x, y = params[f"{key}_xy"]
            cube.place(data, np.array([x, y, self.table_height + half]), yaw_quat(params[f"{key}_yaw"]))

    def _a_on_b(self, data: mujoco.MjData) -> bool:
        """A touches B and rests on top of it (A's centre above B's top, over B's face)."""
        a, b = self.cube_a.position(data), self.cube_b.position(data)
        if not a[2] > b[2] + HALF_B + 0.5 * HALF_A:  # not above: the norm below is not needed
            return False
        apart = a[:2] - b[:2]
        if not math.sqrt(apart.dot(apart)) < HALF_B + 0.5 * HALF_A:  # not over (np.linalg.norm's sum, without its wrapper)
            return False
        contact = data.contact
        a_id, b_id = self.cube_a.geom_id, self.cube_b.geom_id
        touch = {(a_id, b_id), (b_id, a_id)}
        return any(pair in touch for pair in zip(contact.geom1.tolist(), contact.geom2.tolist()))

    def success(self, data: mujoco.MjData) -> bool:
        return self._a_on_b(data) and not self.gripper.grasping(data, self.cube_a.geom_id)

    def reward(self, data: mujoco.MjData) -> float:
        """robosuite's Stack stages: reach+grasp (<= 0.5), lift+align (<= 1.5), stack (2); over 2."""
        tcp = data.site_xpos[self.arm.tcp_site_id]
        a, b = self.cube_a.position(data), self.cube_b.position(data)
        grasped = self.gripper.grasping(data, self.cube_a.geom_id)
        r_reach = 0.25 * (1.0 - np.tanh(10.0 * np.linalg.norm(tcp - a))) + (0.25 if grasped else 0.0)
        r_lift = 0.0
        if grasped and a[2] - self.table_height > HALF_A + 0.04:
            r_lift = 1.0 + 0.5 * (1.0 - np.tanh(np.linalg.norm(a[:2] - b[:2])))
        r_stack = 2.0 if self._a_on_b(data) and not grasped else 0.0
        return max(r_reach, r_lift, r_stack) / 2.0

    def state_copies(self, data: mujoco.MjData) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        (a_pos, a_quat), (b_pos, b_quat) = self.cube_a.pose_sources(data), self.cube_b.pose_sources(data)
        return {"cubeA_pos": a_pos, "cubeA_quat": a_quat, "cubeB_pos": b_pos, "cubeB_quat": b_quat}

    def observe(self, data: mujoco.MjData, eef_pos: np.ndarray, obs: dict[str, np.ndarray]) -> None:
        # robosuite 1.5: cube - eef and cubeB - cubeA
        np.subtract(obs["cubeA_pos"], eef_pos, out=obs["gripper_to_cubeA"])
        np.subtract(obs["cubeB_pos"], eef_pos, out=obs["gripper_to_cubeB"])
        np.subtract(obs["cubeB_pos"], obs["cubeA_pos"], out=obs["cubeA_to_cubeB"])
