"""Advance physics by one control step, ramping the arm's joint targets across the substeps."""

from __future__ import annotations

import mujoco
import numpy as np

from mjteleop.errors import MjteleopError
from mjteleop.sim.arm import Arm


class ActuationError(MjteleopError):
    """The arm's actuators cannot take joint position targets."""


class PositionServoDriver:
    """Writes joint position targets to position-servo actuators, linearly interpolated.

    Each control step moves the targets from their previous value to the new one in
    ``substeps`` equal increments, one per ``mj_step``, so the servos see no step input.
    The gripper command (-1 open, +1 closed) maps onto the gripper actuator's ctrl range.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, arm: Arm, substeps: int) -> None:
        if np.any(arm.actuator_ids < 0):
            missing = [model.joint(j).name for j, a in zip(arm.joint_ids, arm.actuator_ids) if a < 0]
            raise ActuationError(f"joints without an actuator: {', '.join(missing)}")
        self.model = model
        self.data = data
        self.arm = arm
        self.substeps = substeps
        self._ramp = np.zeros((substeps, arm.dof))
        self._fractions = (np.arange(1, substeps + 1) / substeps)[:, None]
        self._previous = np.zeros(arm.dof)
        self._delta = np.zeros(arm.dof)
        ids = arm.actuator_ids
        contiguous = np.array_equal(ids, np.arange(ids[0], ids[0] + ids.size))
        self._ctrl = data.ctrl[ids[0] : ids[0] + ids.size] if contiguous else None
        self._gripper_range = (
            model.actuator_ctrlrange[arm.gripper_actuator_id].copy() if arm.gripper_actuator_id >= 0 else None
        )

    def reset(self, targets: np.ndarray, gripper: float) -> None:
        """Hold ``targets`` from now on, without a ramp."""
        self._previous[:] = targets
        self._write(targets)
        self.set_gripper(gripper)

    def set_gripper(self, command: float) -> None:
        """-1 opens fully (top of the ctrl range), +1 closes fully (bottom)."""
        if self._gripper_range is None:
            return
        low, high = self._gripper_range
        self.data.ctrl[self.arm.gripper_actuator_id] = high - (min(max(command, -1.0), 1.0) + 1.0) * 0.5 * (high - low)

    def step(self, targets: np.ndarray, gripper: float) -> None:
        """Run ``substeps`` physics steps while the arm's targets ramp to ``targets``."""
        self.set_gripper(gripper)
        np.subtract(targets, self._previous, out=self._delta)
        np.multiply(self._fractions, self._delta, out=self._ramp)
        self._ramp += self._previous
        model, data = self.model, self.data
        for row in self._ramp:
            self._write(row)
            mujoco.mj_step(model, data)
        self._previous[:] = targets

    def _write(self, targets: np.ndarray) -> None:
        if self._ctrl is not None:
            self._ctrl[:] = targets
        else:
            self.data.ctrl[self.arm.actuator_ids] = targets
