"""Advance physics by one control step, ramping the arm's joint targets across the substeps.

Two drivers share one interface (reset, set_gripper, begin/advance, step) and are chosen from
the arm's actuator type by :func:`make_driver`: position servos get their joint targets (plus a
gravity feed-forward where the model leaves gravity uncompensated), torque motors get a
joint-space PD with gravity compensation recomputed every substep.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from mjteleop.errors import MjteleopError
from mjteleop.sim.arm import Arm, subtree
from mjteleop.sim.indexing import view

POSITION, MOTOR, OTHER = "position servo", "torque motor", "other"
DRIVERS = ("native", "python")  # how torque motors get their joint PD: MuJoCo's actuators, or Python each physics step


class ActuationError(MjteleopError):
    """The arm's actuators cannot take joint position targets or joint torques."""


def actuator_kind(model: mujoco.MjModel, actuator: int) -> str:
    """POSITION when ctrl is a joint position target, MOTOR when ctrl scales a force, else OTHER.

    A position servo is an affine-bias actuator whose setpoint is ctrl itself (gain = -bias[1],
    as ``<position>`` writes it, gear 1); a motor has a fixed gain and no bias.
    """
    if int(model.actuator_dyntype[actuator]) == int(mujoco.mjtDyn.mjDYN_INTEGRATOR):
        return OTHER
    if int(model.actuator_gaintype[actuator]) != int(mujoco.mjtGain.mjGAIN_FIXED):
        return OTHER
    gain = float(model.actuator_gainprm[actuator, 0])
    bias = int(model.actuator_biastype[actuator])
    if bias == int(mujoco.mjtBias.mjBIAS_NONE) and gain != 0.0:
        return MOTOR
    gear = float(model.actuator_gear[actuator, 0])
    stiffness = -float(model.actuator_biasprm[actuator, 1])
    if bias == int(mujoco.mjtBias.mjBIAS_AFFINE) and gain > 0.0 and abs(stiffness - gain * gear) <= 1e-9 * gain and gear == 1.0:
        return POSITION
    return OTHER


def compensates_gravity(model: mujoco.MjModel, arm: Arm) -> bool:
    """True when every body the arm moves has gravcomp = 1: the model cancels its gravity itself."""
    bodies = subtree(model, int(model.jnt_bodyid[arm.joint_ids[0]]))
    return all(model.body_gravcomp[b] == 1.0 for b in bodies)


def _require_actuators(model: mujoco.MjModel, arm: Arm) -> None:
    if np.any(arm.actuator_ids < 0):
        missing = [model.joint(j).name for j, a in zip(arm.joint_ids, arm.actuator_ids) if a < 0]
        raise ActuationError(f"joints without an actuator: {', '.join(missing)}")


@dataclass(frozen=True)
class PDGains:
    """Joint-space PD stiffness as a natural frequency and damping ratio, scaled by each joint's inertia, and what
    happens where a torque motor saturates: "scale" the PD part of all joints together (keeps the motion's joint-space
    direction), or "clip" each motor alone as MuJoCo does (how files recorded before "scale" existed were made)."""

    frequency: float = 8.0  # Hz
    damping_ratio: float = 1.0
    saturation: str = "scale"
    driver: str = "native"  # "native": MuJoCo's actuators run the PD (mjteleop.sim.native); "python": every physics step in Python

    def __post_init__(self) -> None:
        if self.saturation not in ("scale", "clip"):
            raise ActuationError(f'saturation is "scale" or "clip", not {self.saturation!r}')
        if self.driver not in DRIVERS:
            raise ActuationError(f'driver is "native" or "python", not {self.driver!r}')


class JointDriver(abc.ABC):
    """Ramps the arm's joint targets across the substeps of a control step and writes ``data.ctrl``.

    ``begin(targets)`` starts a ramp from the previous targets to the new ones; each
    ``advance()`` writes the controls for the next point of it (the last point once it is
    over) and is meant to run right before one ``mj_step``; ``step`` does both for a whole
    control step. The gripper command (-1 open, +1 closed) maps linearly onto each gripper
    actuator's (open, closed) ctrl values (by default the top of its ctrl range opens).
    """

    state_dependent = False  # whether advance() reads forces that mj_step1 must have computed

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        arm: Arm,
        substeps: int,
        gripper_actuators: Sequence[int] | None = None,
        gripper_ctrl: Sequence[tuple[float, float]] | None = None,
    ) -> None:
        _require_actuators(model, arm)
        self.model = model
        self.data = data
        self.arm = arm
        self.substeps = substeps
        self._ramp = np.zeros((substeps, arm.dof))
        self._fractions = (np.arange(1, substeps + 1) / substeps)[:, None]
        self._previous = np.zeros(arm.dof)
        self._delta = np.zeros(arm.dof)
        self._velocity = np.zeros(arm.dof)  # of the ramp, joint units per second
        self._still = np.zeros(arm.dof)
        self._next = substeps  # index of the ramp point advance() writes next
        ids = arm.actuator_ids
        self._ctrl = view(data.ctrl, ids)
        if gripper_actuators is None:
            gripper_actuators = [arm.gripper_actuator_id] if arm.gripper_actuator_id >= 0 else []
        self.gripper_ids = np.array(gripper_actuators, dtype=int)
        if gripper_ctrl is None:
            gripper_ctrl = [(model.actuator_ctrlrange[g, 1], model.actuator_ctrlrange[g, 0]) for g in self.gripper_ids]
        ends = np.array(gripper_ctrl, dtype=float).reshape(-1, 2)
        self._gripper_open, self._gripper_closed = ends[:, 0].copy(), ends[:, 1].copy()
        self._gripper_span = self._gripper_closed - self._gripper_open
        self._gripper_tmp = np.zeros(self.gripper_ids.size)
        self._gripper_ctrl = view(data.ctrl, self.gripper_ids)  # a view of data.ctrl when the grippers are a contiguous run
        self._fresh_forces = self.state_dependent and model.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4

    def reset(self, targets: np.ndarray, gripper: float) -> None:
        """Hold ``targets`` from now on, without a ramp."""
        self._previous[:] = targets
        self._ramp[:] = targets
        self._velocity[:] = 0.0
        self._next = self.substeps
        self.write(targets)
        self.set_gripper(gripper)

    def set_gripper(self, command: float) -> None:
        """-1 opens fully, +1 closes fully."""
        if self.gripper_ids.size == 0:
            return
        closing = np.multiply(self._gripper_span, (min(max(command, -1.0), 1.0) + 1.0) * 0.5, out=self._gripper_tmp)
        if self._gripper_ctrl is not None:
            np.add(self._gripper_open, closing, out=self._gripper_ctrl)
        else:
            self.data.ctrl[self.gripper_ids] = self._gripper_open + closing

    def begin(self, targets: np.ndarray) -> None:
        """Start this control step's ramp from the previous targets to ``targets``."""
        np.subtract(targets, self._previous, out=self._delta)
        np.multiply(self._fractions, self._delta, out=self._ramp)
        self._ramp += self._previous
        np.multiply(self._delta, 1.0 / (self.substeps * self.model.opt.timestep), out=self._velocity)
        self._previous[:] = targets
        self._next = 0

    def advance(self) -> None:
        """Write the controls for the next point of the ramp, from the current state."""
        if self._next < self.substeps:
            self._write(self._ramp[self._next], self._velocity)
            self._next += 1
        else:
            self._write(self._ramp[-1], self._still)

    def write(self, targets: np.ndarray) -> None:
        """Write the controls that hold ``targets`` from the current state (no ramp, no physics)."""
        self._write(targets, self._still)

    def step(self, targets: np.ndarray, gripper: float) -> None:
        """Run ``substeps`` physics steps while the arm's targets ramp to ``targets``."""
        self.set_gripper(gripper)
        self.begin(targets)
        model, data = self.model, self.data
        for _ in range(self.substeps):
            if self._fresh_forces:
                mujoco.mj_step1(model, data)  # positions and velocities, bias forces of this state
                self.advance()
                mujoco.mj_step2(model, data)
            else:
                self.advance()
                mujoco.mj_step(model, data)

    def snapshot(self) -> tuple:
        """The ramp the next controls depend on, for rewind (``data.ctrl`` is in the physics state).

        A driver that reads forces without computing them first (RK4) also keeps the forces the
        last step left behind, since the physics state does not hold them.
        """
        forces = None
        if self.state_dependent and not self._fresh_forces:
            dofs = self.arm.dof_adr
            forces = (self.data.qfrc_bias[dofs].copy(), self.data.qfrc_gravcomp[dofs].copy())
        return self._previous.copy(), self._ramp.copy(), self._velocity.copy(), self._next, forces

    def restore(self, state: tuple) -> None:
        """Go back to a ramp taken by :meth:`snapshot`, after the physics state was restored."""
        previous, ramp, velocity, self._next, forces = state
        self._previous[:] = previous
        self._ramp[:] = ramp
        self._velocity[:] = velocity
        if forces is not None:
            dofs = self.arm.dof_adr
            self.data.qfrc_bias[dofs] = forces[0]
            self.data.qfrc_gravcomp[dofs] = forces[1]

    def _set_ctrl(self, values: np.ndarray) -> None:
        if self._ctrl is not None:
            self._ctrl[:] = values
        else:
            self.data.ctrl[self.arm.actuator_ids] = values

    @abc.abstractmethod
    def _write(self, targets: np.ndarray, velocity: np.ndarray) -> None:
        """Write the arm's controls toward joint ``targets`` moving at ``velocity``."""


class PositionServoDriver(JointDriver):
    """Writes joint position targets to position-servo actuators, linearly interpolated.

    Each control step moves the targets from their previous value to the new one in
    ``substeps`` equal increments, one per ``mj_step``, so the servos see no step input. With
    ``gravity_compensation`` each target is offset by the servo deflection that holds the
    gravity the model does not cancel itself (``qfrc_bias - qfrc_gravcomp``), so low-gain
    servos do not sag; a model whose arm bodies all have gravcomp = 1 needs no offset.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        arm: Arm,
        substeps: int,
        gravity_compensation: bool = False,
        gripper_actuators: Sequence[int] | None = None,
        gripper_ctrl: Sequence[tuple[float, float]] | None = None,
    ) -> None:
        self.gravity_compensation = gravity_compensation and not compensates_gravity(model, arm)
        self.state_dependent = self.gravity_compensation
        super().__init__(model, data, arm, substeps, gripper_actuators, gripper_ctrl)
        self._compliance = 1.0 / model.actuator_gainprm[arm.actuator_ids, 0]
        self._offset = np.zeros(arm.dof)
        self._command = np.zeros(arm.dof)

    def step(self, targets: np.ndarray, gripper: float) -> None:
        if self.gravity_compensation:
            super().step(targets, gripper)
            return
        # The controls are the ramp itself: write each point and step, with nothing in between.
        self.set_gripper(gripper)
        self.begin(targets)
        model, data, set_ctrl = self.model, self.data, self._set_ctrl
        for point in self._ramp:
            set_ctrl(point)
            mujoco.mj_step(model, data)
        self._next = self.substeps

    def _write(self, targets: np.ndarray, velocity: np.ndarray) -> None:
        if not self.gravity_compensation:
            self._set_ctrl(targets)
            return
        data, dofs = self.data, self.arm.dof_adr
        np.subtract(data.qfrc_bias[dofs], data.qfrc_gravcomp[dofs], out=self._offset)
        self._offset *= self._compliance
        np.add(targets, self._offset, out=self._command)
        self._set_ctrl(self._command)


class TorqueDriver(JointDriver):
    """Joint-space PD with gravity compensation on torque motors, recomputed every substep.

    tau = M (kp (q* - q) + kd (qd* - qd)) + qfrc_bias - qfrc_gravcomp, where q* ramps across the
    control step, qd* is the ramp's velocity and M is the arm's block of the joint-space inertia,
    refreshed every control step. ``kp`` and ``kd`` follow :class:`PDGains`, so every joint motion,
    coupled ones included, gets the same bandwidth: diagonal gains alone let a light coupled mode
    (two aligned joints turning against each other) ring at its own, much higher frequency.
    Where that torque is beyond a motor's ctrl range, the PD part is scaled down for all joints
    together (the arm slows along the same joint-space direction): clipping joint by joint, as
    MuJoCo would, turns a saturated shoulder into a spinning wrist on weak-wristed arms (Kinova Gen3).
    """

    state_dependent = True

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
        super().__init__(model, data, arm, substeps, gripper_actuators, gripper_ctrl)
        self.gains = gains
        ids = arm.actuator_ids
        self._ctrl_per_torque = 1.0 / (model.actuator_gainprm[ids, 0] * model.actuator_gear[ids, 0])
        omega = 2.0 * np.pi * gains.frequency
        self.kp = omega * omega
        self.kd = 2.0 * gains.damping_ratio * omega
        self.inertia = np.zeros((arm.dof, arm.dof))
        self._q = np.zeros(arm.dof)
        self._qd = np.zeros(arm.dof)
        self._acc = np.zeros(arm.dof)
        self._tau = np.zeros(arm.dof)
        self._tmp = np.zeros(arm.dof)
        self._full = np.zeros((model.nv, model.nv))
        dofs = view(np.arange(model.nv), arm.dof_adr)  # a contiguous run of dofs: a slice, not a copy by index
        self._block = (slice(dofs[0], dofs[-1] + 1),) * 2 if dofs is not None else np.ix_(arm.dof_adr, arm.dof_adr)
        # Views into data where the arm's entries are contiguous (the usual case): no copies per substep.
        self._qpos = view(data.qpos, arm.qpos_adr)
        self._qvel = view(data.qvel, arm.dof_adr)
        self._bias = view(data.qfrc_bias, arm.dof_adr)
        self._gravcomp = view(data.qfrc_gravcomp, arm.dof_adr) if np.any(model.body_gravcomp) else None
        self._unit_gain = bool(np.all(self._ctrl_per_torque == 1.0))
        limited = model.actuator_ctrllimited[ids].astype(bool)
        self._ctrl_low = np.where(limited, model.actuator_ctrlrange[ids, 0], -np.inf)
        self._ctrl_high = np.where(limited, model.actuator_ctrlrange[ids, 1], np.inf)
        self._pd = np.zeros(arm.dof)
        self._scale_saturated = gains.saturation == "scale"

    def reset(self, targets: np.ndarray, gripper: float) -> None:
        """Take the current joint-space inertia, then hold ``targets``."""
        self._refresh_inertia()
        super().reset(targets, gripper)

    def begin(self, targets: np.ndarray) -> None:
        """Start the ramp to ``targets``; the caller ran ``mj_kinematics`` on this state (the controller does, for the IK)."""
        self._refresh_inertia(kinematics=False)
        super().begin(targets)

    def _refresh_inertia(self, kinematics: bool = True) -> None:
        """The arm's inertia block at the current joint positions, computed here from them alone (not
        left over from the last substep), so a restored state gives the same gains: rewind is exact.
        ``kinematics=False``: the poses of this state are current already (mj_kinematics just ran)."""
        model, data = self.model, self.data
        if kinematics:
            mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_crb(model, data)
        mujoco.mj_fullM(model, data, self._full)
        self.inertia[:] = self._full[self._block]

    def _write(self, targets: np.ndarray, velocity: np.ndarray) -> None:
        data, arm = self.data, self.arm
        q = self._qpos if self._qpos is not None else data.qpos.take(arm.qpos_adr, out=self._q)
        qd = self._qvel if self._qvel is not None else data.qvel.take(arm.dof_adr, out=self._qd)
        acc, tmp, tau = self._acc, self._tmp, self._tau
        np.subtract(targets, q, out=acc)
        acc *= self.kp
        np.subtract(velocity, qd, out=tmp)
        tmp *= self.kd
        acc += tmp
        pd = self._pd
        np.matmul(self.inertia, acc, out=pd)  # the arm's full inertia block: coupled joints cannot ring
        np.copyto(tau, self._bias if self._bias is not None else data.qfrc_bias[arm.dof_adr])
        if self._gravcomp is not None:  # zero unless some body has gravcomp
            tau -= self._gravcomp
        if not self._unit_gain:
            tau *= self._ctrl_per_torque
            pd *= self._ctrl_per_torque
        tau += pd
        if self._scale_saturated and (np.any(tau > self._ctrl_high) or np.any(tau < self._ctrl_low)):
            tau -= pd
            pd *= self._saturation_scale(tau, pd)
            tau += pd
        self._set_ctrl(tau)

    def _saturation_scale(self, hold: np.ndarray, pd: np.ndarray) -> float:
        """The largest s in [0, 1] with hold + s * pd inside every motor's ctrl range (0 if hold alone is not)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            room = np.where(pd > 0, (self._ctrl_high - hold) / pd, np.where(pd < 0, (self._ctrl_low - hold) / pd, np.inf))
        return float(np.clip(np.min(room), 0.0, 1.0))


def make_driver(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    arm: Arm,
    substeps: int,
    gravity_compensation: bool = False,
    gains: PDGains = PDGains(),
    gripper_actuators: Sequence[int] | None = None,
    gripper_ctrl: Sequence[tuple[float, float]] | None = None,
) -> JointDriver:
    """The driver for the arm's actuators (see :func:`driver_type`); ``gripper_ctrl`` is (open, closed) per gripper.
    Torque motors get the native driver when ``gains`` ask for it and the model has its tendons
    (:func:`mjteleop.sim.native.native_model`), else the Python PD."""
    from mjteleop.sim.native import NativeTorqueDriver, drive_tendons

    if gains.driver == "native" and drive_tendons(model, arm) is not None:  # a run-time model of native_model()
        return NativeTorqueDriver(model, data, arm, substeps, gains, gripper_actuators, gripper_ctrl)
    if driver_type(model, arm) is TorqueDriver:
        return TorqueDriver(model, data, arm, substeps, gains, gripper_actuators, gripper_ctrl)
    return PositionServoDriver(model, data, arm, substeps, gravity_compensation, gripper_actuators, gripper_ctrl)


def driver_type(model: mujoco.MjModel, arm: Arm) -> type[JointDriver]:
    """PositionServoDriver when every arm actuator is a position servo, TorqueDriver when every one is a motor."""
    _require_actuators(model, arm)
    kinds = [actuator_kind(model, a) for a in arm.actuator_ids]
    if all(kind == POSITION for kind in kinds):
        return PositionServoDriver
    if all(kind == MOTOR for kind in kinds):
        return TorqueDriver
    described = ", ".join(f"{model.actuator(a).name} ({kind})" for a, kind in zip(arm.actuator_ids, kinds))
    raise ActuationError(f"the arm needs all position servos or all torque motors (gear 1 for servos), got: {described}")
