"""robosuite 1.5.2's OSC_POSE controller and Panda gripper, in numpy on MuJoCo (no robosuite at run time).

One action per control step: at the first physics substep the goal pose is set from the pose
achieved then (in the frame of the arm's base site), and every substep the torques are recomputed
from the state ``mj_step1`` just computed: task-space PD with the decoupled operational-space
inertias, gravity and Coriolis from ``qfrc_bias``, a null-space pull toward robosuite's nominal
posture, clipped to the actuators' ctrl range. The arithmetic follows robosuite's operation for
operation (see /work/shared/reference/robosuite_osc.md), so torques agree to rounding.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from mjteleop.osc.opspace import inv, nullspace_torques, task_inertias
from mjteleop.osc.rotations import axisangle2quat, make_pose, orientation_error, pose_inv, quat2mat
from mjteleop.sim.arm import Arm, ArmSpecError, name2id
from mjteleop.sim.indexing import as_slice

def _full_inertia(model: mujoco.MjModel, data: mujoco.MjData, out: np.ndarray) -> None:
    """mj_fullM: the dense joint-space inertia (MuJoCo 4 takes data, MuJoCo 3 the sparse qM)."""
    if hasattr(data, "qM"):
        mujoco.mj_fullM(model, out, data.qM)
    else:
        mujoco.mj_fullM(model, data, out)


# robosuite's Panda init_qpos (models/robots/manipulators/panda_robot.py): the null-space target of its playback.
PANDA_INIT_QPOS = (0.0, np.pi / 16.0, 0.0, -np.pi / 2.0 - np.pi / 3.0, 0.0, np.pi - 0.2, np.pi / 4)
PANDA_GRIPPER_SIGNS = (-1.0, 1.0)  # robosuite's PandaGripper.format_action: finger 1 closes down, finger 2 up


@dataclass(frozen=True)
class OSCConfig:
    """robosuite's default Panda OSC_POSE (controllers/config/robots/default_panda.json) and GRIP gripper."""

    kp: float = 150.0
    damping_ratio: float = 1.0
    input_max: float = 1.0
    output_max: tuple[float, ...] = (0.05, 0.05, 0.05, 0.5, 0.5, 0.5)  # m and rad per unit action
    uncouple_pos_ori: bool = True
    nullspace_kp: float = 10.0
    gripper_speed: float = 0.2  # of the stroke per action, from half open
    gripper_signs: tuple[float, ...] = PANDA_GRIPPER_SIGNS


class GripperRamp:
    """robosuite's Panda gripper: g moves by +-speed*sign(u) per action from 0, ctrl = mid + half*g per actuator."""

    def __init__(self, model: mujoco.MjModel, actuators: Sequence[int], config: OSCConfig) -> None:
        self.ids = np.asarray(actuators, dtype=int)
        signs = np.asarray(config.gripper_signs[: self.ids.size], dtype=float)
        self._step = signs * config.gripper_speed
        low, high = model.actuator_ctrlrange[self.ids, 0].copy(), model.actuator_ctrlrange[self.ids, 1].copy()
        self._low, self._high = low, high
        self._mid = 0.5 * (high + low)
        self._half = 0.5 * (high - low)
        self.g = np.zeros(self.ids.size)

    def reset(self) -> None:
        self.g = np.zeros(self.ids.size)

    def update(self, command: float) -> None:
        """One policy step of the ramp (robosuite's format_action)."""
        self.g = np.clip(self.g + self._step * np.sign(np.array([command])), -1.0, 1.0)

    def ctrl(self) -> np.ndarray:
        """The gripper actuators' controls for the current ramp value (SimpleGripController, then the robot's clip)."""
        return np.clip(self._mid + self._half * np.clip(self.g, -1.0, 1.0), self._low, self._high)


class OSCController:
    """Turns 7-D OSC_POSE delta actions (robosuite's meaning) into the arm's torques and the gripper's controls.

    ``site`` is the end effector robosuite controls (its grip site), ``origin_site`` the arm's base
    frame the deltas are read in (robosuite's ``robot0_right_center``). Arm joints are inferred
    from the site (or named); their actuators must be torque motors, as robosuite's Panda has.
    ``nullspace_qpos`` is the posture the null space is pulled toward (robosuite's Panda init_qpos).
    Call :meth:`reset` with the ``data`` to drive, then :meth:`step` once per action.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        site: str = "gripper0_right_grip_site",
        origin_site: str = "robot0_right_center",
        *,
        joints: Sequence[str] | None = None,
        gripper: Sequence[str | int] = (),
        config: OSCConfig = OSCConfig(),
        nullspace_qpos: Sequence[float] = PANDA_INIT_QPOS,
        control_dt: float = 0.05,
    ) -> None:
        self.model = model
        self.config = config
        gripper_ids = [g if isinstance(g, (int, np.integer)) else name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, g) for g in gripper]
        self.arm = Arm.find(model, site, joints=list(joints) if joints is not None else None,
                            gripper_actuator=gripper_ids[0] if gripper_ids else None, home_key=None)
        self.site_id = name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
        self.origin_id = name2id(model, mujoco.mjtObj.mjOBJ_SITE, origin_site)
        self.substeps = max(1, round(control_dt / model.opt.timestep))
        self.q0 = np.array(nullspace_qpos, dtype=float)
        if self.q0.shape != (self.arm.dof,):
            raise ArmSpecError(f"nullspace_qpos has {self.q0.size} values; the arm has {self.arm.dof} joints")
        self.qpos_index = self.arm.qpos_adr
        self.qvel_index = self.arm.dof_adr
        self.actuators = self.arm.actuator_ids
        self._ctrl = as_slice(self.actuators)
        self.ctrl_low = model.actuator_ctrlrange[self.actuators, 0].copy()
        self.ctrl_high = model.actuator_ctrlrange[self.actuators, 1].copy()
        self.gripper = GripperRamp(model, gripper_ids, config)
        # robosuite's scale_action and gains, in its own arithmetic
        out_max = np.array(config.output_max, dtype=float)
        out_min = -out_max
        in_max, in_min = np.full(6, config.input_max), np.full(6, -config.input_max)
        self.input_min, self.input_max = in_min, in_max
        self._scale = abs(out_max - out_min) / abs(in_max - in_min)
        self._out_shift = (out_max + out_min) / 2.0
        self._in_shift = (in_max + in_min) / 2.0
        self.kp = np.ones(6) * config.kp
        self.kd = 2 * np.sqrt(self.kp) * config.damping_ratio
        nv = model.nv
        self._jac, self._base_jac = np.zeros((6, nv)), np.zeros((6, nv))  # grip site's, base site's: position rows, rotation rows
        self._full_mass = np.zeros((nv, nv))
        self._dofs, self._qpos = as_slice(self.qvel_index), as_slice(self.qpos_index)
        self.goal_pos = np.zeros(3)  # in the origin frame
        self.goal_ori = np.eye(3)
        self.torques = np.zeros(self.arm.dof)  # the last unclipped arm torques
        self._data: mujoco.MjData | None = None
        self._scratch: mujoco.MjData | None = None
        self._built: dict[str, np.ndarray] = {}
        self._first = False

    # -- episode ---------------------------------------------------------------------------
    def reset(self, data: mujoco.MjData) -> None:
        """Start an episode on ``data`` as robosuite's playback (and collector) start one.

        The gripper ramp goes back to 0 (half open). robosuite builds its controller at the nominal
        posture (a deterministic reset: the model's qpos0 with the arm at ``nullspace_qpos``, at
        rest) and its first update is skipped, so the first substep of the first action reads
        the arm's pose, Jacobians, joints and inertia from there, not from the episode's start
        state (only the base frame and qfrc_bias are read live). This does the same.
        """
        self._data = data
        self.gripper.reset()
        scratch = self._scratch if self._scratch is not None else mujoco.MjData(self.model)
        self._scratch = scratch
        mujoco.mj_resetData(self.model, scratch)
        scratch.qpos[self.qpos_index] = self.q0
        mujoco.mj_forward(self.model, scratch)
        self._read(scratch)
        self._built = self._readings()
        self.goal_pos = self.ref_pos.copy()  # robosuite's reset_goal (world frame; the first action replaces it)
        self.goal_ori = self.ref_ori.copy()
        self._first = True
        mujoco.mj_forward(self.model, data)

    def step(self, data: mujoco.MjData, action: np.ndarray) -> None:
        """One control step: ``substeps`` x (mj_step1, goal at the first, torques and gripper into ctrl, mj_step2)."""
        model = self.model
        for i in range(self.substeps):
            mujoco.mj_step1(model, data)
            self._read(data)
            if i == 0:
                self._first_readings()
                self._set_goal(action)
                gripper = self.gripper.ctrl()  # the ramp moves once per action
            self._write(data, self._compute(), gripper)
            mujoco.mj_step2(model, data)

    def substep0_torques(self, data: mujoco.MjData, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the first substep of :meth:`step` writes for ``action`` on the current state: the arm torques
        unclipped and clipped to ctrlrange (mj_step1 runs, the goal and gripper ramp are set; no mj_step2)."""
        mujoco.mj_step1(self.model, data)
        self._read(data)
        self._first_readings()
        self._set_goal(action)
        torques = self._compute()
        return torques.copy(), np.clip(torques, self.ctrl_low, self.ctrl_high)

    def snapshot(self) -> tuple:
        """The goal, the gripper ramp and whether the first action is still to come: all a later step
        depends on beyond the physics state (rewind)."""
        return self.goal_pos.copy(), self.goal_ori.copy(), self.gripper.g.copy(), self._first

    def restore(self, state: tuple) -> None:
        """Go back to a :meth:`snapshot` (after the physics state was restored)."""
        goal_pos, goal_ori, g, self._first = state
        self.goal_pos, self.goal_ori, self.gripper.g = goal_pos.copy(), goal_ori.copy(), g.copy()

    def goal_world(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """The goal position and rotation matrix in the world frame (for markers and the workspace box)."""
        origin_pos, origin_ori = data.site_xpos[self.origin_id], data.site_xmat[self.origin_id].reshape(3, 3)
        return origin_pos + origin_ori @ self.goal_pos, origin_ori @ self.goal_ori

    def origin_rotation(self, data: mujoco.MjData) -> np.ndarray:
        """The base frame's rotation (base to world) that action deltas are read in."""
        return data.site_xmat[self.origin_id].reshape(3, 3).copy()

    # -- robosuite's steps -----------------------------------------------------------------
    def _read(self, data: mujoco.MjData) -> None:
        """robosuite's Controller.update and update_origin on the state mj_step1 left.

        The Jacobians and the inertia are views into buffers the next read overwrites (the stale first readings
        are copies)."""
        model, jac, base, dofs = self.model, self._jac, self._base_jac, self._dofs
        self.origin_pos = data.site_xpos[self.origin_id].copy()
        self.origin_ori = data.site_xmat[self.origin_id].reshape(3, 3).copy()
        self.ref_pos = data.site_xpos[self.site_id].copy()
        self.ref_ori = data.site_xmat[self.site_id].reshape(3, 3).copy()
        mujoco.mj_jacSite(model, data, jac[:3], jac[3:], self.site_id)
        self.ref_vel = jac @ data.qvel  # position rows, then rotation rows
        self.jac_full = jac[:, dofs]
        mujoco.mj_jacSite(model, data, base[:3], base[3:], self.origin_id)
        self.base_vel = base @ data.qvel
        self.joint_pos = data.qpos[self._qpos].copy()
        self.joint_vel = data.qvel[dofs].copy()
        _full_inertia(model, data, self._full_mass)
        self.mass = self._full_mass[dofs, dofs] if isinstance(dofs, slice) else self._full_mass[np.ix_(dofs, dofs)]
        self.bias = data.qfrc_bias[dofs].copy()

    _STALE = ("ref_pos", "ref_ori", "ref_vel", "jac_full", "joint_pos", "joint_vel", "mass")
    # what robosuite's Controller.update reads (not the origin, not qfrc_bias)

    def _readings(self) -> dict[str, np.ndarray]:
        return {name: getattr(self, name).copy() for name in self._STALE}

    def _first_readings(self) -> None:
        """At the first substep of an episode's first action: the readings robosuite's controller took when built."""
        if self._first:
            for name, value in self._built.items():
                setattr(self, name, value.copy())
            self._first = False

    def _set_goal(self, action: np.ndarray) -> None:
        """OperationalSpaceController.set_goal (delta, base frame, "achieved") and the gripper's format_action."""
        action = np.asarray(action, dtype=float)
        delta = np.clip(action[:6], self.input_min, self.input_max)
        scaled = (delta - self._in_shift) * self._scale + self._out_shift
        origin_inv = pose_inv(make_pose(self.origin_pos, self.origin_ori))
        self.goal_pos = self._world_to_origin(origin_inv, self.ref_pos) + scaled[0:3]
        rotation = quat2mat(axisangle2quat(scaled[3:6]))
        self.goal_ori = np.dot(rotation, origin_inv.dot(make_pose(self.ref_pos, self.ref_ori))[:3, :3])
        if self.gripper.ids.size and action.size > 6:
            self.gripper.update(float(action[6]))

    @staticmethod
    def _world_to_origin(origin_inv: np.ndarray, vec: np.ndarray) -> np.ndarray:
        world = np.eye(4)
        world[:3, 3] = vec
        return origin_inv.dot(world)[:3, 3]

    def _compute(self) -> np.ndarray:
        """OperationalSpaceController.run_controller: the arm torques, unclipped."""
        desired_pos = self.origin_pos + self.origin_ori @ self.goal_pos
        desired_ori = self.origin_ori @ self.goal_ori
        error = np.empty(6)  # position, orientation
        error[:3] = desired_pos - self.ref_pos
        error[3:] = orientation_error(desired_ori, self.ref_ori)
        vel_error = self.base_vel - self.ref_vel
        force_torque = error * self.kp + vel_error * self.kd  # robosuite's desired force, then torque
        jac, mass = self.jac_full, self.mass
        jac_mass_inv = jac @ inv(mass)
        lambda_full, lambda_pos, lambda_ori = task_inertias(jac_mass_inv, jac)
        if self.config.uncouple_pos_ori:
            wrench = np.concatenate([lambda_pos @ force_torque[:3], lambda_ori @ force_torque[3:]])
        else:
            wrench = lambda_full @ force_torque
        torques = jac.T @ wrench + self.bias
        torques += nullspace_torques(mass, jac_mass_inv, jac, lambda_full, self.q0, self.joint_pos, self.joint_vel,
                                     self.config.nullspace_kp)
        self.torques = torques
        return torques

    def _write(self, data: mujoco.MjData, torques: np.ndarray, gripper: np.ndarray) -> None:
        data.ctrl[self._ctrl] = np.maximum(np.minimum(torques, self.ctrl_high), self.ctrl_low)  # np.clip, without its wrapper
        if self.gripper.ids.size:
            data.ctrl[self.gripper.ids] = gripper
