"""The torque motors' joint PD computed by MuJoCo's own actuators, so Python runs once per control step.

:class:`TorqueDriver` computes ``tau = M (kp (q* - q) + kd (qd* - qd)) + qfrc_bias`` in Python before
each of the 25 physics steps of a control step. With the inertia block ``M`` fixed during a control
step (as it is there), that PD is linear in (q, qd): with ``M = W W^T`` (Cholesky),
``M (kp e + kd ed) = sum_k w_k (kp w_k^T e + kd w_k^T ed)``. So the run-time model gets one fixed
tendon per arm joint whose coefficients are the columns ``w_k`` (set each control step in
``model.wrap_prm``), and the arm's own motors are retargeted at run time to those tendons as
position-like actuators (gain kp, bias -kp * length - kd * velocity): ctrl_k = w_k^T (q* + kd / kp * qd*)
is all that changes per physics step, a precomputed row per physics step, and the control step's physics steps
run in one call into MuJoCo with those rows (:class:`mjteleop.sim.batch.PhysicsBatch`). Gravity is
MuJoCo's ``gravcomp`` on every body the arm moves, routed through the arm joints' actuators
(``actgravcomp``) so it counts against the motors' torque limits (``jnt_actfrcrange``, clipped
joint by joint); Coriolis torques are left out. Nothing of this is in the recorded ``model_file``,
which keeps the plain torque motors that robosuite's controllers drive, and the actuator count
and the physics state layout stay as they are.

Where a motor saturates, PDGains' "scale" (the PD part of all joints scaled together, recomputed
every physics step) cannot be written as MuJoCo actuators: the scale the Python PD would take at a
control step's first physics step (where saturation peaks: the ramp's velocity jumps there),
computed from the state alone, scales the tendons (W by its square root) for the whole step, and
later physics steps clip joint by joint. Replay and rewind stay exact: everything per control step
is a function of the physics state and the driver's snapshot.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from mjteleop.sim.actuation import MOTOR, ActuationError, PDGains, TorqueDriver, actuator_kind
from mjteleop.sim.arm import Arm, joint_actuators
from mjteleop.sim.batch import PhysicsBatch
from mjteleop.sim.indexing import view
from mjteleop.sim.scene import Scene

DRIVE_TENDON = "mjteleop_drive{}"  # the run-time model's tendons, one per arm joint
_ARM_BODY_GRAVCOMP = 1.0


def add_native_drive(spec: mujoco.MjSpec, joints: Sequence[str], actuators: Sequence[int]) -> None:
    """Add what :class:`NativeTorqueDriver` needs to ``spec`` (a run-time copy, never the recorded one):
    one fixed tendon per arm joint (tendon k over joints k.., for a lower-triangular factor), the arm's motors (``actuators``, by index, one
    per joint) on those tendons so the compiled model has room for their moment arms (the driver puts
    them back on their joints until it runs), and gravcomp on every body the arm moves (MuJoCo
    computes gravcomp only for models compiled with some; the driver turns it on and off)."""
    for k in range(len(joints)):  # tendon k: column k of a lower-triangular factor, so joints k.. only
        tendon = spec.add_tendon(name=DRIVE_TENDON.format(k))
        for i, joint in enumerate(joints[k:]):
            tendon.wrap_joint(joint, 1.0 if i == 0 else 0.0)
    for k, index in enumerate(actuators):
        actuator = spec.actuators[index]
        actuator.trntype = mujoco.mjtTrn.mjTRN_TENDON
        actuator.target = DRIVE_TENDON.format(k)
    root = spec.joint(joints[0]).parent
    for body in [root, *root.find_all(mujoco.mjtObj.mjOBJ_BODY)]:
        body.gravcomp = _ARM_BODY_GRAVCOMP


def native_model(spec: mujoco.MjSpec, joints: Sequence[str], actuators: Sequence[int] | None = None,
                 options: mujoco.MjOption | None = None) -> mujoco.MjModel:
    """A run-time model of ``spec`` (left unchanged) for :class:`NativeTorqueDriver` on the arm ``joints``, each
    driven by one torque motor (``actuators``, their ids; found from ``spec``'s model when None):
    :func:`add_native_drive` on a copy, compiled, the motors back on their joints (so the arm is found
    as it is in ``spec``'s own model); ``options`` replace the compiled physics options."""
    copy = spec.copy()
    if actuators is None:
        probe = copy.compile()
        actuators = joint_actuators(probe, np.array([mujoco.mj_name2id(probe, mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints]))
    actuators = np.asarray(actuators, dtype=int)
    if np.any(actuators < 0):
        raise ActuationError("every arm joint needs one torque motor")
    add_native_drive(copy, joints, [int(a) for a in actuators])
    runtime = copy.compile()
    if options is not None:
        _copy_options(options, runtime.opt)
    joint_ids = np.array([mujoco.mj_name2id(runtime, mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints])
    runtime.actuator_trntype[actuators] = int(mujoco.mjtTrn.mjTRN_JOINT)  # plain motors until the driver runs
    runtime.actuator_trnid[actuators] = np.c_[joint_ids, np.full(joint_ids.size, -1)]
    low, high = motor_torque_range(runtime, actuators)
    limited = np.isfinite(low) | np.isfinite(high)
    runtime.jnt_actfrclimited[joint_ids] = limited  # the motors' torque limits, gravity included, at the joints
    runtime.jnt_actfrcrange[joint_ids] = np.where(limited[:, None], np.c_[np.maximum(low, -1e300), np.minimum(high, 1e300)], 0.0)
    runtime.jnt_actgravcomp[joint_ids] = 1
    return runtime


def motor_torque_range(model: mujoco.MjModel, actuators: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The joint torques each motor can give (its ctrl range times gain and gear, within its force range); inf: unlimited."""
    scale = (model.actuator_gainprm[actuators, 0] * model.actuator_gear[actuators, 0])[:, None]
    ctrl = np.sort(model.actuator_ctrlrange[actuators] * scale, axis=1)
    limited = model.actuator_ctrllimited[actuators].astype(bool)
    low, high = np.where(limited, ctrl[:, 0], -np.inf), np.where(limited, ctrl[:, 1], np.inf)
    force = np.sort(model.actuator_forcerange[actuators] * model.actuator_gear[actuators, 0][:, None], axis=1)
    forced = model.actuator_forcelimited[actuators].astype(bool)
    return np.where(forced, np.maximum(low, force[:, 0]), low), np.where(forced, np.minimum(high, force[:, 1]), high)


def native_scene(scene: Scene, joint_ids: Sequence[int]) -> Scene:
    """``scene`` with a run-time model for the native driver of the arm joints ``joint_ids`` (:func:`native_model`;
    the spec, which writes ``model_file``, stays ``scene``'s own); ``scene`` itself unless they are all torque motors.
    The physics options are ``scene.model``'s, so options set on the compiled model carry over."""
    model = scene.model
    joint_ids = np.asarray(joint_ids, dtype=int)
    actuators = joint_actuators(model, joint_ids)
    if np.any(actuators < 0) or not all(actuator_kind(model, int(a)) == MOTOR for a in actuators):
        return scene
    runtime = native_model(scene.spec, [model.joint(int(j)).name for j in joint_ids], actuators, model.opt)
    return Scene(scene.spec, runtime, mujoco.MjData(runtime))


def _copy_options(source: mujoco.MjOption, target: mujoco.MjOption) -> None:
    for name in dir(source):
        if name.startswith("_"):
            continue
        value = getattr(source, name)
        if callable(value):
            continue
        try:
            setattr(target, name, value)
        except (AttributeError, TypeError):
            pass


def drive_tendons(model: mujoco.MjModel, arm: Arm) -> np.ndarray | None:
    """The ids of the native drive's tendons in ``model`` (added by :func:`add_native_drive` for this arm), else None."""
    ids = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, DRIVE_TENDON.format(k)) for k in range(arm.dof)])
    if np.any(ids < 0):
        return None
    n = arm.dof
    adr = int(model.tendon_adr[ids[0]])
    for k, tendon in enumerate(ids):
        if int(model.tendon_adr[tendon]) != adr or int(model.tendon_num[tendon]) != n - k:
            return None
        wraps = slice(adr, adr + n - k)
        if np.any(model.wrap_type[wraps] != int(mujoco.mjtWrap.mjWRAP_JOINT)) or not np.array_equal(model.wrap_objid[wraps], arm.joint_ids[k:]):
            return None
        adr += n - k
    if model.ngravcomp == 0 or model.nJmom < n * (n + 1) // 2:  # gravcomp computed; room for the tendons' moment arms
        return None
    return ids


class NativeTorqueDriver(TorqueDriver):
    """:class:`TorqueDriver`'s joint PD run by MuJoCo's actuators on the drive tendons (see the module).

    Each control step (``begin``) factors the arm's inertia block, writes the tendons' coefficients
    and precomputes the rows of controls; ``step`` then runs the physics steps with them in one call
    (:class:`PhysicsBatch`), and ``advance`` writes the next row for a caller's own ``mj_step``.
    With "scale" saturation the PD is scaled for the whole control step by the Python PD's scale at
    its first physics step (where saturation peaks); later physics steps clip joint by joint.
    The driver retargets the arm's motors of the run-time model for good: one driver per model.
    """

    state_dependent = False  # the controls are a precomputed ramp: update() needs no forces of this state

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        arm: Arm,
        substeps: int,
        gains: PDGains = PDGains(),
        gripper_actuators: Sequence[int] | None = None,
        gripper_ctrl: Sequence[tuple[float, float]] | None = None,
    ) -> None:
        super().__init__(model, data, arm, substeps, gains, gripper_actuators, gripper_ctrl)
        tendons = drive_tendons(model, arm)
        if tendons is None:
            raise ActuationError("the model has no native drive tendons for this arm (native_model)")
        ids, n = arm.actuator_ids, arm.dof
        adr = int(model.tendon_adr[tendons[0]])
        self._coef = model.wrap_prm[adr : adr + n * (n + 1) // 2]  # tendon k's coefficients of joints k.., in order
        k, j = np.triu_indices(n)
        self._coef_index = j * n + k  # flat indices into W of tendon k's coefficient of joint j >= k, in order
        self._lower = np.tril(np.ones((n, n), dtype=bool))  # all mju_cholFactor reads and writes: W's upper triangle stays 0
        joints = arm.joint_ids
        limited = model.jnt_actfrclimited[joints].astype(bool)
        self._low_list = np.where(limited, model.jnt_actfrcrange[joints, 0], -np.inf).tolist()  # the joints' torque ranges
        self._high_list = np.where(limited, model.jnt_actfrcrange[joints, 1], np.inf).tolist()
        model.actuator_trntype[ids] = int(mujoco.mjtTrn.mjTRN_TENDON)
        model.actuator_trnid[ids] = np.c_[tendons, np.full(n, -1)]
        model.actuator_gear[ids] = 0.0
        model.actuator_gear[ids, 0] = 1.0
        model.actuator_gaintype[ids] = int(mujoco.mjtGain.mjGAIN_FIXED)
        model.actuator_gainprm[ids] = 0.0
        model.actuator_gainprm[ids, 0] = self.kp
        model.actuator_biastype[ids] = int(mujoco.mjtBias.mjBIAS_AFFINE)
        model.actuator_biasprm[ids] = 0.0
        model.actuator_biasprm[ids, 1] = -self.kp
        model.actuator_biasprm[ids, 2] = -self.kd
        model.actuator_ctrllimited[ids] = 0  # ctrl is a tendon length now; the joints' actfrcrange limits the torque
        model.actuator_forcelimited[ids] = 0
        self._chol = np.zeros((n, n))
        self._hold = np.zeros(model.nv)
        self._hold_arm = view(self._hold, arm.dof_adr)
        self._lead = self.kd / self.kp  # ctrl = W^T (q* + kd / kp * qd*)
        self._lead_velocity = np.zeros(n)
        self._rows = np.zeros((substeps, n))
        self._rows_ctrl = np.zeros((substeps, n))  # ctrl before each physics step of the control step
        self._batch = PhysicsBatch(model, data, substeps, ids)
        self.scale = 1.0  # of the PD in this control step (below 1 where a motor saturates)
        self.control_steps = 0  # begun by begin(), and of those the ones with the PD scaled down (for benchmarks and tests)
        self.scaled_steps = 0

    def reset(self, targets: np.ndarray, gripper: float) -> None:
        """Take the current inertia, then hold ``targets`` (the PD scaled if holding them saturates a motor)."""
        self._refresh_inertia()
        self._factor(self._first_step_scale(targets, self._still) if self._scale_saturated else 1.0)
        super(TorqueDriver, self).reset(targets, gripper)

    def begin(self, targets: np.ndarray) -> None:
        """Start the ramp to ``targets``: factor the inertia, scale the PD for this step, precompute the controls
        (the caller ran ``mj_kinematics`` on this state: the controller does, for the IK)."""
        self._refresh_inertia(kinematics=False)
        super(TorqueDriver, self).begin(targets)
        self._factor(self._first_step_scale(self._ramp[0], self._velocity) if self._scale_saturated else 1.0)
        np.multiply(self._velocity, self._lead, out=self._lead_velocity)
        np.add(self._ramp, self._lead_velocity, out=self._rows)
        np.matmul(self._rows, self._chol, out=self._rows_ctrl)
        self.control_steps += 1
        self.scaled_steps += self.scale < 1.0

    def step(self, targets: np.ndarray, gripper: float) -> None:
        self.set_gripper(gripper)
        self.begin(targets)
        self._batch.run(self._rows_ctrl)
        self._next = self.substeps

    def advance(self) -> None:
        """Write the next precomputed row of controls (the ramp's end, still, once it is over)."""
        if self._next < self.substeps:
            self._set_ctrl(self._rows_ctrl[self._next])
            self._next += 1
        else:
            self._write(self._ramp[-1], self._still)

    def _write(self, targets: np.ndarray, velocity: np.ndarray) -> None:
        np.multiply(velocity, self._lead, out=self._tmp)
        self._tmp += targets
        self._set_ctrl(self._tmp @ self._chol)

    def _factor(self, scale: float) -> None:
        """scale * M = W W^T (Cholesky, W lower-triangular); the tendons' coefficients are W's columns."""
        chol = self._chol
        np.copyto(chol, self.inertia, where=self._lower)
        mujoco.mju_cholFactor(chol, 0.0)  # W in the lower triangle
        if scale != 1.0:
            chol *= np.sqrt(scale)
        chol.take(self._coef_index, out=self._coef)
        self.scale = scale

    def _first_step_scale(self, first: np.ndarray, velocity: np.ndarray) -> float:
        """The Python PD's saturation scale at the first physics step toward ``first`` (1: no motor saturates):
        the largest s in [0, 1] with qfrc_bias + s * PD inside every joint's torque range, from this state alone."""
        model, data, arm = self.model, self.data, self.arm
        mujoco.mj_comVel(model, data)  # after _refresh_inertia's kinematics: the bias forces of this state
        mujoco.mj_rne(model, data, 0, self._hold)
        hold = self._hold_arm if self._hold_arm is not None else self._hold[arm.dof_adr]
        q = self._qpos if self._qpos is not None else data.qpos[arm.qpos_adr]
        qd = self._qvel if self._qvel is not None else data.qvel[arm.dof_adr]
        error, tmp = self._acc, self._tmp
        np.subtract(first, q, out=error)
        error *= self.kp
        np.subtract(velocity, qd, out=tmp)
        tmp *= self.kd
        error += tmp
        pd, hold = (self.inertia @ error).tolist(), hold.tolist()  # loops over 7 floats are faster here than numpy's
        for p, h, low, high in zip(pd, hold, self._low_list, self._high_list):
            if not low <= h + p <= high:  # NaN too, as numpy's comparisons have it
                break
        else:
            return 1.0  # no motor saturates
        scale = 1.0
        for p, h, low, high in zip(pd, hold, self._low_list, self._high_list):
            if p > 0.0:
                scale = min(scale, (high - h) / p)
            elif p < 0.0:
                scale = min(scale, (low - h) / p)
        return max(scale, 0.0)

    # -- rewind -------------------------------------------------------------------------------
    def snapshot(self) -> tuple:
        return super().snapshot(), self.inertia.copy(), self._chol.copy(), self.scale, self._rows_ctrl.copy()

    def restore(self, state: tuple) -> None:
        base, inertia, chol, scale, rows = state
        super().restore(base)
        self.inertia[:] = inertia
        self._chol[:] = chol
        chol.take(self._coef_index, out=self._coef)
        self.scale = scale
        self._rows_ctrl[:] = rows
