"""The operational-space inertias and null-space torques of robosuite 1.5.2's OSC (control_utils.py), in few numpy calls.

robosuite takes three pseudo-inverses (svd) per physics step: of J M^-1 J^T and of its position and rotation
blocks. These matrices are symmetric positive definite and, on the Panda away from singularities, well-conditioned
(1-norm condition below 200 on Lift episodes), where the pseudo-inverse is the inverse to cond * eps: one batched
``inv`` gives all three. Near a singularity (the bound ``WELL_CONDITIONED`` exceeded) robosuite's own pinv is used.
"""

from __future__ import annotations

import numpy as np

WELL_CONDITIONED = 1e5  # max |a_ij| max |inv(a)_ij| up to which pinv is taken as inv (1-norm condition <= 36 times it)


def pinv(a: np.ndarray) -> np.ndarray:
    """np.linalg.pinv of a real matrix (rcond 1e-15), the same operations without its generic checks: bit-equal, twice as fast."""
    u, s, vt = np.linalg.svd(a, full_matrices=False)
    large = s > 1e-15 * s.max()
    s = np.divide(1, s, where=large, out=s)
    s[~large] = 0
    return np.matmul(vt.T, np.multiply(s[:, np.newaxis], u.T))


def inv(a: np.ndarray) -> np.ndarray:
    """The inverse of each matrix in ``a`` (one batched LAPACK call); LinAlgError where one is singular."""
    return np.linalg.inv(a)


def task_inertias(jac_mass_inv: np.ndarray, jac: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Full, positional and rotational task-space inertias: pinv of J M^-1 J^T, of J_pos M^-1 J_pos^T and of
    J_ori M^-1 J_ori^T (the diagonal blocks of the first), from J M^-1 and a 6-row J.

    The full matrix and the block-diagonal matrix of its two blocks are inverted in one call; the inverse of a
    block-diagonal matrix is the block-diagonal matrix of the blocks' inverses (elimination never leaves a block).
    """
    task = jac_mass_inv @ jac.T
    stack = np.zeros((2, 6, 6))
    stack[0] = task
    stack[1, :3, :3] = task[:3, :3]
    stack[1, 3:, 3:] = task[3:, 3:]
    try:
        inverses = inv(stack)
    except np.linalg.LinAlgError:  # exactly singular: robosuite's pinv below
        inverses = None
    # largest entry of the matrices times that of their inverses: at least each one's 1-norm condition / 36 (6 x 6)
    if inverses is not None and np.abs(stack).max() * np.abs(inverses).max() <= WELL_CONDITIONED:
        return inverses[0], inverses[1, :3, :3], inverses[1, 3:, 3:]
    return pinv(task), pinv(task[:3, :3]), pinv(task[3:, 3:])


def nullspace_torques(mass: np.ndarray, jac_mass_inv: np.ndarray, jac: np.ndarray, lambda_full: np.ndarray,
                      q0: np.ndarray, q: np.ndarray, qd: np.ndarray, kp: float = 10.0) -> np.ndarray:
    """Joint PD toward ``q0`` (critically damped), mapped into the null space of the task.

    robosuite's N^T tau with N = I - M^-1 J^T Lambda J, as tau - J^T Lambda^T (J M^-1 tau): matrix-vector products
    instead of forming N (M^-1 is symmetric)."""
    kv = np.sqrt(kp) * 2
    pose_torques = mass @ (kp * (q0 - q) - kv * qd)
    return pose_torques - jac.T @ (lambda_full.T @ (jac_mass_inv @ pose_torques))
