"""IK solve time in the scripted Lift loop: mink.build_ik on the whole scene (before) vs the reduced model and in-place QP (after).

Run: python benchmarks/bench_ik.py [--steps N] [--repeats N] [--profile] [--py-spy]. Times
``DifferentialIK.solve`` calls during the scripted Lift loop as ``bench_core.py`` does (episodes
back to back, scripted expert, physics in between), for both IKs in one process, interleaved, and
checks that both give the same joint targets at every step. Then per-part tables: the in-place
solve's parts timed inside the loop (with the same solve run again at once, caches warm, beside
it: what the physics steps in between cost it), and each part of either solve timed on its own over
the inputs the loop recorded (the configuration and target of each step). ``--profile`` adds
cProfile's top functions of each loop, ``--py-spy`` py-spy's (``pip install ".[bench]"``), sampled
in a child process. ``--ab OLD_TREE`` instead times the solve in the loop with another checkout's
mjteleop and this one's, in fresh interpreters in turn (``--repeats`` rounds), and checks that both
give the same joint targets.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import math
import pstats
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import daqp
import mink
import mujoco
import numpy as np

from mjteleop.devices.scripted import ScriptedExpert
from mjteleop.env import TABLE_OBSTACLES, TeleopEnv
from mjteleop.ik.kinematic_model import kinematic_model
from mjteleop.ik.solver import DifferentialIK
from mjteleop.ik.teleop import TeleopIK
from mjteleop.sim.robot import hand_geoms
from bench_ab import run as run_in_tree  # benchmarks/bench_ab.py: a fresh interpreter with a tree first on the path
from table import print_table  # benchmarks/table.py, beside this script

VARIANTS = ("before", "after")


def before_env() -> TeleopEnv:
    """Lift with the IK as it was: the kinematic model with all scene geoms, mink.build_ik each step."""
    env = TeleopEnv("lift")
    solver = env.ik.solver
    joints = [env.model.joint(j).name for j in env.arm.joint_ids]
    whole = kinematic_model(env.scene.spec, joints)  # no geoms= / sites=: every geom, site and body stays
    ik = TeleopIK(env.model, env.arm, env.control_dt, ik_model=whole, settings=solver.settings,
                  hand_geoms=hand_geoms(env.model, env.arm), obstacle_geoms=TABLE_OBSTACLES)
    reference = ik.solver
    reference.solve = lambda position, quat: mink_build_ik_solve(reference, position, quat)
    env.ik.solver = reference
    env.controller.reset(env.data)
    return env


def mink_build_ik_solve(solver: DifferentialIK, position: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """DifferentialIK.solve before this change: set_target, mink.build_ik, daqp, integrate_inplace."""
    target = mink.SE3.identity()
    target.wxyz_xyz[:4] = quat
    target.wxyz_xyz[4:] = position
    solver.frame_task.set_target(target)
    problem = mink.build_ik(solver.configuration, solver.tasks, solver.dt, solver.settings.damping, solver.limits)
    delta, _, exitflag, _ = daqp.solve(problem.P, problem.q, problem.G, problem.h, np.full(problem.h.size, -1e30))
    if exitflag < 1 or not np.all(np.isfinite(delta)):
        solver.failures += 1
    else:
        solver.configuration.integrate_inplace(delta / solver.dt, solver.dt)
    return solver.configuration.q[solver.arm.qpos_adr]


def timed_loop(env: TeleopEnv, steps: int) -> tuple[np.ndarray, np.ndarray, list, np.ndarray]:
    """bench_core's method: scripted Lift episodes back to back, each solve call timed.

    Returns the solve times (us, wall clock as bench_core.py), the joint targets of each solve,
    each solve's input (IK configuration before it, target position, target quaternion) and the
    solve's CPU time (us, this thread's: on a shared machine it leaves out the time the solve
    waited for a core).
    """
    solver = env.ik.solver
    solve = solver.solve
    times, targets, inputs, cpu = [], [], [], []

    def timed_solve(position, quat):
        inputs.append((solver.configuration.data.qpos.copy(), position.copy(), quat.copy()))
        cpu_start = time.thread_time_ns()
        start = time.perf_counter()
        result = solve(position, quat)
        times.append(time.perf_counter() - start)
        cpu.append(time.thread_time_ns() - cpu_start)
        targets.append(result.copy())
        return result

    device = ScriptedExpert("lift", seed=0)
    obs, seed = env.reset(0), 0
    device.reset()
    action = np.zeros(7)
    solver.solve = timed_solve
    try:
        for _ in range(steps):
            command = device.read(obs)
            action[:6] = command.twist
            action[6] = command.gripper
            obs = env.step(action)
            if env.success() or env.steps >= env.task.horizon:
                seed += 1
                obs = env.reset(seed)
                device.reset()
    finally:
        solver.solve = solve
    return np.array(times) * 1e6, np.array(targets), inputs, np.array(cpu) * 1e-3


def _clock(parts: dict[str, list[float]], name: str, fn, *args):
    start = time.perf_counter()
    result = fn(*args)
    parts.setdefault(name, []).append((time.perf_counter() - start) * 1e6)
    return result


def parts_before(solver: DifferentialIK, inputs: list) -> dict[str, list[float]]:
    """mink.build_ik's parts on the recorded inputs, each timed alone, in solve order."""
    from mink.solve_ik import _compute_qp_objective  # noqa: PLC0415 (mink's own step, timed alone)

    configuration, parts = solver.configuration, {}
    for q, position, quat in inputs:
        configuration.update(q)
        target = mink.SE3.identity()
        target.wxyz_xyz[:4] = quat
        target.wxyz_xyz[4:] = position
        _clock(parts, "target (SE3 + set_target copy)", solver.frame_task.set_target, target)
        _clock(parts, "FrameTask.compute_qp_residual", solver.frame_task.compute_qp_residual, configuration)
        _clock(parts, "PostureTask.compute_qp_residual", solver.posture_task.compute_qp_residual, configuration)
        _clock(parts, "_compute_qp_objective (both tasks + W^T W)", _compute_qp_objective, configuration, solver.tasks,
               solver.settings.damping)
        for limit in solver.limits:
            _clock(parts, f"{type(limit).__name__}.compute_qp_inequalities", limit.compute_qp_inequalities, configuration,
                   solver.dt)
        problem = _clock(parts, "mink.build_ik (all of the above but the residuals)", mink.build_ik, configuration,
                         solver.tasks, solver.dt, solver.settings.damping, solver.limits)
        delta, *_ = _clock(parts, "daqp.solve", daqp.solve, problem.P, problem.q, problem.G, problem.h,
                           np.full(problem.h.size, -1e30))
        _clock(parts, "integrate_inplace (mj_integratePos, mj_kinematics, mj_comPos)", configuration.integrate_inplace,
               delta / solver.dt, solver.dt)
    return parts


def parts_after(solver: DifferentialIK, inputs: list) -> dict[str, list[float]]:
    """The in-place QP's parts on the recorded inputs, each timed alone, in solve order."""
    configuration, qp, parts = solver.configuration, solver.qp, {}
    model, data = solver.model, configuration.data
    velocity = np.empty(model.nv)
    for q, position, quat in inputs:
        configuration.update(q)
        wxyz_xyz = solver.frame_task.transform_target_to_world.wxyz_xyz
        wxyz_xyz[:4] = quat
        wxyz_xyz[4:] = position
        mu = _clock(parts, "frame task rows (mink's native SE3 ops)", qp.frame_rows.update)
        mu += _clock(parts, "posture task rows", qp.posture_rows)
        _clock(parts, "H = W^T W, c", qp.objective, mu)
        for block in qp.rows:
            _clock(parts, f"{type(block).__name__[1:]}", block.update)
        delta, _ = _clock(parts, "daqp (its C function, direct)", solver._daqp.solve)
        start = time.perf_counter()
        np.divide(delta, solver.dt, out=velocity)
        mujoco.mj_integratePos(model, data.qpos, velocity, solver.dt)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        parts.setdefault("integrate (mj_integratePos, mj_kinematics, mj_comPos)", []).append(
            (time.perf_counter() - start) * 1e6)
    return parts


def parts_in_loop(env: TeleopEnv, steps: int) -> tuple[dict[str, list[float]], np.ndarray]:
    """The in-place solve's parts timed inside the scripted Lift loop (after the physics, as the loop runs them),
    and its joint targets, which must be the real solve's; plus each solve run again at once from the same state
    (caches warm: the difference is what the 25 physics steps in between cost the solve)."""
    solver = env.ik.solver
    qp, direct, model, data = solver.qp, solver._daqp, solver.model, solver.configuration.data
    parts: dict[str, list[float]] = {}
    targets = []
    clock = time.perf_counter

    def solve_in_parts(position, quat):
        start = now = clock()
        marks = []
        wxyz_xyz = solver.frame_task.transform_target_to_world.wxyz_xyz
        wxyz_xyz[:4] = quat
        wxyz_xyz[4:] = position
        marks.append(("target write", clock()))
        mu = qp.frame_rows.update()
        marks.append(("frame task rows (mj_jacSite, mink's native SE3 ops, 2 dgemm)", clock()))
        mu += qp.posture_rows()
        marks.append(("posture task rows", clock()))
        qp.objective(mu)
        marks.append(("H = W^T W, c, diagonal", clock()))
        for block in qp.rows:
            block.update()
            marks.append((type(block).__name__[1:], clock()))
        delta, exitflag = direct.solve()
        marks.append(("daqp (its C function, direct)", clock()))
        assert exitflag >= 1 and math.isfinite(sum(delta.tolist()))
        np.divide(delta, solver._dt, out=solver._velocity)
        mujoco.mj_integratePos(model, data.qpos, solver._velocity, solver.dt)
        marks.append(("integrate (divide, mj_integratePos)", clock()))
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        marks.append(("mj_kinematics + mj_comPos", clock()))
        result = solver.joint_targets
        marks.append(("joint targets copy", clock()))
        for name, mark in marks:
            parts.setdefault(name, []).append((mark - now) * 1e6)
            now = mark
        parts.setdefault("whole solve, timed in parts", []).append((now - start) * 1e6)
        snapshot = solver.snapshot()
        solver.restore(state)
        again = clock()
        solve(position, quat)
        parts.setdefault("the same solve again at once (warm caches)", []).append((clock() - again) * 1e6)
        solver.restore(snapshot)
        targets.append(result.copy())
        return result

    solve = solver.solve
    state = None

    def remember_then_solve(position, quat):
        nonlocal state
        state = solver.snapshot()
        return solve_in_parts(position, quat)

    solver.solve = remember_then_solve
    try:
        timed_loop(env, steps)
    finally:
        solver.solve = solve
    return parts, np.array(targets)


def profile_loop(env: TeleopEnv, steps: int, top: int = 12) -> str:
    """cProfile's top functions (own time) of one timed loop."""
    profiler = cProfile.Profile()
    profiler.enable()
    timed_loop(env, steps)
    profiler.disable()
    out = io.StringIO()
    pstats.Stats(profiler, stream=out).sort_stats("tottime").print_stats(top)
    return out.getvalue()


def py_spy(variant: str, steps: int, top: int = 15) -> str:
    """py-spy's samples inside the solve calls of one loop (run in a child process): the share of
    the solve's samples in each of its callees, and in each leaf function (native frames too)."""
    if shutil.which("py-spy") is None:
        return "py-spy is not installed: pip install '.[bench]'"
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "samples.txt"
        subprocess.run(["py-spy", "record", "--rate", "2000", "--format", "raw", "--native", "--output", str(raw), "--",
                        sys.executable, __file__, "--loop-only", variant, "--steps", str(steps)],
                       check=True, capture_output=True)
        callees: Counter[str] = Counter()
        leaves: Counter[str] = Counter()
        for line in raw.read_text().splitlines():
            stack, _, count = line.rpartition(" ")
            frames = stack.split(";")
            inside = [i for i, frame in enumerate(frames) if _is_solve(frame)]
            if not inside:
                continue
            below = frames[inside[0] + 1 :]
            callees[_short(below[0]) if below else "(the solve's own lines)"] += int(count)
            leaves[_short(frames[-1])] += int(count)
    total = sum(callees.values())
    if not total:
        return "no samples inside the solve"
    lines = [f"{total} samples in the solve calls; by callee:"]
    lines += [f"  {100 * n / total:5.1f}%  {name}" for name, n in callees.most_common(top)]
    lines.append("by leaf function:")
    lines += [f"  {100 * n / total:5.1f}%  {name}" for name, n in leaves.most_common(top)]
    return "\n".join(lines)


def _is_solve(frame: str) -> bool:
    """DifferentialIK.solve, or the before-variant's mink_build_ik_solve."""
    return frame.startswith("DifferentialIK.solve (") and "ik/solver.py" in frame or frame.startswith("mink_build_ik_solve (")


def _short(frame: str) -> str:
    """'name (path/to/file.py:12)' -> 'name (file.py)'."""
    name, _, where = frame.partition(" (")
    return f"{name} ({Path(where.rstrip(')').split(':')[0]).name})" if where else name


AB_CHILD = r"""
import json, sys
import numpy as np
sys.path.insert(0, sys.argv[2])  # this checkout's benchmarks: the same timing code for both trees
from bench_ik import timed_loop
from mjteleop.env import TeleopEnv
env = TeleopEnv("lift")
timed_loop(env, 200)
times, targets, _, _ = timed_loop(env, int(sys.argv[3]))
print(json.dumps({"median": float(np.median(times)), "p99": float(np.percentile(times, 99)), "targets": targets.tolist()}))
"""


def ab(old: Path, new: Path, rounds: int, steps: int) -> None:
    """The solve in the scripted Lift loop (bench_core's timing) with two checkouts' mjteleop, in fresh interpreters
    run in turn (a busy moment of the shared machine slows both); the best round of each, and whether both gave
    the same joint targets."""
    here = str(Path(__file__).resolve().parent)
    results: dict[str, list[dict]] = {"old": [], "new": []}
    for round_ in range(rounds):
        order = (("old", old), ("new", new)) if round_ % 2 == 0 else (("new", new), ("old", old))
        for name, tree in order:
            results[name].append(run_in_tree(tree, AB_CHILD, here, str(steps))[0])
    rows = []
    for name, tree in (("old", old), ("new", new)):
        runs = results[name]
        rows.append((f"median ({name}: {tree})", f"{min(r['median'] for r in runs):.1f} us",
                     "runs: " + ", ".join(f"{r['median']:.0f}" for r in runs)))
        rows.append((f"p99 ({name})", f"{min(r['p99'] for r in runs):.1f} us",
                     "runs: " + ", ".join(f"{r['p99']:.0f}" for r in runs)))
    best = {name: min(r["median"] for r in results[name]) for name in results}
    best99 = {name: min(r["p99"] for r in results[name]) for name in results}
    rows.append(("old / new", f"{best['old'] / best['new']:.2f}x", f"p99 {best99['old'] / best99['new']:.2f}x"))
    same = all(r["targets"] == results["old"][0]["targets"] for r in results["old"] + results["new"])
    rows.append(("same joint targets, every run", "yes" if same else "NO", ""))
    load = Path("/proc/loadavg").read_text().split()[:3]
    print_table(f"IK solve in the scripted Lift loop, A/B, {steps} steps x {rounds} rounds (load average {' '.join(load)})",
                rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--repeats", type=int, default=3, help="interleaved runs of each IK; the best is reported")
    parser.add_argument("--profile", action="store_true", help="cProfile of one loop of each IK")
    parser.add_argument("--py-spy", action="store_true", help="py-spy samples of one loop of each IK")
    parser.add_argument("--ab", metavar="OLD_TREE", type=Path,
                        help="only: the solve in the loop with OLD_TREE's mjteleop vs this one's, fresh interpreters in turn")
    parser.add_argument("--loop-only", choices=VARIANTS, help=argparse.SUPPRESS)  # the py-spy child
    args = parser.parse_args()
    if args.ab:
        ab(args.ab, Path(__file__).resolve().parents[1], args.repeats, args.steps)
        return
    if args.loop_only:
        env = before_env() if args.loop_only == "before" else TeleopEnv("lift")
        timed_loop(env, args.steps)
        return

    envs = {"before": before_env(), "after": TeleopEnv("lift")}
    for name, env in envs.items():
        model = env.ik.solver.model
        print(f"{name}: kinematic model {model.nbody} bodies, {model.ngeom} geoms, {model.nsite} sites, {model.nmesh} meshes")
    runs: dict[str, list[np.ndarray]] = {name: [] for name in VARIANTS}
    cpu_runs: dict[str, list[np.ndarray]] = {name: [] for name in VARIANTS}
    targets, inputs = {}, {}
    for _ in range(args.repeats):
        for name in VARIANTS:
            times, targets[name], inputs[name], cpu = timed_loop(envs[name], args.steps)
            runs[name].append(times)
            cpu_runs[name].append(cpu)
    same = np.array_equal(targets["before"], targets["after"])
    diff = float(np.abs(targets["before"] - targets["after"]).max())
    best = {name: min(runs[name], key=np.median) for name in VARIANTS}
    rows = []
    for name in VARIANTS:
        medians = ", ".join(f"{np.median(t):.0f}" for t in runs[name])
        rows.append((f"IK solve, median ({name})", f"{np.median(best[name]):.1f} us", f"runs: {medians}"))
        rows.append((f"IK solve, p99 ({name})", f"{np.percentile(best[name], 99):.1f} us",
                     f"max {best[name].max():.0f} us"))
        cpu = min(cpu_runs[name], key=np.median)
        rows.append((f"IK solve, CPU time median / p99 ({name})", f"{np.median(cpu):.1f} / {np.percentile(cpu, 99):.0f} us",
                     "this thread's CPU time"))
    rows.append(("median before / after", f"{np.median(best['before']) / np.median(best['after']):.1f}x",
                 f"p99 {np.percentile(best['before'], 99) / np.percentile(best['after'], 99):.1f}x"))
    rows.append(("same joint targets at every step", "yes" if same else "NO", f"max difference {diff:.3g} rad"))
    load = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() else ["?"]
    print_table(f"IK solve in the scripted Lift loop, {args.steps} steps x {args.repeats} (load average {' '.join(load)})",
                rows)

    print()
    parts, in_parts = parts_in_loop(envs["after"], args.steps)
    rows = [(part, f"{np.median(t):.1f} us", f"mean {np.mean(t):.1f}, p99 {np.percentile(t, 99):.1f} us")
            for part, t in parts.items()]
    rows.append(("same joint targets as the solve", "yes" if np.array_equal(in_parts, targets["after"]) else "NO", ""))
    print_table(f"after: parts of one solve, timed inside the loop ({args.steps} steps)", rows)
    print()
    for name, parts_of in (("before", parts_before), ("after", parts_after)):
        parts = parts_of(envs[name].ik.solver, inputs["after"])
        rows = [(part, f"{np.median(t):.1f} us", f"p99 {np.percentile(t, 99):.1f} us") for part, t in parts.items()]
        print_table(f"{name}: parts of one solve, each timed alone on the {len(inputs['after'])} recorded inputs", rows)
        print()
    if args.profile:
        for name in VARIANTS:
            print(f"cProfile, {name}, one loop of {args.steps} steps:")
            print(profile_loop(envs[name], args.steps))
    if args.py_spy:
        for name in VARIANTS:
            print(f"py-spy, {name}, one loop of {args.steps} steps:")
            print(py_spy(name, args.steps))
            print()


if __name__ == "__main__":
    main()
