"""A task scene driven by 7-D delta actions through the IK teleop engine or robosuite's OSC: reset/step at the control rate."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from mjteleop.errors import MjteleopError
from mjteleop.command import Command
from mjteleop.controller import TeleopController, arm_joint_ids
from mjteleop.ik.pose_target import Leash, Workspace
from mjteleop.ik.solver import IKSettings
from mjteleop.sim.actuation import JointDriver, PDGains, TorqueDriver
from mjteleop.sim.arm import actuator_joints
from mjteleop.sim.bundled import bundled_scene
from mjteleop.sim.indexing import as_slice
from mjteleop.sim.native import native_scene
from mjteleop.sim.robot import PANDA, Robot
from mjteleop.sim.scene import Scene
from mjteleop.tasks import TASKS, Task, TaskParams
from mjteleop.tasks.task import XYZW, xyzw

if TYPE_CHECKING:  # imported where --controller osc needs it: an IK session starts without the OSC
    from mjteleop.osc import OSCController

CONTROL_HZ = 20.0
ACTION_DIM = 7  # dx, dy, dz, drx, dry, drz, gripper
# Where the TCP target may go on the table scenes (world frame): over the table, above its top.
TABLE_WORKSPACE = Workspace(lower=np.array([-0.45, -0.45, 0.81]), upper=np.array([0.45, 0.45, 1.45]))
TABLE_OBSTACLES = ("table_collision",)
EEF_BODY = "robot0_right_hand"  # robosuite's robot0_eef_quat is this body's orientation
OSC_ORIGIN_SITE = "robot0_right_center"  # robosuite's base frame of OSC_POSE deltas, on the Panda's link0
CONTROLLERS = ("ik", "osc")  # mink IK + joint PD (any arm), robosuite's OSC_POSE (its action meaning)


STATE_INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION


@dataclass(frozen=True)
class EnvSnapshot:
    """One moment of an episode, as :meth:`TeleopEnv.snapshot` takes it."""

    physics: np.ndarray  # mj_getState(mjSTATE_INTEGRATION)
    controller: tuple
    steps: int


class UnknownTaskError(MjteleopError):
    """The task name is not one of :data:`mjteleop.tasks.TASKS`."""


class ControllerError(MjteleopError):
    """The controller name is not one of :data:`CONTROLLERS`, or the robot cannot be driven by it."""


class TeleopEnv:
    """Lift or Stack with the bundled Panda (or another robot), stepped by 7-D delta actions.

    ``step(action)`` takes robosuite's OSC_POSE delta layout: a base-frame twist in [-1, 1]^6
    (1 = 0.05 m / 0.5 rad per step) and a gripper value in [-1, 1] (-1 open, +1 closed).
    Observations are one dict of arrays with robosuite's key names, updated in place.
    ``controller="ik"`` moves a pose target by the twist and drives the arm there with mink IK and a
    joint PD; ``controller="osc"`` is robosuite 1.5.2's OSC_POSE (:mod:`mjteleop.osc`): an action
    moves the arm as far as it moves robosuite's (the bundled Panda gets robosuite's link inertias,
    armature, damping and physics options: :mod:`mjteleop.osc.dynamics`), and each episode starts as robosuite's playback
    starts it (controls and solver warm start zeroed, [time, qpos, qvel] set, mj_forward).
    """

    def __init__(
        self,
        task: str = "lift",
        robot: Robot = PANDA,
        scene: Scene | None = None,
        control_hz: float = CONTROL_HZ,
        ik_settings: IKSettings = IKSettings(),
        leash: Leash = Leash(),
        gains: PDGains = PDGains(),
        controller: str = "ik",
    ) -> None:
        if task not in TASKS:
            raise UnknownTaskError(f"unknown task {task!r}; choose one of: {', '.join(TASKS)}")
        if controller not in CONTROLLERS:
            raise ControllerError(f"unknown controller {controller!r}; choose one of: {', '.join(CONTROLLERS)}")
        self.controller_name = controller
        task_cls = TASKS[task]
        self.scene = scene if scene is not None else bundled_scene(task_cls.scene)
        if controller == "osc":  # robosuite's Panda dynamics too, so its actions move our arm as far as robosuite's
            from mjteleop.osc.dynamics import with_robosuite_dynamics

            self.scene = with_robosuite_dynamics(self.scene)
        if controller == "ik" and gains.driver == "native":  # a run-time model whose actuators run the joint PD
            joints = arm_joint_ids(self.scene.model, robot.tcp_site, joints=robot.joints)
            self.scene = native_scene(self.scene, joints)
        self.model, self.data = self.scene.model, self.scene.data
        self.robot = robot
        self.control_dt = 1.0 / control_hz
        self.controller = TeleopController(
            self.model,
            robot.tcp_site,
            spec=self.scene.spec,
            joints=robot.joints,
            gripper=robot.gripper_actuator,
            gripper_open=robot.gripper_open,
            control_dt=self.control_dt,
            velocity_limits=robot.velocity_limits,
            workspace=TABLE_WORKSPACE,
            leash=leash,
            ik_settings=ik_settings,
            gains=gains,
            obstacle_geoms=TABLE_OBSTACLES,
        )
        self.arm = self.controller.arm
        self.ik = self.controller.ik
        self.substeps = self.controller.substeps
        self.osc = self._osc(robot) if controller == "osc" else None
        self.task: Task = task_cls(self.model, self.arm, self.controller.gripper_ids)
        self.home_key = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, "home")
        self._command = Command()
        self.controller.reset(self.data)  # binds the driver to this scene's data
        self.params: TaskParams = {}
        self.steps = 0
        self.obs = self._allocate_observations()
        self._eef_body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, EEF_BODY)
        self._quat = np.zeros(4)
        self._copies = self._state_copies()
        self._state_size = mujoco.mj_stateSize(self.model, STATE_INTEGRATION)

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
        if self.osc is not None:  # robosuite's playback start, so its --use-actions starts where we did
            self.set_robosuite_state(self.robosuite_state())
        self.params = params
        self.steps = 0
        self._observe()
        return self.obs

    def robosuite_state(self) -> np.ndarray:
        """The physics state as robosuite flattens it: [time, qpos, qvel]."""
        data = self.data
        return np.concatenate(([data.time], data.qpos, data.qvel))

    def set_robosuite_state(self, state: np.ndarray, new_episode: bool = True) -> dict[str, np.ndarray]:
        """Set physics to a robosuite flattened state [time, qpos, qvel] the way its playback does
        (mj_resetData: ctrl, act and the solver's warm start zeroed; then the state; mj_forward).

        ``new_episode``: the OSC starts an episode here (gripper ramp at half open, the first action
        as robosuite's freshly built controller takes it); False keeps the controller's state going,
        as robosuite's does when a state is set in the middle of an episode."""
        model, data = self.model, self.data
        state = np.asarray(state, dtype=float)
        if state.shape != (1 + model.nq + model.nv,):
            raise ControllerError(f"a flattened state of this model has {1 + model.nq + model.nv} values, not {state.size}")
        mujoco.mj_resetData(model, data)
        data.time = state[0]
        data.qpos[:] = state[1 : 1 + model.nq]
        data.qvel[:] = state[1 + model.nq :]
        mujoco.mj_forward(model, data)
        if self.osc is not None:
            if new_episode:
                self.osc.reset(data)
            self._follow_goal()
        self._observe()
        return self.obs

    def step(self, action: np.ndarray) -> dict[str, np.ndarray]:
        """Advance one control step by a 7-D delta action."""
        if self.osc is not None:
            self.osc.step(self.data, action)
            mujoco.mj_kinematics(self.model, self.data)  # observations of the state reached, as in IK mode
            self._follow_goal()
            self.steps += 1
            self._observe()
            return self.obs
        command = self._command
        command.twist[:] = action[:6]
        command.gripper = float(action[6])
        self.controller.step(self.data, command)
        self.steps += 1
        self._observe()
        return self.obs

    def snapshot(self) -> EnvSnapshot:
        """Everything this episode's future depends on: the full integration state of the physics,
        the controller's IK and driver state, the step count (for rewind)."""
        physics = np.empty(self._state_size)
        mujoco.mj_getState(self.model, self.data, physics, STATE_INTEGRATION)
        osc = self.osc.snapshot() if self.osc is not None else None
        return EnvSnapshot(physics, (self.controller.snapshot(), osc), self.steps)

    def restore(self, snapshot: EnvSnapshot) -> dict[str, np.ndarray]:
        """Go back to a :meth:`snapshot` of this episode; continuing from there is bit-exact."""
        mujoco.mj_setState(self.model, self.data, snapshot.physics, STATE_INTEGRATION)
        teleop, osc = snapshot.controller
        self.controller.restore(self.data, teleop)
        if self.osc is not None:
            self.osc.restore(osc)
            self._follow_goal()
        self.steps = snapshot.steps
        self._observe()
        return self.obs

    def command_action(self, command: Command, out: np.ndarray) -> np.ndarray:
        """The 7-D action a device command asks for, into ``out``: what a session steps and records.

        IK mode: the twist, or for an absolute target the delta that brings the IK target there.
        OSC mode, as robosuite's device loop: the twist clipped to [-1, 1]; an absolute target
        gives the delta toward it from the grip site (robosuite's 0.05 m / 0.5 rad per unit, each
        part scaled down to fit); either way the goal is kept in the workspace box.
        """
        if self.osc is None:
            if command.target is None:
                out[:6] = command.twist
            else:
                self.ik.target.twist_toward(command.target[:3], command.target[3:], out)
        else:
            if command.target is None:
                np.clip(command.twist, -1.0, 1.0, out=out[:6])
            else:
                self._delta_toward(command.target, out)
            self._keep_goal_in_workspace(out)
        out[6] = command.gripper
        return out

    def _osc(self, robot: Robot) -> OSCController:
        """robosuite's OSC_POSE on this scene's arm (robosuite's Panda: its nominal posture in the null space)."""
        from mjteleop.osc import PANDA_INIT_QPOS, OSCController

        model = self.model
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, OSC_ORIGIN_SITE) < 0:
            raise ControllerError(f"--controller osc needs robosuite's base site {OSC_ORIGIN_SITE!r}, which "
                                  f"{robot.name}'s scene has not: use --controller ik")
        if self.controller.driver_type is not TorqueDriver:
            raise ControllerError(f"--controller osc drives torque motors (robosuite's Panda); {robot.name}'s arm has "
                                  "position servos: use --controller ik")
        posture = PANDA_INIT_QPOS if self.arm.dof == len(PANDA_INIT_QPOS) and robot.name == "panda" else self.arm.home_qpos
        return OSCController(model, robot.tcp_site, OSC_ORIGIN_SITE, joints=[model.joint(j).name for j in self.arm.joint_ids],
                             gripper=self.controller.gripper_ids, nullspace_qpos=posture, control_dt=self.control_dt)

    def _follow_goal(self) -> None:
        """Show the OSC's goal as the pose target (markers, HUD, rumble): at the leash when it is out of reach."""
        target, data = self.ik.target, self.data
        position, rotation = self.osc.goal_world(data)
        target.position[:] = position
        mujoco.mju_mat2Quat(target.quat, rotation.reshape(9))
        offset = position - data.site_xpos[self.osc.site_id]
        target.at_leash = float(offset @ offset) > target.leash.distance ** 2

    def _delta_toward(self, pose: np.ndarray, out: np.ndarray) -> None:
        """OSC action toward an absolute world pose (xyz + wxyz) from the grip site, each part at most 1."""
        data, osc = self.data, self.osc
        base = osc.origin_rotation(data)
        scale = np.asarray(osc.config.output_max)
        out[:3] = base.T @ (pose[:3] - data.site_xpos[osc.site_id])
        current, goal, inverse, turn = np.zeros(4), np.array(pose[3:7], dtype=float), np.zeros(4), np.zeros(4)
        mujoco.mju_mat2Quat(current, data.site_xmat[osc.site_id])
        mujoco.mju_normalize4(goal)
        mujoco.mju_negQuat(inverse, current)
        mujoco.mju_mulQuat(turn, goal, inverse)
        rotvec = np.zeros(3)
        mujoco.mju_quat2Vel(rotvec, turn, 1.0)  # world-frame rotation vector
        out[3:6] = base.T @ rotvec
        out[:6] /= scale
        for part in (out[:3], out[3:6]):
            peak = np.abs(part).max()
            if peak > 1.0:
                part /= peak

    def _keep_goal_in_workspace(self, out: np.ndarray) -> None:
        """Shorten the translation so the goal it sets stays in the workspace box (a start outside it may stay)."""
        data, osc = self.data, self.osc
        box = self.ik.target.workspace
        base = osc.origin_rotation(data)
        scale = osc.config.output_max[0]
        tcp = data.site_xpos[osc.site_id]
        goal = tcp + base @ (out[:3] * scale)
        inside = np.clip(goal, np.minimum(box.lower, tcp), np.maximum(box.upper, tcp))
        if not np.array_equal(inside, goal):
            out[:3] = base.T @ (inside - tcp) / scale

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
        obs = {key: np.zeros(size) for key, size in shapes.items()}
        obs.update(self.task.allocate_observations())
        return obs

    def _finger_qpos_adr(self) -> tuple[np.ndarray, np.ndarray]:
        """qpos and qvel addresses of the first two finger joints, in the gripper actuators' order."""
        joints = list(dict.fromkeys(j for a in self.controller.gripper_ids for j in actuator_joints(self.model, a)))[:2]
        return self.model.jnt_qposadr[joints], self.model.jnt_dofadr[joints]

    def _state_copies(self) -> list[tuple[np.ndarray, np.ndarray, slice | np.ndarray]]:
        """(observation, flat array of ``data``, where in it) for each observation, the robot's or the task's,
        that copies the state.

        The arrays of ``data`` are views held for the env's life (MjData never moves them), which saves
        the binding's getter on every step.
        """
        obs, data, arm = self.obs, self.data, self.arm
        qadr, vadr = self._finger_qpos_adr()
        copies = [
            (obs["robot0_joint_pos"], data.qpos, arm.qpos_adr),
            (obs["robot0_joint_vel"], data.qvel, arm.dof_adr),
            (obs["robot0_eef_pos"], data.site_xpos.reshape(-1), 3 * arm.tcp_site_id + np.arange(3)),
            (obs["robot0_gripper_qpos"][: qadr.size], data.qpos, qadr),
            (obs["robot0_gripper_qvel"][: vadr.size], data.qvel, vadr),
        ]
        if self._eef_body >= 0:  # robosuite 1.5.2: the eef body's quaternion (xyzw), not the site's
            copies.append((obs["robot0_eef_quat"], data.xquat.reshape(-1), 4 * self._eef_body + XYZW))
        copies += [(obs[key], src, adr) for key, (src, adr) in self.task.state_copies(data).items()]
        return [(dst, src, as_slice(adr)) for dst, src, adr in copies]

    def _observe(self) -> None:
        """The observations of the current state, into ``obs`` in place."""
        obs, data = self.obs, self.data
        for dst, src, where in self._copies:
            dst[:] = src[where]
        q = obs["robot0_joint_pos"]
        np.cos(q, out=obs["robot0_joint_pos_cos"])
        np.sin(q, out=obs["robot0_joint_pos_sin"])
        if self._eef_body < 0:
            mujoco.mju_mat2Quat(self._quat, data.site_xmat[self.arm.tcp_site_id])
            xyzw(self._quat, obs["robot0_eef_quat"])
        self.task.observe(data, obs["robot0_eef_pos"], obs)
