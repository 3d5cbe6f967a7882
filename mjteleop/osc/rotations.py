"""robosuite 1.5.2's rotation arithmetic for OSC_POSE, reproduced to its rounding.

robosuite runs ``quat2mat`` and ``orientation_error`` under numba: the quaternion is cast to
float32, the diagonal of the matrix is formed in float64 from float32 products and the
off-diagonal in float32. These functions follow that, so goals agree with robosuite's bits.
"""

from __future__ import annotations

import math

import numpy as np

_EPS = np.finfo(float).eps * 4.0
_WXYZ = np.array([3, 0, 1, 2])


def axisangle2quat(vec: np.ndarray) -> np.ndarray:
    """Rotation vector to an xyzw quaternion; identity when the angle is zero (math.isclose)."""
    angle = np.linalg.norm(vec)
    if math.isclose(angle, 0.0):
        return np.array([0.0, 0.0, 0.0, 1.0])
    axis = vec / angle
    q = np.zeros(4)
    q[3] = np.cos(angle / 2.0)
    q[:3] = axis * np.sin(angle / 2.0)
    return q


def quat2mat(quat: np.ndarray) -> np.ndarray:
    """xyzw quaternion to a 3x3 matrix with robosuite's float32 rounding (its numba-compiled quat2mat)."""
    q = np.asarray(quat).astype(np.float32)[_WXYZ]
    n = np.dot(q, q)
    if n < _EPS:
        return np.identity(3)
    # numba: float32 array times a float64 scalar, computed in float64 and stored back as float32
    q = (q.astype(np.float64) * math.sqrt(2.0 / float(n))).astype(np.float32)
    q2 = np.outer(q, q)  # float32
    f = [[float(v) for v in row] for row in q2]  # exact float64 copies of the float32 products

    def off(a: np.float32, b: np.float32, plus: bool) -> float:
        return float(np.float32(a + b) if plus else np.float32(a - b))

    return np.array(
        [
            [1.0 - f[2][2] - f[3][3], off(q2[1, 2], q2[3, 0], False), off(q2[1, 3], q2[2, 0], True)],
            [off(q2[1, 2], q2[3, 0], True), 1.0 - f[1][1] - f[3][3], off(q2[2, 3], q2[1, 0], False)],
            [off(q2[1, 3], q2[2, 0], False), off(q2[2, 3], q2[1, 0], True), 1.0 - f[1][1] - f[2][2]],
        ]
    )


def orientation_error(desired: np.ndarray, current: np.ndarray) -> np.ndarray:
    """robosuite's orientation error: half the sum of the column cross products current_i x desired_i.

    Written out in scalars (numpy's cross costs more than the rest of a substep); the products
    and sums are the ones np.cross forms, in its order.
    """
    c, d = current.tolist(), desired.tolist()
    total = [0.0, 0.0, 0.0]
    for i in range(3):
        a0, a1, a2 = c[0][i], c[1][i], c[2][i]
        b0, b1, b2 = d[0][i], d[1][i], d[2][i]
        cross = (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)
        total = [t + x for t, x in zip(total, cross)] if i else list(cross)
    return 0.5 * np.array(total)


def make_pose(position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """4x4 homogeneous pose."""
    pose = np.zeros((4, 4))
    pose[:3, :3] = rotation
    pose[:3, 3] = position
    pose[3, 3] = 1.0
    return pose


def pose_inv(pose: np.ndarray) -> np.ndarray:
    """Inverse of a 4x4 pose, as robosuite forms it (R^T and -R^T t)."""
    inv = np.zeros((4, 4))
    inv[:3, :3] = pose[:3, :3].T
    inv[:3, 3] = -inv[:3, :3].dot(pose[:3, 3])
    inv[3, 3] = 1.0
    return inv
