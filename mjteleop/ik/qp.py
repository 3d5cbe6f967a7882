"""mink's IK quadratic program built in place: the floats of ``mink.build_ik``, without its allocations.

``mink.build_ik`` allocates and stacks every block of the QP on every call (a new Jacobian,
identity, projection stack and bound vector per task and limit, zeroed collision rows) and
recomputes the parts that never change: the posture task's Jacobian, the velocity limit, the
configuration limit's projections. On a 7-dof arm those numpy calls, not the arithmetic, are
its cost (about a microsecond each). This builds the same objective and inequalities into
arrays allocated once, with the operations mink uses in the order it uses them (np.dot where mink
writes @: the same BLAS call without the gufunc machinery, a third of the time), so (H, c, G, h)
compare equal to what ``build_ik`` returns, float for float (``tests/test_core_ik.py`` checks
it on recorded steps). Where a negation is folded into a product (-(a b) computed as (-a) b,
exact in IEEE arithmetic) only the sign of an exact zero can differ, which no later operation
of the solve sees. Geom pairs that a bounding sphere proves out of range skip ``mj_geomDistance``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mjteleop.errors import MjteleopError
from mjteleop.ik.mink_import import mink
from mjteleop.sim.indexing import view

mink_constants = mink.constants
mink_frame_task = mink.tasks.frame_task

_native = mink_frame_task._native  # mink's C Lie-group operations (None with MINK_DISABLE_NATIVE=1)
_SKIP_MARGIN = 1e-3  # m: a pair is skipped only when its bound is this much beyond the detection distance


class QPBuildError(MjteleopError):
    """The in-place QP cannot be built with this mink (its native Lie-group operations are off)."""


class InPlaceQP:
    """The QP of a FrameTask + PostureTask under mink limits, as ``mink.build_ik`` assembles it.

    The objective is mink's: the tasks' weighted residuals stacked into W (frame task rows, then
    posture rows) and e, H = W^T W + (damping + LM terms) I, c = -(e W). This keeps f = -e,
    so c = f W with one call less. Each limit writes its rows into a fixed block of G and h.
    """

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
        self.posture_task = posture_task
        self.damping = damping
        self.H = np.empty((nv, nv))
        self.c = np.empty(nv)
        self._diagonal = np.lib.stride_tricks.as_strided(self.H, shape=(nv,), strides=((nv + 1) * self.H.itemsize,))
        self._W = np.empty((6 + nv, nv))
        self._f = np.empty(6 + nv)  # minus mink's stacked weighted errors
        self._W[6:] = posture_task.cost[:, None] * posture_task.compute_jacobian(configuration)  # constant
        self._model, self._qpos = model, data.qpos
        self.frame_rows = _FrameRows(configuration, frame_task, self._W[:6], self._f[:6])
        self._posture_error = self._f[6:]
        self._posture_free = posture_task._v_ids  # free-joint dofs the posture ignores
        kinds = set(model.jnt_type.tolist())
        self._hinges_only = kinds <= {int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)}
        rows = [_rows(limit, configuration, dt) for limit in limits]
        sizes = [r.size for r in rows]
        self.G = np.zeros((sum(sizes), nv))
        self.h = np.empty(sum(sizes))
        self.lower = np.full(sum(sizes), -1e30)  # mink's rows are one-sided; daqp wants a lower bound too
        start = 0
        for block, size in zip(rows, sizes):
            block.bind(self.G[start : start + size], self.h[start : start + size])
            start += size
        self.rows = [r for r in rows if not r.constant]  # the blocks that change with the configuration

    def build(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(H, c, G, h) of ``mink.build_ik`` at the configuration's current state (arrays reused)."""
        mu = self.frame_rows.update() + self.posture_rows()
        self.objective(mu)
        for block in self.rows:
            block.update()
        return self.H, self.c, self.G, self.h

    def posture_rows(self) -> float:
        """The posture task's weighted error (its Jacobian rows are constant); returns its LM term."""
        posture = self.posture_task
        error = self._posture_error
        if self._hinges_only:  # mj_differentiatePos is then (q - q*) / 1.0: the same floats
            np.subtract(self._qpos, posture.target_q, out=error)
        else:
            mujoco.mj_differentiatePos(self._model, error, 1.0, posture.target_q, self._qpos)  # q - q*
        if self._posture_free is not None:
            error[self._posture_free] = 0.0
        if posture.gain != 1.0:
            np.multiply(posture.gain, error, out=error)
        np.multiply(posture.cost, error, out=error)  # mink: cost * (-gain * error); negated
        return posture.lm_damping * float(np.dot(error, error)) if posture.lm_damping else 0.0

    def objective(self, mu: float) -> None:
        """H = W^T W + (damping + mu) I and c = -(e W), mink's sums of the task residuals."""
        W = self._W
        np.dot(W.T, W, out=self.H)
        np.dot(self._f, W, out=self.c)
        # a Python float, not a 1-element array: broadcasting (1,) onto the strided diagonal takes numpy's slow
        # general iterator (3 us in the loop), a scalar its fast loop; the same additions
        np.add(self._diagonal, self.damping + mu, out=self._diagonal)


class _FrameRows:
    """The frame task's rows, as FrameTask.compute_qp_residual makes them (error negated)."""

    def __init__(self, configuration: mink.Configuration, task: mink.FrameTask, W: np.ndarray, f: np.ndarray) -> None:
        if _native is None:
            raise QPBuildError("mjteleop's IK needs mink's native Lie-group operations (MINK_DISABLE_NATIVE is set)")
        model, data = configuration.model, configuration.data
        kind = task.frame_type
        self.model, self.data, self.task = model, data, task
        self.frame_id = configuration._resolve_frame_id(task.frame_name, kind)
        self.jac_func = mink_constants.FRAME_TO_JAC_FUNC[kind]
        self.xpos = getattr(data, mink_constants.FRAME_TO_POS_ATTR[kind])[self.frame_id]
        self.xmat = getattr(data, mink_constants.FRAME_TO_XMAT_ATTR[kind])[self.frame_id]
        self.jac = np.empty((6, model.nv))
        self.jacp, self.jacr = self.jac[:3], self.jac[3:]
        self.body_jac = np.empty((6, model.nv))
        self.jlog_jac = np.empty((6, model.nv))
        # -cost[:, None] broadcast to the rows' shape (a same-shape product is numpy's fast loop); the
        # IK's costs are fixed at construction
        self.minus_cost = np.repeat(-task.cost[:, None], model.nv, axis=1)
        self.W, self.f = W, f

    def update(self) -> float:
        """Write the rows; returns the task's Levenberg-Marquardt term."""
        task = self.task
        frame = _native.xmat_xpos_to_wxyz_xyz(self.xmat, self.xpos)
        self.jac_func(self.model, self.data, self.jacp, self.jacr, self.frame_id)
        np.dot(_native.se3_rotation_adjoint_from_xmat(self.xmat), self.jac, out=self.body_jac)
        target = task.transform_target_to_world.wxyz_xyz
        error = _native.se3_rminus(target, frame)
        if task.gain != 1.0:
            np.multiply(task.gain, error, out=error)
        np.multiply(task.cost, error, out=self.f)  # mink: cost * (-gain * error); negated
        np.dot(_native.se3_jlog(_native.se3_inverse_multiply(target, frame)), self.body_jac, out=self.jlog_jac)
        np.multiply(self.minus_cost, self.jlog_jac, out=self.W)  # mink: cost[:, None] * (-jlog @ J)
        return task.lm_damping * float(np.dot(self.f, self.f))


def _rows(limit: mink.Limit, configuration: mink.Configuration, dt: float) -> _Rows:
    """The in-place rows of one of mink's limits."""
    if isinstance(limit, mink.VelocityLimit):
        return _ConstantRows(limit, configuration, dt)
    if isinstance(limit, mink.ConfigurationLimit) and _ConfigurationRows.supports(limit, configuration.model):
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
        constraint = limit.compute_qp_inequalities(configuration, dt)
        super().__init__(0 if constraint.inactive else constraint.h.size)

    def update(self) -> None:
        G, h = self.limit.compute_qp_inequalities(self.configuration, self.dt)
        if self.size:
            self.G[:] = G
            self.h[:] = h


class _ConstantRows(_MinkRows):
    """A limit that does not depend on the configuration (the velocity limit): written once."""

    constant = True

    def bind(self, G: np.ndarray, h: np.ndarray) -> None:
        super().bind(G, h)
        super().update()


class _ConfigurationRows(_Rows):
    """ConfigurationLimit's rows [P; -P] dq <= gain [q_max - q; q - q_min] (for hinge and slide
    joints mj_differentiatePos is that difference), P constant.

    The differences are one subtraction of two overlapping views of [q_max | q | q_min].
    """

    def __init__(self, limit: mink.ConfigurationLimit, configuration: mink.Configuration) -> None:
        model = configuration.model
        self.limit, self.qpos = limit, configuration.data.qpos
        dofs = limit.indices
        n = dofs.size
        self.qpos_adr = model.jnt_qposadr[model.dof_jntid[dofs]] if n else np.zeros(0, dtype=int)
        self.bounds = np.empty(3 * n)  # q_max | q | q_min at the limited dofs
        self.bounds[:n] = limit.upper[self.qpos_adr]
        self.bounds[2 * n :] = limit.lower[self.qpos_adr]
        self.q = self.bounds[n : 2 * n]
        self.minuend = self.bounds[: 2 * n].reshape(2, n)  # [q_max; q]
        self.subtrahend = self.bounds[n:].reshape(2, n)  # [q; q_min]
        self.arm_qpos = view(self.qpos, self.qpos_adr)
        self.gain = np.full(2 * n, limit.gain)  # an array: numpy converts a Python scalar on every call
        super().__init__(2 * n)

    @staticmethod
    def supports(limit: mink.ConfigurationLimit, model: mujoco.MjModel) -> bool:
        """Hinge and slide joints only (no ball joint rows)."""
        hinge_or_slide = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        kinds = model.jnt_type[model.dof_jntid[limit.indices]].tolist() if limit.indices.size else []
        return limit._ball_qposadr.size == 0 and all(k in hinge_or_slide for k in kinds)

    def bind(self, G: np.ndarray, h: np.ndarray) -> None:
        super().bind(G, h)
        n = self.size // 2
        if n:
            G[:n] = self.limit.projection_matrix
            G[n:] = -self.limit.projection_matrix
        self.differences = h.reshape(2, n)

    def update(self) -> None:
        if not self.size:
            return
        if self.arm_qpos is None:
            self.qpos.take(self.qpos_adr, out=self.q)
        else:
            np.copyto(self.q, self.arm_qpos)
        np.subtract(self.minuend, self.subtrahend, out=self.differences)
        np.multiply(self.gain, self.h, out=self.h)


class _CollisionRows(_Rows):
    """CollisionAvoidanceLimit's rows: one per geom pair, zero with h = inf beyond detection range.

    A pair within range gets mink's row, sign * normal . (J(to point) - J(from point)), with the
    sign folded into the normal (from - to instead of to - from) and a static first geom's zero
    Jacobian not computed. Pairs are grouped by the rigid body (weld) their moving geom rides
    on; a pair whose moving geom is provably farther than the detection distance from its
    partner geom skips ``mj_geomDistance``, as mink would leave its row empty too.
    """

    def __init__(self, limit: mink.CollisionAvoidanceLimit, configuration: mink.Configuration, dt: float) -> None:
        model = configuration.model
        self.limit, self.model, self.data, self.dt = limit, model, configuration.data, dt
        pairs = [(int(a), int(b)) for a, b in limit.geom_id_pairs]
        self.groups = _pair_groups(model, self.data, pairs, limit.collision_detection_distance + _SKIP_MARGIN)
        bodies = model.geom_bodyid
        static = model.body_weldid[bodies] == 0
        self.pairs = [(a, b, int(bodies[a]), int(bodies[b]), bool(static[a])) for a, b in pairs]
        self.written: list[int] = []
        self.fromto = np.empty(6)
        self.from_point, self.to_point = self.fromto[:3], self.fromto[3:]
        self.normal = np.empty(3)
        self.jac1 = np.empty((3, model.nv))
        self.jac2 = np.empty((3, model.nv))
        super().__init__(len(pairs))

    def bind(self, G: np.ndarray, h: np.ndarray) -> None:
        super().bind(G, h)
        h[:] = np.inf
        for group in self.groups:  # everything a pair's row needs, looked up once
            group.members = [(reach, index, row, *self.pairs[row], G[row])
                             for reach, index, row in zip(group.reaches, group.indices, group.rows)]
        self.G_rows = list(G)

    def update(self) -> None:
        limit, model, data, h, dt = self.limit, self.model, self.data, self.h, self.dt
        distmax = limit.collision_detection_distance
        min_dist = limit.minimum_distance_from_collisions
        gain, relaxation = limit.gain, limit.bound_relaxation
        fromto, normal, jac1, jac2 = self.fromto, self.normal, self.jac1, self.jac2
        from_point, to_point = self.from_point, self.to_point
        geom_distance, jac, subtract, normalize, dot = (
            mujoco.mj_geomDistance, mujoco.mj_jac, np.subtract, mujoco.mju_normalize3, np.dot)
        written = []
        for group in self.groups:
            if group.gap() > group.limit:
                continue
            beyond, heights = group.heights()
            for reach, index, row, geom1, geom2, body1, body2, static1, G_row in group.members:
                if heights[index] - beyond > reach:  # this pair's moving geom is out of range (separated along one direction)
                    continue
                dist = geom_distance(model, data, geom1, geom2, distmax, fromto)
                if abs(dist - distmax) < 1e-12:
                    continue
                jac(model, data, jac2, None, to_point, body2)
                if not static1:
                    jac(model, data, jac1, None, from_point, body1)
                    subtract(jac2, jac1, out=jac2)
                # mink: -1 * (normalize(to - from) @ J) for dist >= 0, else +1 * ...
                if dist >= 0:
                    subtract(from_point, to_point, out=normal)
                else:
                    subtract(to_point, from_point, out=normal)
                if normalize(normal) < mujoco.mjMINVAL:  # points coincide: mink's (1, 0, 0), signed after
                    np.multiply(-1.0 if dist >= 0 else 1.0, normal @ jac2, out=G_row)
                else:
                    dot(normal, jac2, out=G_row)
                # mink: gain * (dist - min_dist) / dt + relaxation
                h[row] = (gain * (dist - min_dist) / dt) + relaxation if dist > min_dist else relaxation
                written.append(row)
        for row in self.written:
            if row not in written:
                self.G_rows[row][:] = 0.0
                h[row] = np.inf
        self.written = written


class _PairGroup:
    """Collision pairs between the geoms of one weld and one other geom, behind two distance tests.

    The first measures how far one of the weld's geoms (the anchor, the one nearest the middle of
    them all, whose world position MuJoCo's kinematics already gives) is from the other geom, as
    a "gap" in units that need no square root. Each pair's moving geom is rigid with the anchor,
    so the anchor's distance minus the geom's offset from it and its bounding radius bounds the
    geom's distance from below: the whole group is out of range when the gap exceeds the largest
    of those limits. Otherwise the second test takes a direction that separates the anchor from
    the other geom (the box face it is beyond, the plane's normal, or the line between the centres)
    and projects every moving geom's centre on it in one call: a geom whose bounding sphere lies
    more than the detection distance beyond the other geom along it is out of range.
    """

    def __init__(self, rows: list[int], model: mujoco.MjModel, data: mujoco.MjData, anchor: int, moving: list[int],
                 offsets: list[float], reach: float, other: int) -> None:
        self.rows = rows
        self.members: list[tuple] = []  # (reach, index, row, geom1, geom2, body1, body2, geom1 static, G row), set by bind
        self.anchor_xpos = data.geom_xpos[anchor]
        self.other_xmat, self.other_xpos = data.geom_xmat[other], data.geom_xpos[other]
        kind = int(model.geom_type[other])
        self.box = model.geom_size[other].tolist() if kind == int(mujoco.mjtGeom.mjGEOM_BOX) else None
        self.plane = kind == int(mujoco.mjtGeom.mjGEOM_PLANE)
        self.other_radius = other_radius = float(model.geom_rbound[other])
        radii = model.geom_rbound[moving].tolist()
        # a moving geom without a bounding sphere (a plane), or a sphere test against an unbounded geom (a height
        # field): never skipped
        self.unbounded = not all(r > 0.0 for r in radii) or (self.box is None and not self.plane and other_radius <= 0.0)
        reaches = [offset + radius + reach for offset, radius in zip(offsets, radii)]  # from the anchor
        if self.plane:  # the gap is the anchor's height above the plane
            limits = reaches
        elif self.box is None:  # the squared distance between the centres
            limits = [(r + other_radius) ** 2 for r in reaches]
        else:  # the squared distance from the anchor to the box
            limits = [r * r for r in reaches]
        self.limit = np.inf if self.unbounded else max(limits)
        self.reaches = [radius + reach for radius in radii]  # how far beyond the other geom a centre may be, in range
        # a static geom's pose never changes: read it once (data holds the kinematics of _pair_groups)
        static = model.body_weldid[model.geom_bodyid[other]] == 0
        self.other_pose = (data.geom_xpos[other].tolist(), data.geom_xmat[other].tolist()) if static else None
        first, last = min(moving), max(moving)
        self._centres = data.geom_xpos[first : last + 1]  # a view of every geom between them: one product for all
        self.indices = [geom - first for geom in moving]  # of each pair's moving geom in it
        self._direction = np.empty(3)
        self._heights = np.empty(last + 1 - first)
        self._unknown = [-np.inf] * (last + 1 - first)  # no separating direction: every pair is measured
        self._local: tuple = ()  # the anchor relative to the other geom, from the last gap()

    def gap(self) -> float:
        """The anchor's distance measure from the other geom (-inf when nothing can be skipped)."""
        if self.unbounded:
            return -np.inf
        a = self.anchor_xpos.tolist()
        o, m = self.other_pose if self.other_pose is not None else (self.other_xpos.tolist(), self.other_xmat.tolist())
        x, y, z = a[0] - o[0], a[1] - o[1], a[2] - o[2]  # the anchor relative to the other geom
        if self.box is None and not self.plane:
            gap = x * x + y * y + z * z
            self._local = (x, y, z, gap, o, m)
            return gap
        u = m[0] * x + m[3] * y + m[6] * z  # into the other geom's frame
        v = m[1] * x + m[4] * y + m[7] * z
        w = m[2] * x + m[5] * y + m[8] * z
        self._local = (u, v, w, 0.0, o, m)
        if self.plane:  # height above the plane (its z axis)
            return w
        gap = 0.0  # squared distance from the anchor to the box
        for offset, half in ((u, self.box[0]), (v, self.box[1]), (w, self.box[2])):
            excess = abs(offset) - half
            if excess > 0.0:
                gap += excess * excess
        return gap

    def heights(self) -> tuple[float, list[float]]:
        """(b, [d . c]) for a unit direction d along which the other geom lies below b and each moving geom's
        centre c (from the last :meth:`gap`): a geom is at least d . c - b - its radius from the other geom."""
        if self.unbounded:
            return 0.0, self._unknown
        p, q, r, gap, o, m = self._local
        if self.plane:  # the plane's normal
            d = (m[2], m[5], m[8])
            below = 0.0
        elif self.box is None:  # from the other geom's centre toward the anchor, beyond its bounding sphere
            if gap <= 0.0:
                return 0.0, self._unknown
            norm = gap ** 0.5
            d = (p / norm, q / norm, r / norm)
            below = self.other_radius
        else:  # the box's face the anchor is farthest beyond
            axis, local, excess = 0, p, abs(p) - self.box[0]
            if abs(q) - self.box[1] > excess:
                axis, local, excess = 1, q, abs(q) - self.box[1]
            if abs(r) - self.box[2] > excess:
                axis, local, excess = 2, r, abs(r) - self.box[2]
            if excess <= 0.0:  # the anchor is inside the box
                return 0.0, self._unknown
            sign = 1.0 if local > 0.0 else -1.0
            d = (sign * m[axis], sign * m[3 + axis], sign * m[6 + axis])
            below = self.box[axis]
        direction = self._direction
        direction[0], direction[1], direction[2] = d
        np.dot(self._centres, direction, out=self._heights)
        return below + d[0] * o[0] + d[1] * o[1] + d[2] * o[2], self._heights.tolist()


def _pair_groups(model: mujoco.MjModel, data: mujoco.MjData, pairs: list[tuple[int, int]], reach: float) -> list[_PairGroup]:
    """Group the pairs by (weld of the moving geom, other geom); a pair is out of range when its moving geom's
    bounding sphere, grown by ``reach``, is clear of the other geom."""
    mujoco.mj_kinematics(model, data)
    weld = model.body_weldid[model.geom_bodyid]
    by_key: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for row, (a, b) in enumerate(pairs):
        moving, other = (a, b) if weld[a] != 0 else (b, a)
        by_key.setdefault((int(weld[moving]), other), []).append((row, moving))
    groups = []
    for (_, other), members in by_key.items():
        rows = [row for row, _ in members]
        moving = [geom for _, geom in members]
        centres = data.geom_xpos[moving]  # rigid with each other: any configuration gives their offsets
        anchor = moving[int(np.argmin(np.linalg.norm(centres - centres.mean(axis=0), axis=1)))]
        offsets = np.linalg.norm(centres - data.geom_xpos[anchor], axis=1).tolist()
        groups.append(_PairGroup(rows, model, data, anchor, moving, offsets, reach, int(other)))
    return groups
