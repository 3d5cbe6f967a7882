"""Where mink.build_ik spends its time on a 7-dof arm: a minimal reproduction with mink and MuJoCo only.

Run: python benchmarks/mink_build_ik_cost.py [--calls N]. The bundled Panda (models/panda.xml, as
MuJoCo loads it: 9 dofs with the fingers, one equality constraint) under a table box; mink's usual
differential-IK setup: FrameTask on the grip site, PostureTask, ConfigurationLimit, VelocityLimit,
CollisionAvoidanceLimit (hand geoms vs the table). It times build_ik and each of its parts, checks
which parts return the same arrays on every call (they need not be rebuilt), times the numpy calls
they are made of, and builds the same QP with mjteleop's InPlaceQP (mink's own operations into
arrays allocated once) to show that the arithmetic is a small part of it.
"""

from __future__ import annotations

import argparse
import os
import timeit
from importlib.metadata import version
from pathlib import Path

import mink
import mujoco
import numpy as np
from mink.solve_ik import _compute_qp_objective

from mjteleop.ik.qp import InPlaceQP
from table import print_table  # benchmarks/table.py, beside this script

PANDA = Path(__file__).resolve().parents[1] / "models" / "panda.xml"
HAND = ["link7_collision", "link7_collision1", "gripper0_right_hand_collision", "gripper0_right_hand_collision1",
        "gripper0_right_finger1_collision", "gripper0_right_finger1_pad_collision",
        "gripper0_right_finger2_collision", "gripper0_right_finger2_pad_collision"]
DT = 0.05


def setup() -> tuple[mink.Configuration, list, list]:
    """The Panda over a table box, a grip-site target 3 cm away and mink's tasks and limits."""
    spec = mujoco.MjSpec.from_file(str(PANDA))
    spec.worldbody.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.4, 0.4, 0.02], pos=[0.5, 0, 0.0])
    model = spec.compile()
    configuration = mink.Configuration(model)
    q = model.qpos0.copy()
    q[:7] = [0, 0.6, 0, -2.0, 0, 2.6, 0.78]  # the hand a few cm above the table: the collision rows are live
    configuration.update(q)
    frame = mink.FrameTask("gripper0_right_grip_site", "site", position_cost=1.0, orientation_cost=0.5, lm_damping=1e-4)
    target = configuration.get_transform_frame_to_world("gripper0_right_grip_site", "site")
    frame.set_target(mink.SE3.from_translation(np.array([0.03, 0.0, -0.01])) @ target)
    posture = mink.PostureTask(model, cost=5e-3)
    posture.set_target(q)
    joints = [model.joint(j).name for j in range(7)]
    limits = [
        mink.ConfigurationLimit(model, min_distance_from_limits=0.02),
        mink.VelocityLimit(model, {name: 2.0 for name in joints}),
        mink.CollisionAvoidanceLimit(model, [(HAND, ["table"])], collision_detection_distance=0.05),
    ]
    return configuration, [frame, posture], limits


def per_call_us(fn, calls: int) -> float:
    """Best of 5 repeats of ``calls`` calls, in microseconds per call."""
    return min(timeit.repeat(fn, number=calls, repeat=5)) / calls * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=2000)
    args = parser.parse_args()
    configuration, tasks, limits = setup()
    frame, posture = tasks
    model, data, n = configuration.model, configuration.data, args.calls
    active = np.isfinite(limits[2].compute_qp_inequalities(configuration, DT).h).sum()

    rows = [("mink.build_ik", f"{per_call_us(lambda: mink.build_ik(configuration, tasks, DT, 1e-4, limits), n):.1f} us",
             f"nv {model.nv}, {active} of {len(limits[2].geom_id_pairs)} collision rows in range")]
    rows.append(("  _compute_qp_objective", f"{per_call_us(lambda: _compute_qp_objective(configuration, tasks, 1e-4), n):.1f} us",
                 "both tasks' residuals, vstack, W^T W"))
    for task in tasks:
        rows.append((f"    {type(task).__name__}.compute_qp_residual",
                     f"{per_call_us(lambda t=task: t.compute_qp_residual(configuration), n):.1f} us", ""))
    for limit in limits:
        first, second = limit.compute_qp_inequalities(configuration, DT), limit.compute_qp_inequalities(configuration, DT)
        rows.append((f"  {type(limit).__name__}.compute_qp_inequalities",
                     f"{per_call_us(lambda lim=limit: lim.compute_qp_inequalities(configuration, DT), n):.1f} us",
                     "G the same every call" if np.array_equal(first.G, second.G) and _never_changes(limit) else ""))
    jacobian = posture.compute_jacobian(configuration)
    rows.append(("  PostureTask.compute_jacobian", f"{per_call_us(lambda: posture.compute_jacobian(configuration), n):.1f} us",
                 "np.eye(nv) on every call" if np.array_equal(jacobian, np.eye(model.nv)) else ""))
    rows.append(("Configuration.update", f"{per_call_us(configuration.update, n):.1f} us",
                 f"mj_kinematics + mj_comPos{' + mj_makeConstraint' if model.neq else ''}"))
    for name, fn in (("mj_kinematics", mujoco.mj_kinematics), ("mj_comPos", mujoco.mj_comPos),
                     ("mj_makeConstraint", mujoco.mj_makeConstraint)):
        rows.append((f"  {name}", f"{per_call_us(lambda f=fn: f(model, data), n):.1f} us",
                     "equality rows no IK task reads" if name == "mj_makeConstraint" else ""))

    a, b, W, normal, J = np.ones((7, model.nv)), np.ones(7), np.ones((15, model.nv)), np.ones(3), np.ones((3, model.nv))
    for label, fn in (("np.vstack of two 7 x nv blocks", lambda: np.vstack([a, a])),
                      ("np.hstack of two 7-vectors", lambda: np.hstack([b, b])),
                      ("np.eye(nv)", lambda: np.eye(model.nv)),
                      ("7 x nv array times a Python float", lambda: 0.05 * a),
                      ("W.T @ W, W 15 x nv (all of the objective's arithmetic)", lambda: W.T @ W),
                      ("np.dot(W.T, W): the same BLAS call", lambda: np.dot(W.T, W)),
                      ("normal @ J, 3 x nv (a collision row)", lambda: normal @ J),
                      ("np.dot(normal, J)", lambda: np.dot(normal, J))):
        rows.append((f"numpy: {label}", f"{per_call_us(fn, n):.2f} us", ""))

    qp = InPlaceQP(configuration, frame, posture, limits, DT, 1e-4)
    problem = mink.build_ik(configuration, tasks, DT, 1e-4, limits)
    same = all(np.array_equal(x, y) for x, y in zip(qp.build(), (problem.P, problem.q, problem.G, problem.h)))
    rows.append(("the same QP into arrays allocated once (mjteleop InPlaceQP)", f"{per_call_us(qp.build, n):.1f} us",
                 f"equal to build_ik's: {'yes' if same else 'NO'}"))
    print_table(f"mink {version('mink')} build_ik on the Panda, per call (load average {_load()})", rows)


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _never_changes(limit: mink.Limit) -> bool:
    """VelocityLimit's rows depend on dt only; the configuration limit's G is its constant projections."""
    return isinstance(limit, (mink.VelocityLimit, mink.ConfigurationLimit))


if __name__ == "__main__":
    main()
