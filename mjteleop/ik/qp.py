"""mink's IK quadratic program built in place: the floats of ``mink.build_ik``, without its allocations.

``mink.build_ik`` allocates and stacks every block of the QP on every call (a new Jacobian,
identity, projection stack and bound vector per task and limit) and recomputes the parts that
never change: the posture task's Jacobian, the velocity limit, the configuration limit's
projections. On a 7-dof arm those numpy calls, not the arithmetic, are its cost. This builds
the same objective and inequalities into arrays allocated once, with mink's own operations in
mink's own order, so (H, c, G, h) are bitwise the ones ``build_ik`` returns (``tests/test_core_ik.py``
checks it); the geom distances skip pairs that a bounding sphere proves out of range.
"""

from __future__ import annotations

import math

import mink
import mujoco
import numpy as np
from mink import constants as mink_constants
from mink.limits import collision_avoidance_limit as mink_collision
from mink.tasks import frame_task as mink_frame_task

_native = mink_frame_task._native  # mink's C Lie-group operations (None with MINK_DISABLE_NATIVE=1)
_SKIP_MARGIN = 1e-3  # m: a pair is skipped only when its bound is this much beyond the detection distance


class InPlaceQP:
    """The QP of a FrameTask + PostureTask under configuration, velocity and collision limits."""

    def __init__(
        self,
        configuration: mink.Configuration,
        frame_task: mink.FrameTask,
        posture_task: mink.PostureTask,
        limits: list[mink.Limit],
        dt: float,
        damping: float,
    ) -> None:
        model, data = configuration.model, configuration.data
        nv = model.nv
        self.configuration = configuration
        self.frame_task = frame_task
        self.posture_task = posture_task
        self.damping = damping
        self.H = np.empty((nv, nv))
        self.c = np.empty(nv)
        self._diagonal = np.lib.stride_tricks.as_strided(self.H, shape=(nv,), strides=((nv + 1) * self.H.itemsize,))
        # Weighted residuals stacked as mink stacks them: the frame task's 6 rows, then the posture's nv.
        self._W = np.empty((6 + nv, nv))
        self._E = np.empty(6 + nv)
        self._W[6:] = posture_task.cost[:, None] * posture_task.compute_jacobian(configuration)  # constant
        self._frame = _FrameRows(configuration, frame_task, self._W[:6], self._E[:6])
        self._posture_error = self._E[6:]
        self._posture_free = posture_task._v_ids  # free-joint dofs the posture ignores
        self._posture_gain = -posture_task.gain
        rows = [_rows(limit, configuration, dt) for limit in limits]
        sizes = [r.size for r in rows]
        self.G = np.zeros((sum(sizes), nv))
        self.h = np.empty(sum(sizes))
        self.lower = np.full(sum(sizes), -1e30)  # mink's rows are one-sided; daqp wants a lower bound too
        start = 0
        for block, size in zip(rows, sizes):
            block.bind(self.G[start : start + size], self.h[start : start + size])
            start += size
        self._rows = [r for r in rows if not r.constant]

    def build(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(H, c, G, h) of ``mink.build_ik`` at the configuration's current state (arrays reused)."""
        mu = self._frame.update()
        posture = self.posture_task
        model, data = self.configuration.model, self.configuration.data
        error = self._posture_error
        mujoco.mj_differentiatePos(model, error, 1.0, posture.target_q, data.qpos)
        if self._posture_free is not None:
            error[self._posture_free] = 0.0
        np.multiply(self._posture_gain, error, out=error)
        np.multiply(posture.cost, error, out=error)
        if posture.lm_damping:
            mu += posture.lm_damping * float(error @ error)
        W = self._W
        np.matmul(W.T, W, out=self.H)
        np.matmul(self._E, W, out=self.c)
        np.negative(self.c, out=self.c)
        self._diagonal += self.damping + mu
        for block in self._rows:
            block.update()
        return self.H, self.c, self.G, self.h


class _FrameRows:
    """The frame task's weighted Jacobian and error rows, as FrameTask.compute_qp_residual makes them."""

    def __init__(self, configuration: mink.Configuration, task: mink.FrameTask, W: np.ndarray, E: np.ndarray) -> None:
        if _native is None:
            raise RuntimeError("mjteleop's IK needs mink's native Lie-group operations (MINK_DISABLE_NATIVE is set)")
        model, data = configuration.model, configuration.data
        kind = task.frame_type
        self.model, self.data, self.task = model, data, task
        self.frame_id = configuration._resolve_frame_id(task.frame_name, kind)
        self.jac_func = mink_constants.FRAME_TO_JAC_FUNC[kind]
        self.xpos = getattr(data, mink_constants.FRAME_TO_POS_ATTR[kind])[self.frame_id]
        self.xmat = getattr(data, mink_constants.FRAME_TO_XMAT_ATTR[kind])[self.frame_id]
        self.jac = np.empty((6, model.nv))
        self.body_jac = np.empty((6, model.nv))
        self.task_jac = np.empty((6, model.nv))
        self.jlog = np.empty((6, 6))
        self.cost_column = task.cost[:, None]
        self.W, self.E = W, E

    def update(self) -> float:
        """Write the rows; returns the task's Levenberg-Marquardt term."""
        task = self.task
        frame = _native.xmat_xpos_to_wxyz_xyz(self.xmat, self.xpos)
        self.jac_func(self.model, self.data, self.jac[:3], self.jac[3:], self.frame_id)
        np.matmul(_native.se3_rotation_adjoint_from_xmat(self.xmat), self.jac, out=self.body_jac)
        target = task.transform_target_to_world.wxyz_xyz
        error = _native.se3_rminus(target, frame)
        np.negative(_native.se3_jlog(_native.se3_inverse_multiply(target, frame)), out=self.jlog)
        np.matmul(self.jlog, self.body_jac, out=self.task_jac)
        E = self.E
        np.multiply(-task.gain, error, out=E)
        np.multiply(task.cost, E, out=E)
        np.multiply(self.cost_column, self.task_jac, out=self.W)
        return task.lm_damping * float(E @ E)


def _rows(limit: mink.Limit, configuration: mink.Configuration, dt: float) -> _Rows:
    """The in-place rows of one of mink's limits."""
    if isinstance(limit, mink.VelocityLimit):
        return _ConstantRows(limit, configuration, dt)
    if isinstance(limit, mink.ConfigurationLimit) and limit._ball_qposadr.size == 0:
        return _ConfigurationRows(limit, configuration)
    if isinstance(limit, mink.CollisionAvoidanceLimit):
        return _CollisionRows(limit, configuration, dt)
    return _MinkRows(limit, configuration, dt)


class _Rows:
    """A block of inequality rows G dq <= h, written into views of the QP's arrays."""

    constant = False

    def __init__(self, size: int) -> None:
        self.size = size
        self.G = self.h = np.empty(0)

    def bind(self, G: np.ndarray, h: np.ndarray) -> None:
        self.G, self.h = G, h

    def update(self) -> None:
        raise NotImplementedError


class _MinkRows(_Rows):
    """Any other limit: its own compute_qp_inequalities, copied in (it must keep its row count)."""

    def __init__(self, limit: mink.Limit, configuration: mink.Configuration, dt: float) -> None:
        self.limit, self.configuration, self.dt = limit, configuration, dt
        super().__init__(limit.compute_qp_inequalities(configuration, dt).h.size)

    def update(self) -> None:
        G, h = self.limit.compute_qp_inequalities(self.configuration, self.dt)
        self.G[:] = G
        self.h[:] = h


class _ConstantRows(_MinkRows):
    """A limit that does not depend on the configuration (the velocity limit): written once."""

    constant = True

    def bind(self, G: np.ndarray, h: np.ndarray) -> None:
        super().bind(G, h)
        super().update()


class _ConfigurationRows(_Rows):
    """ConfigurationLimit's rows [P; -P] dq <= [gain (q_max - q); gain (q - q_min)], P constant."""

    def __init__(self, limit: mink.ConfigurationLimit, configuration: mink.Configuration) -> None:
        self.limit, self.model, self.data = limit, configuration.model, configuration.data
        indices = limit.indices
        n = indices.size
        contiguous = n > 0 and np.array_equal(indices, np.arange(indices[0], indices[0] + n))
        self.select = slice(int(indices[0]), int(indices[0]) + n) if contiguous else indices
        self.to_upper = np.empty(self.model.nv)
        self.from_lower = np.empty(self.model.nv)
        super().__init__(2 * n)

    def bind(self, G: np.ndarray, h: np.ndarray) -> None:
        super().bind(G, h)
        n = self.size // 2
        if n:
            G[:n] = self.limit.projection_matrix
            G[n:] = -self.limit.projection_matrix
        self.upper_h, self.lower_h = h[:n], h[n:]

    def update(self) -> None:
        if not self.size:
            return
        limit, model, qpos = self.limit, self.model, self.data.qpos
        mujoco.mj_differentiatePos(model, self.to_upper, 1.0, qpos, limit.upper)
        mujoco.mj_differentiatePos(model, self.from_lower, 1.0, limit.lower, qpos)
        np.multiply(limit.gain, self.to_upper[self.select], out=self.upper_h)
        np.multiply(limit.gain, self.from_lower[self.select], out=self.lower_h)


class _CollisionRows(_Rows):
    """CollisionAvoidanceLimit's rows: one per geom pair, zero with h = inf beyond detection range.

    Pairs are grouped by the rigid body (weld) their geoms ride on; a group whose bounding
    sphere is provably farther than the detection distance from its partner geom skips
    ``mj_geomDistance``, since mink would leave those rows empty too.
    """

    def __init__(self, limit: mink.CollisionAvoidanceLimit, configuration: mink.Configuration, dt: float) -> None:
        self.limit, self.model, self.data, self.dt = limit, configuration.model, configuration.data, dt
        self.pairs = [(int(a), int(b)) for a, b in limit.geom_id_pairs]
        self.written: list[int] = []
        self.groups = _pair_groups(self.model, self.data, self.pairs, limit.collision_detection_distance + _SKIP_MARGIN)
        super().__init__(len(self.pairs))

    def bind(self, G: np.ndarray, h: np.ndarray) -> None:
        super().bind(G, h)
        h[:] = np.inf

    def update(self) -> None:
        limit, model, data, G, h = self.limit, self.model, self.data, self.G, self.h
        for row in self.written:
            G[row] = 0.0
            h[row] = np.inf
        self.written.clear()
        distmax = limit.collision_detection_distance
        min_dist = limit.minimum_distance_from_collisions
        gain, relaxation = limit.gain, limit.bound_relaxation
        fromto, normal, jac1, jac2 = limit._fromto, limit._normal, limit._jac1, limit._jac2
        for group in self.groups:
            if group.out_of_range():
                continue
            for row in group.rows:
                geom1, geom2 = self.pairs[row]
                dist = mujoco.mj_geomDistance(model, data, geom1, geom2, distmax, fromto)
                if abs(dist - distmax) < 1e-12:
                    continue
                jacobian_row = mink_collision.compute_contact_normal_jacobian(
                    model, data, geom1, geom2, fromto, normal, jac1, jac2
                )
                if dist > min_dist:
                    h[row] = (gain * (dist - min_dist) / self.dt) + relaxation
                else:
                    h[row] = relaxation
                sign = -1.0 if dist >= 0 else 1.0
                G[row] = sign * jacobian_row
                self.written.append(row)


class _PairGroup:
    """Collision pairs between the geoms of one weld and one other geom, behind one sphere test."""

    def __init__(self, rows: list[int], model: mujoco.MjModel, data: mujoco.MjData, weld: int, center: np.ndarray,
                 radius: float, other: int) -> None:
        self.rows, self.center, self.radius = rows, center, radius
        self.weld_xmat, self.weld_xpos = data.xmat[weld], data.xpos[weld]
        self.other_xmat, self.other_xpos = data.geom_xmat[other], data.geom_xpos[other]
        kind = model.geom_type[other]
        self.box = model.geom_size[other].tolist() if kind == mujoco.mjtGeom.mjGEOM_BOX else None
        self.plane = kind == mujoco.mjtGeom.mjGEOM_PLANE
        self.other_radius = float(model.geom_rbound[other])
        self._world = np.empty(3)
        self._local = np.empty(3)

    def out_of_range(self) -> bool:
        """True when every geom of the group is farther than ``radius`` minus its own extent from the other geom."""
        world, local = self._world, self._local
        mujoco.mju_mulMatVec3(world, self.weld_xmat, self.center)
        world += self.weld_xpos
        world -= self.other_xpos
        if self.box is not None:  # distance from the sphere's centre to the box
            mujoco.mju_mulMatTVec3(local, self.other_xmat, world)
            gap = 0.0
            for offset, half in zip(local.tolist(), self.box):
                excess = abs(offset) - half
                if excess > 0.0:
                    gap += excess * excess
            return gap > self.radius * self.radius
        if self.plane:  # height above the plane (its z axis)
            mujoco.mju_mulMatTVec3(local, self.other_xmat, world)
            return float(local[2]) > self.radius
        if self.other_radius <= 0.0:  # unbounded (a height field): never skipped
            return False
        return math.sqrt(float(world @ world)) > self.radius + self.other_radius


def _pair_groups(model: mujoco.MjModel, data: mujoco.MjData, pairs: list[tuple[int, int]], reach: float) -> list[_PairGroup]:
    """Group the pairs by (weld of the moving geom, other geom); each group's sphere holds its moving geoms
    grown by ``reach``, in the weld's frame."""
    mujoco.mj_kinematics(model, data)
    weld = model.body_weldid[model.geom_bodyid]
    by_key: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for row, (a, b) in enumerate(pairs):
        moving, other = (a, b) if weld[a] != 0 else (b, a)
        by_key.setdefault((int(weld[moving]), other), []).append((row, moving))
    groups = []
    for (body, other), members in by_key.items():
        rows = [row for row, _ in members]
        moving = [geom for _, geom in members]
        rotation, origin = data.xmat[body].reshape(3, 3), data.xpos[body]
        local = (data.geom_xpos[moving] - origin) @ rotation  # geom centres in the weld's frame
        center = local.mean(axis=0)
        bounds = model.geom_rbound[moving]
        radius = float(np.max(np.linalg.norm(local - center, axis=1) + bounds)) if np.all(bounds > 0.0) else np.inf
        groups.append(_PairGroup(rows, model, data, int(body), center, radius + reach, int(other)))
    return groups
