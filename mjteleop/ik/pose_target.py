"""The end-effector pose the operator steers: twist integration, leash and workspace box."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from mjteleop.command import MAX_STEP_ROTATION, MAX_STEP_TRANSLATION



@dataclass(frozen=True)
class Workspace:
    """An axis-aligned world-frame box that the target position never leaves."""

    lower: np.ndarray = field(default_factory=lambda: np.full(3, -np.inf))
    upper: np.ndarray = field(default_factory=lambda: np.full(3, np.inf))


@dataclass
class Leash:
    """How far the target may run ahead of the real TCP before it is pulled back."""

    distance: float = 0.06  # m
    angle: float = 0.6  # rad


class PoseTarget:
    """World-frame target position and orientation (wxyz), moved by base-frame twists in place."""

    def __init__(
        self,
        workspace: Workspace = Workspace(),
        leash: Leash = Leash(),
        max_translation: float = MAX_STEP_TRANSLATION,
        max_rotation: float = MAX_STEP_ROTATION,
    ) -> None:
        self.workspace = workspace
        self.leash = leash
        self.position = np.zeros(3)
        self.quat = np.array([1.0, 0.0, 0.0, 0.0])
        self._base_rot = np.eye(3)
        self._vec = np.zeros(3)
        self._step = np.zeros(6)
        self._scale = np.array([max_translation] * 3 + [max_rotation] * 3)
        self._dquat = np.zeros(4)
        self._tmp_quat = np.zeros(4)
        self._goal = np.zeros(3)
        self._goal_quat = np.zeros(4)
        self.at_leash = False  # the last apply_leash pulled the position back
        # The box as it applies now: widened at reset to a start outside it, shrinking back as the target moves in.
        self._lower = np.array(workspace.lower, dtype=float)
        self._upper = np.array(workspace.upper, dtype=float)
        self._widened = False  # whether that box is wider than the workspace's now

    def reset(self, position: np.ndarray, quat: np.ndarray, base_rotation: np.ndarray) -> None:
        """Put the target on the given world pose; twists are read in the base frame given by
        ``base_rotation`` (3x3, base to world). A start outside the workspace box is kept (the
        target does not jump); from there the target may only move toward the box."""
        self.position[:] = position
        self.quat[:] = quat
        self._base_rot[:] = base_rotation
        np.minimum(self.workspace.lower, self.position, out=self._lower)
        np.maximum(self.workspace.upper, self.position, out=self._upper)
        self._widened = self._box_widened()

    def apply_twist(self, twist: np.ndarray) -> None:
        """Move by a base-frame twist in [-1, 1]^6; rotation is about the TCP, in base axes."""
        step = self._step
        np.minimum(twist[:6], 1.0, out=step)  # ufuncs: np.clip's Python wrapper costs more here
        np.maximum(step, -1.0, out=step)
        step *= self._scale
        self.position += self._base_rot @ step[:3]
        rotvec = self._base_rot @ step[3:]
        angle = math.sqrt(rotvec @ rotvec)
        if angle > 0.0:
            rotvec /= angle
            mujoco.mju_axisAngle2Quat(self._dquat, rotvec, angle)
            mujoco.mju_mulQuat(self._tmp_quat, self._dquat, self.quat)
            mujoco.mju_normalize4(self._tmp_quat)
            self.quat[:] = self._tmp_quat
        self._clip_to_workspace()

    def twist_toward(self, position: np.ndarray, quat: np.ndarray, out: np.ndarray) -> np.ndarray:
        """The twist in [-1, 1]^6 that :meth:`apply_twist` needs to bring the target to a world pose.

        Its inverse, for absolute-mode devices: stepping with this twist makes the recorded action
        exactly the delta the target moved. A position outside the workspace counts as its nearest
        point inside; a pose more than one step away gives the largest step toward it (the linear
        and the angular part are each scaled down, keeping their direction, until they fit).
        """
        goal = self._goal
        np.clip(position, self.workspace.lower, self.workspace.upper, out=goal)
        goal -= self.position
        np.matmul(self._base_rot.T, goal, out=out[:3])
        self._goal_quat[:] = quat
        mujoco.mju_normalize4(self._goal_quat)
        mujoco.mju_negQuat(self._tmp_quat, self.quat)
        mujoco.mju_mulQuat(self._dquat, self._goal_quat, self._tmp_quat)
        mujoco.mju_quat2Vel(goal, self._dquat, 1.0)  # world-frame rotation vector, as apply_twist turns
        np.matmul(self._base_rot.T, goal, out=out[3:6])
        out[:6] /= self._scale
        for part in (out[:3], out[3:6]):
            peak = np.abs(part).max()
            if peak > 1.0:
                part /= peak
        return out

    def set_pose(self, position: np.ndarray, quat: np.ndarray) -> None:
        """Jump to an absolute world-frame pose (absolute-mode devices), then apply the box."""
        self.position[:] = position
        self.quat[:] = quat
        mujoco.mju_normalize4(self.quat)
        self._clip_to_workspace()

    def apply_leash(self, tcp_pos: np.ndarray, tcp_quat: np.ndarray) -> None:
        """Pull the target back to within the leash of the real TCP, so a blocked arm cannot wind up."""
        offset = self._vec
        np.subtract(self.position, tcp_pos, out=offset)
        dist = math.sqrt(offset @ offset)
        self.at_leash = dist > self.leash.distance
        if self.at_leash:
            offset *= self.leash.distance / dist
            np.add(tcp_pos, offset, out=self.position)
        mujoco.mju_subQuat(offset, self.quat, tcp_quat)
        angle = math.sqrt(offset @ offset)
        if angle > self.leash.angle:
            offset *= self.leash.angle / angle
            self.quat[:] = tcp_quat
            mujoco.mju_quatIntegrate(self.quat, offset, 1.0)

    def snapshot(self) -> np.ndarray:
        """The pose (xyz + wxyz) and the box as it applies now, for rewind; :meth:`restore` puts them back."""
        return np.concatenate((self.position, self.quat, self._lower, self._upper))

    def restore(self, state: np.ndarray) -> None:
        """Go back to a state taken by :meth:`snapshot` (the base frame is fixed within an episode)."""
        self.position[:] = state[:3]
        self.quat[:] = state[3:7]
        self._lower[:] = state[7:10]
        self._upper[:] = state[10:13]
        self._widened = self._box_widened()

    def _clip_to_workspace(self) -> None:
        """Keep the position in the box, and shrink a box widened at reset toward the workspace's."""
        np.minimum(self.position, self._upper, out=self.position)
        np.maximum(self.position, self._lower, out=self.position)
        if self._widened:  # else the shrinking below leaves the box as it is: skip its four ufuncs
            np.maximum(self._lower, np.minimum(self.position, self.workspace.lower), out=self._lower)
            np.minimum(self._upper, np.maximum(self.position, self.workspace.upper), out=self._upper)
            self._widened = self._box_widened()

    def _box_widened(self) -> bool:
        """Whether the box as it applies now is not the workspace's (lists: np.array_equal costs more)."""
        box = self.workspace
        return self._lower.tolist() != box.lower.tolist() or self._upper.tolist() != box.upper.tolist()
