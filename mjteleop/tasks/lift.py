"""robosuite's Lift: raise the cube more than 4 cm above the table."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from mjteleop.sim.arm import Arm
from mjteleop.tasks.task import FreeObject, Task, TaskParams, yaw_quat

HALF_SIZE_RANGE = (0.020, 0.022)  # m, drawn per axis
PLACEMENT_RANGE = 0.03  # m, |x|, |y| around the table centre
LIFT_HEIGHT = 0.04  # m above the table top for success
SIZE_DECIMALS = 5  # sizes are rounded to 0.01 mm so the model_file's decimal text reproduces them exactly


class Lift(Task):
    """One cube of random size, position and yaw on the table."""

    name = "Lift"
    scene = "lift"
    object_keys = ("cube_pos", "cube_quat", "gripper_to_cube_pos")

    def __init__(self, model: mujoco.MjModel, arm: Arm, gripper_actuators: Sequence[int] | None = None) -> None:
        super().__init__(model, arm, gripper_actuators)
        self.cube = FreeObject(model, "cube_main", "cube_g0")

    def _shapes(self) -> dict[str, int]:
        return {"cube_pos": 3, "cube_quat": 4, "gripper_to_cube_pos": 3}

    def sample(self, rng: np.random.Generator) -> TaskParams:
        half = np.round(rng.uniform(*HALF_SIZE_RANGE, size=3), SIZE_DECIMALS)
        x, y = rng.uniform(-PLACEMENT_RANGE, PLACEMENT_RANGE, size=2)
        return {"cube_half_size": half.tolist(), "cube_xy": [float(x), float(y)], "cube_yaw": float(rng.uniform(0, 2 * np.pi))}

    def apply(self, model: mujoco.MjModel, params: TaskParams) -> None:
        self.cube.resize_box(model, np.asarray(params["cube_half_size"]))

    def write_spec(self, spec: mujoco.MjSpec, params: TaskParams) -> None:
        for name in ("cube_g0", "cube_g0_vis"):
            spec.geom(name).size = params["cube_half_size"]

    def place(self, data: mujoco.MjData, params: TaskParams) -> None:
        x, y = params["cube_xy"]
        z = self.table_height + params["cube_half_size"][2]
        self.cube.place(data, np.array([x, y, z]), yaw_quat(params["cube_yaw"]))

    def cube_height(self, data: mujoco.MjData) -> float:
        """Height of the cube's centre above the table top."""
        return float(self.cube.position(data)[2]) - self.table_height

    def success(self, data: mujoco.MjData) -> bool:
        return self.cube_height(data) > LIFT_HEIGHT

    def reward(self, data: mujoco.MjData) -> float:
        """robosuite's Lift shaping: reach (up to 1) + grasp (0.25); success is worth 2.25."""
        if self.success(data):
            return 1.0
        dist = float(np.linalg.norm(data.site_xpos[self.arm.tcp_site_id] - self.cube.position(data)))
        reward = 1.0 - np.tanh(10.0 * dist)
        if self.gripper.grasping(data, self.cube.geom_id):
            reward += 0.25
        return reward / 2.25

    def state_copies(self, data: mujoco.MjData) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        position, quat = self.cube.pose_sources(data)
        return {"cube_pos": position, "cube_quat": quat}

    def observe(self, data: mujoco.MjData, eef_pos: np.ndarray, obs: dict[str, np.ndarray]) -> None:
        np.subtract(obs["cube_pos"], eef_pos, out=obs["gripper_to_cube_pos"])  # robosuite 1.5: cube - eef
