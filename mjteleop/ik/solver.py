"""One mink differential-IK step: joint positions that move the TCP toward a pose target."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import daqp
import mujoco
import numpy as np

from mjteleop.ik.mink_import import mink
from mjteleop.ik.daqp_direct import direct_daqp
from mjteleop.ik.qp import InPlaceQP
from mjteleop.sim.arm import Arm
from mjteleop.sim.indexing import view


@dataclass(frozen=True)
class IKSettings:
    """Costs, limits and solver of the IK quadratic program."""

    position_cost: float = 1.0
    orientation_cost: float = 0.5
    posture_cost: float = 5e-3  # pulls the null space toward the home pose
    frame_lm_damping: float = 1e-4
    damping: float = 1e-4
    limit_margin: float = 0.02  # rad kept free of each joint limit
    collision_margin: float = 0.005  # m kept between hand and obstacles
    collision_detection: float = 0.05  # m at which the hand starts to feel obstacles


class DifferentialIK:
    """mink FrameTask + PostureTask under configuration, velocity and collision limits.

    Works on its own kinematic model (usually :func:`kinematic_model` of the scene) and keeps
    its own configuration: the joint targets it produced last. It never touches the simulation.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        arm: Arm,
        dt: float,
        settings: IKSettings = IKSettings(),
        hand_geoms: Sequence[str] = (),
        obstacle_geoms: Sequence[str] = (),
    ) -> None:
        self.model = model
        self.arm = arm
        self.dt = dt
        self.settings = settings
        self.configuration = mink.Configuration(model)
        self.frame_task = mink.FrameTask(
            arm.frame_name(model),
            arm.frame_type,
            position_cost=settings.position_cost,
            orientation_cost=settings.orientation_cost,
            lm_damping=settings.frame_lm_damping,
        )
        self.posture_task = mink.PostureTask(model, cost=settings.posture_cost)
        posture = model.qpos0.copy()
        posture[arm.qpos_adr] = arm.home_qpos
        self.posture_task.set_target(posture)
        velocities = {model.joint(j).name: v for j, v in zip(arm.joint_ids, arm.velocity_limits)}
        self.limits: list[mink.Limit] = [
            mink.ConfigurationLimit(model, min_distance_from_limits=settings.limit_margin),
            mink.VelocityLimit(model, velocities),
        ]
        if hand_geoms and obstacle_geoms:
            self.limits.append(
                mink.CollisionAvoidanceLimit(
                    model,
                    [(list(hand_geoms), list(obstacle_geoms))],
                    minimum_distance_from_collisions=settings.collision_margin,
                    collision_detection_distance=settings.collision_detection,
                )
            )
        self.tasks = [self.frame_task, self.posture_task]
        self.failures = 0
        self.frame_task.set_target(mink.SE3.identity())  # solve() writes each target into it
        self.qp = InPlaceQP(self.configuration, self.frame_task, self.posture_task, self.limits, dt, settings.damping)
        self._velocity = np.empty(model.nv)
        self._sense = np.zeros(self.qp.h.size, dtype=np.intc)  # every row an inequality; daqp.solve would allocate it
        qp = self.qp  # daqp's C solver on the QP's own arrays (None: this daqp's structs are not known; daqp.solve)
        self._daqp = direct_daqp(qp.H, qp.c, qp.G, qp.h, qp.lower) if qp.h.size else None
        self._dt = np.full(model.nv, dt)  # an array: numpy converts a Python scalar on every call
        self._qpos = self.configuration.data.qpos
        self._arm_qpos = view(self._qpos, arm.qpos_adr)

    def reset(self, q: np.ndarray) -> None:
        """Restart from the measured arm joint positions."""
        qpos = self.configuration.q.copy()
        qpos[self.arm.qpos_adr] = np.clip(q, *self.arm.joint_range.T)
        self.configuration.update(qpos)
        self.failures = 0

    def solve(self, position: np.ndarray, quat: np.ndarray) -> np.ndarray:
        """One QP toward the world-frame target; returns the new arm joint targets.

        mink's tasks and limits define the QP and :class:`~mjteleop.ik.qp.InPlaceQP` builds
        exactly ``mink.build_ik``'s (H, c, G, h) in arrays it reuses; daqp (qpsolvers' daqp
        backend, called directly: its C function on those arrays, :mod:`~mjteleop.ik.daqp_direct`)
        solves it. A QP without a solution (mink's NoSolutionFound
        case) or a non-finite one keeps the previous targets and counts a failure instead of
        raising into the control loop.
        """
        wxyz_xyz = self.frame_task.transform_target_to_world.wxyz_xyz
        wxyz_xyz[:4] = quat
        wxyz_xyz[4:] = position
        H, c, G, h = self.qp.build()
        if h.size == 0:
            delta, exitflag = np.linalg.solve(H, -c), 1
        elif self._daqp is not None:
            delta, exitflag = self._daqp.solve()
        else:
            delta, _, exitflag, _ = daqp.solve(H, c, G, h, self.qp.lower, self._sense)
        if exitflag < 1 or not math.isfinite(sum(delta.tolist())):  # a NaN or inf anywhere (Python floats: no ufunc call)
            self.failures += 1
            return self.joint_targets
        # Configuration.integrate_inplace's arithmetic, then only the kinematics the next QP reads.
        model, data = self.model, self.configuration.data
        np.divide(delta, self._dt, out=self._velocity)
        mujoco.mj_integratePos(model, self._qpos, self._velocity, self.dt)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        return self.joint_targets

    def mink_problem(self) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
        """(H, c, G, h) of ``mink.build_ik`` at the current configuration and target: the reference."""
        problem = mink.build_ik(self.configuration, self.tasks, self.dt, self.settings.damping, self.limits)
        return problem.P, problem.q, problem.G, problem.h

    def snapshot(self) -> tuple[np.ndarray, int]:
        """The IK configuration (its last joint targets) and failure count, for rewind."""
        return self.configuration.q.copy(), self.failures

    def restore(self, state: tuple[np.ndarray, int]) -> None:
        """Go back to a configuration taken by :meth:`snapshot`."""
        q, self.failures = state
        self.configuration.update(q)

    @property
    def joint_targets(self) -> np.ndarray:
        """The arm's joint targets (a copy of the IK configuration's)."""
        if self._arm_qpos is None:
            return self._qpos[self.arm.qpos_adr]
        return self._arm_qpos.copy()
