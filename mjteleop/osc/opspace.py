"""The operational-space matrices and null-space torques of robosuite 1.5.2's OSC (control_utils.py)."""

from __future__ import annotations

import numpy as np


def pinv(a: np.ndarray) -> np.ndarray:
    """np.linalg.pinv of a real matrix (rcond 1e-15), the same operations without its generic checks: bit-equal, twice as fast."""
    u, s, vt = np.linalg.svd(a, full_matrices=False)
    large = s > 1e-15 * s.max()
    s = np.divide(1, s, where=large, out=s)
    s[~large] = 0
    return np.matmul(vt.T, np.multiply(s[:, np.newaxis], u.T))


def opspace_matrices(mass: np.ndarray, jac: np.ndarray, jac_pos: np.ndarray, jac_ori: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Full, positional and rotational task-space inertias (pinv of J M^-1 J^T each) and the null-space projector."""
    mass_inv = np.linalg.inv(mass)
    lambda_full = pinv(np.dot(np.dot(jac, mass_inv), jac.transpose()))
    lambda_pos = pinv(np.dot(np.dot(jac_pos, mass_inv), jac_pos.transpose()))
    lambda_ori = pinv(np.dot(np.dot(jac_ori, mass_inv), jac_ori.transpose()))
    jbar = np.dot(mass_inv, jac.transpose()).dot(lambda_full)
    nullspace = np.eye(jac.shape[-1], jac.shape[-1]) - np.dot(jbar, jac)
    return lambda_full, lambda_pos, lambda_ori, nullspace


def nullspace_torques(mass: np.ndarray, nullspace: np.ndarray, q0: np.ndarray, q: np.ndarray, qd: np.ndarray,
                      kp: float = 10.0) -> np.ndarray:
    """Joint PD toward ``q0`` (critically damped), mapped into the null space of the task."""
    kv = np.sqrt(kp) * 2
    pose_torques = np.dot(mass, (kp * (q0 - q) - kv * qd))
    return np.dot(nullspace.transpose(), pose_torques)
