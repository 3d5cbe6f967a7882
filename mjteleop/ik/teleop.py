"""The teleop engine: a twist per control step in, arm joint position targets out."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import mujoco
import numpy as np

from mjteleop.ik.pose_target import Leash, PoseTarget, Workspace
from mjteleop.ik.solver import DifferentialIK, IKSettings
from mjteleop.sim.arm import Arm


class TeleopIK:
    """Keeps an end-effector target, moves it by each twist and solves IK toward it.

    ``ik_model`` is the model the IK works on (by default the simulated model itself; the
    controller passes a :func:`~mjteleop.ik.kinematic_model.kinematic_model` of the scene).
    The target is leashed to the real TCP read from ``data`` and stays in the workspace box.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        arm: Arm,
        dt: float,
        ik_model: mujoco.MjModel | None = None,
        settings: IKSettings = IKSettings(),
        workspace: Workspace = Workspace(),
        leash: Leash = Leash(),
        hand_geoms: Sequence[str] = (),
        obstacle_geoms: Sequence[str] = (),
    ) -> None:
        self.arm = arm
        if ik_model is None or ik_model is model:
            ik_model, ik_arm = model, arm
        else:
            frame = arm.frame_name(model)
            site, body = (frame, None) if arm.frame_type == "site" else (None, frame)
            ik_arm = Arm.find(
                ik_model,
                site,
                joints=[model.joint(j).name for j in arm.joint_ids],
                velocity_limits=arm.velocity_limits,
                home_key=None,
                tcp_body=body,
            )
            ik_arm = replace(ik_arm, home_qpos=arm.home_qpos.copy())
        self.solver = DifferentialIK(ik_model, ik_arm, dt, settings, hand_geoms, obstacle_geoms)
        self.target = PoseTarget(workspace, leash)
        self.tcp_quat = np.zeros(4)
        self._data: mujoco.MjData | None = None  # the data whose TCP views _frame holds
        self._frame: tuple[np.ndarray, np.ndarray] = (np.zeros(3), np.zeros(9))

    def reset(self, data: mujoco.MjData) -> np.ndarray:
        """Put the target on the real TCP and restart the IK from the measured joints."""
        tcp_pos = self._read_tcp(data)
        base_rotation = data.xmat[self.arm.base_body_id].reshape(3, 3)
        self.target.reset(tcp_pos, self.tcp_quat, base_rotation)
        self.solver.reset(data.qpos[self.arm.qpos_adr])
        return self.solver.joint_targets

    def step(self, data: mujoco.MjData, twist: np.ndarray, pose: np.ndarray | None = None) -> np.ndarray:
        """Move the target by ``twist`` (or to the absolute world ``pose``, xyz + wxyz) and solve."""
        if pose is None:
            self.target.apply_twist(twist)
        else:
            self.target.set_pose(pose[:3], pose[3:])
        tcp_pos = self._read_tcp(data)
        self.target.apply_leash(tcp_pos, self.tcp_quat)
        return self.solver.solve(self.target.position, self.target.quat)

    def snapshot(self) -> tuple:
        """Target pose and solver configuration: the IK's whole state, for rewind."""
        return self.target.snapshot(), self.solver.snapshot()

    def restore(self, state: tuple) -> None:
        """Go back to a state taken by :meth:`snapshot`."""
        self.target.restore(state[0])
        self.solver.restore(state[1])

    def _read_tcp(self, data: mujoco.MjData) -> np.ndarray:
        """The TCP's world position (a view); its orientation goes into ``tcp_quat``."""
        if data is not self._data:  # views into data stay valid for its life: the binding's getters once per data
            self._data, self._frame = data, self.arm.frame_pose(data)
        position, rotation = self._frame
        mujoco.mju_mat2Quat(self.tcp_quat, rotation)
        return position
