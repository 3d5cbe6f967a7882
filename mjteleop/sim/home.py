"""A home pose for an arm whose model has none: the end effector at a given pose, away from singularities."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mjteleop.errors import MjteleopError
from mjteleop.ik.mink_import import mink
from mjteleop.sim.arm import Arm

ATTEMPTS = 8  # starting postures tried (mid-range first, then seeded random ones)
ITERATIONS = 300  # IK iterations per attempt
POSITION_TOLERANCE = 1e-3  # m
ANGLE_TOLERANCE = 1e-2  # rad
LIMIT_MARGIN = 0.05  # rad (or m) the home keeps from the arm's joint limits (a quarter of a narrower range)


class HomeError(MjteleopError):
    """No joint configuration reaches the home pose."""


@dataclass(frozen=True)
class Home:
    """Arm joint positions of a home pose, how well conditioned it is and how far from the limits."""

    qpos: np.ndarray
    conditioning: float  # smallest singular value of the end effector's Jacobian
    limit_margin: float  # rad (or m) to the nearest joint limit


def find_home(model: mujoco.MjModel, arm: Arm, position: np.ndarray, rotation: np.ndarray,
              orientation_cost: float = 1.0, seed: int = 0) -> Home:
    """Arm joints that put the end effector at ``position`` / ``rotation`` (world, 3x3), best conditioned.

    Several starting postures are solved with mink to convergence; among those that reach the pose
    the one with the largest smallest singular value of the Jacobian (farthest from a singularity),
    weighted by the distance to the joint limits, wins. Deterministic for a given ``seed``.
    """
    low, high = arm.joint_range.T
    finite_low = np.where(np.isfinite(low), low, -np.pi)
    finite_high = np.where(np.isfinite(high), high, np.pi)
    rng = np.random.default_rng(seed)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.asarray(rotation, dtype=float).ravel())
    target = mink.SE3(np.r_[quat, position])
    frame = mink.FrameTask(arm.frame_name(model), arm.frame_type, position_cost=1.0, orientation_cost=orientation_cost,
                           lm_damping=1e-3)
    frame.set_target(target)
    posture = mink.PostureTask(model, cost=1e-3)
    limits = [_arm_limits(model, arm)]
    configuration = mink.Configuration(model)
    best: Home | None = None
    for attempt in range(ATTEMPTS):
        start = model.qpos0.copy()
        mid = 0.5 * (finite_low + finite_high)
        start[arm.qpos_adr] = mid if attempt == 0 else rng.uniform(finite_low, finite_high)
        configuration.update(start)
        posture.set_target(start)
        try:
            for iteration in range(ITERATIONS):
                velocity = mink.solve_ik(configuration, [frame, posture], 0.1, "daqp", damping=1e-3, limits=limits)
                configuration.integrate_inplace(velocity, 0.1)
                if iteration % 20 == 19 and _reached(frame.compute_error(configuration), orientation_cost, 0.1):
                    break
        except mink.exceptions.NoSolutionFound:  # this start's QP became infeasible: try the next one
            continue
        if not _reached(frame.compute_error(configuration), orientation_cost):
            continue
        q = configuration.q[arm.qpos_adr].copy()
        jacobian = frame.compute_jacobian(configuration)[:, arm.dof_adr]
        if orientation_cost == 0.0:
            jacobian = jacobian[:3]
        conditioning = float(np.linalg.svd(jacobian, compute_uv=False)[-1])
        margin = float(np.min(np.r_[q - low, high - q]))
        home = Home(q, conditioning, margin)
        if best is None or _score(home) > _score(best):
            best = home
    if best is None:
        raise HomeError(
            f"no home found: use --home-qpos Q1,...,Q{arm.dof} (no arm posture puts {arm.frame_name(model)!r} at "
            f"{np.round(position, 3).tolist()} pointing down within the joint limits; {ATTEMPTS} starts tried)"
        )
    return best


def _arm_limits(model: mujoco.MjModel, arm: Arm) -> mink.ConfigurationLimit:
    """mink's joint limits with only the arm's binding, each kept LIMIT_MARGIN inside (a quarter of a narrow range).

    A finger's 4 cm slide or a range given in degrees where radians were meant is narrower than
    twice a fixed margin, which makes every QP infeasible.
    """
    limit = mink.ConfigurationLimit(model)
    others = np.setdiff1d(np.arange(model.nq), arm.qpos_adr)
    limit.lower[others] = -mujoco.mjMAXVAL
    limit.upper[others] = mujoco.mjMAXVAL
    low, high = arm.joint_range.T
    margin = np.minimum(LIMIT_MARGIN, 0.25 * (high - low))
    limit.lower[arm.qpos_adr] = np.where(np.isfinite(low), low + margin, -mujoco.mjMAXVAL)
    limit.upper[arm.qpos_adr] = np.where(np.isfinite(high), high - margin, mujoco.mjMAXVAL)
    return limit


def _reached(error: np.ndarray, orientation_cost: float, scale: float = 1.0) -> bool:
    """Within the tolerances (times ``scale``)."""
    angle = np.linalg.norm(error[3:]) if orientation_cost else 0.0
    return bool(np.linalg.norm(error[:3]) <= POSITION_TOLERANCE * scale and angle <= ANGLE_TOLERANCE * scale)


def _score(home: Home) -> float:
    return home.conditioning * min(1.0, home.limit_margin / 0.3)
