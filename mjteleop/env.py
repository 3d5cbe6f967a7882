"""A task scene driven through the IK teleop engine: robosuite-style reset/step at the control rate."""

from __future__ import annotations

import mujoco
import numpy as np

from mjteleop.errors import MjteleopError
from mjteleop.command import Command
from mjteleop.controller import TeleopController
from mjteleop.ik.pose_target import Leash, Workspace
from mjteleop.ik.solver import IKSettings
from mjteleop.sim.actuation import JointDriver
from mjteleop.sim.arm import actuator_joints
from mjteleop.sim.bundled import bundled_scene
from mjteleop.sim.robot import PANDA, Robot
from mjteleop.sim.scene import Scene
from mjteleop.tasks import TASKS, Task, TaskParams

CONTROL_HZ = 20.0
ACTION_DIM = 7  # dx, dy, dz, drx, dry, drz, gripper
# Where the TCP target may go on the table scenes (world frame): over the table, above its top.
TABLE_WORKSPACE = Workspace(lower=np.array([-0.45, -0.45, 0.81]), upper=np.array([0.45, 0.45, 1.45]))
TABLE_OBSTACLES = ("table_collision",)
EEF_BODY = "robot0_right_hand"  # robosuite's robot0_eef_quat is this body's orientation


class UnknownTaskError(MjteleopError):
    """The task name is not one of :data:`mjteleop.tasks.TASKS`."""


class TeleopEnv:
    """Lift or Stack with the bundled Panda (or another robot), stepped by 7-D delta actions.

    ``step(action)`` takes robosuite's OSC_POSE delta layout: a base-frame twist in [-1, 1]^6
    (1 = 0.05 m / 0.5 rad per step) and a gripper value in [-1, 1] (-1 open, +1 closed).
    Observations are one dict of arrays with robosuite's key names, updated in place.
    """

    def __init__(
        self,
        task: str = "lift",
        robot: Robot = PANDA,
        scene: Scene | None = None,
        control_hz: float = CONTROL_HZ,
        ik_settings: IKSettings = IKSettings(),
        leash: Leash = Leash(),
    ) -> None:
        if task not in TASKS:
            raise UnknownTaskError(f"unknown task {task!r}; choose one of: {', '.join(TASKS)}")
        task_cls = TASKS[task]
        self.scene = scene if scene is not None else bundled_scene(task_cls.scene)
        self.model, self.data = self.scene.model, self.scene.data
        self.robot = robot
        self.control_dt = 1.0 / control_hz
        self.controller = TeleopController(
            self.model,
            robot.tcp_site,
            spec=self.scene.spec,
            joints=robot.joints,
            gripper=robot.gripper_actuator,
            control_dt=self.control_dt,
            velocity_limits=robot.velocity_limits,
            workspace=TABLE_WORKSPACE,
            leash=leash,
            ik_settings=ik_settings,
            obstacle_geoms=TABLE_OBSTACLES,
        )
        self.arm = self.controller.arm
        self.ik = self.controller.ik
        self.substeps = self.controller.substeps
        self.task: Task = task_cls(self.model, self.arm, self.controller.gripper_ids)
        self.home_key = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, "home")
        self._command = Command()
        self.controller.reset(self.data)  # binds the driver to this scene's data
        self.params: TaskParams = {}
        self.steps = 0
        self.obs = self._allocate_observations()
        self._finger_adr = self._finger_qpos_adr()
        self._eef_body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, EEF_BODY)
        self._quat = np.zeros(4)

    # -- episode ---------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> dict[str, np.ndarray]:
        """Start an episode: home pose, new task parameters drawn from ``seed``."""
        params = self.task.sample(np.random.default_rng(seed))
        return self.reset_to(params)

    def reset_to(self, params: TaskParams) -> dict[str, np.ndarray]:
        """Start an episode with given task parameters (replay uses this)."""
        model, data = self.model, self.data
        self.task.apply(model, params)
        mujoco.mj_setConst(model, data)  # refresh the constants derived from what apply() changed
        if self.home_key >= 0:
            mujoco.mj_resetDataKeyframe(model, data, self.home_key)
        else:
            mujoco.mj_resetData(model, data)
            data.qpos[self.arm.qpos_adr] = self.arm.home_qpos
        self.task.place(data, params)
        self.controller.reset(data, gripper=-1.0)
        self.params = params
        self.steps = 0
        self._observe()
        return self.obs

    def step(self, action: np.ndarray) -> dict[str, np.ndarray]:
        """Advance one control step by a 7-D delta action."""
        command = self._command
        command.twist[:] = action[:6]
        command.gripper = float(action[6])
        self.controller.step(self.data, command)
        self.steps += 1
        self._observe()
        return self.obs

    @property
    def driver(self) -> JointDriver:
        """What turns joint targets into the arm's controls."""
        return self.controller.driver

    def episode_xml(self) -> str:
        """The self-contained MJCF of the current episode (robosuite's ``model_file``)."""
        self.task.write_spec(self.scene.spec, self.params)
        return self.scene.to_xml()

    def success(self) -> bool:
        """The task's success check on the current state."""
        return self.task.success(self.data)

    def reward(self) -> float:
        """The task's staged shaped reward on the current state."""
        return self.task.reward(self.data)

    # -- observations ----------------------------------------------------------------------
    def _allocate_observations(self) -> dict[str, np.ndarray]:
        n = self.arm.dof
        shapes = {
            "robot0_joint_pos": n,
            "robot0_joint_pos_cos": n,
            "robot0_joint_pos_sin": n,
            "robot0_joint_vel": n,
            "robot0_eef_pos": 3,
            "robot0_eef_quat": 4,
            "robot0_gripper_qpos": 2,
            "robot0_gripper_qvel": 2,
        }
        shapes.update(self.task.observation_shapes())
        return {key: np.zeros(size) for key, size in shapes.items()}

    def _finger_qpos_adr(self) -> tuple[np.ndarray, np.ndarray]:
        """qpos and qvel addresses of the first two finger joints, in the gripper actuators' order."""
        joints = list(dict.fromkeys(j for a in self.controller.gripper_ids for j in actuator_joints(self.model, a)))[:2]
        return self.model.jnt_qposadr[joints], self.model.jnt_dofadr[joints]

    def _observe(self) -> None:
        obs, data, arm = self.obs, self.data, self.arm
        q = obs["robot0_joint_pos"]
        q[:] = data.qpos[arm.qpos_adr]
        np.cos(q, out=obs["robot0_joint_pos_cos"])
        np.sin(q, out=obs["robot0_joint_pos_sin"])
        obs["robot0_joint_vel"][:] = data.qvel[arm.dof_adr]
        eef = obs["robot0_eef_pos"]
        eef[:] = data.site_xpos[arm.tcp_site_id]
        quat = self._quat
        if self._eef_body >= 0:  # robosuite 1.5.2: the eef body's quaternion, not the site's
            quat[:] = data.xquat[self._eef_body]
        else:
            mujoco.mju_mat2Quat(quat, data.site_xmat[arm.tcp_site_id])
        obs["robot0_eef_quat"][:3] = quat[1:]
        obs["robot0_eef_quat"][3] = quat[0]
        qadr, vadr = self._finger_adr
        obs["robot0_gripper_qpos"][: qadr.size] = data.qpos[qadr]
        obs["robot0_gripper_qvel"][: vadr.size] = data.qvel[vadr]
        self.task.observe(data, eef, obs)
