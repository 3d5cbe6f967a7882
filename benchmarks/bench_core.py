"""Core benchmark for Lift: full teleop loop vs bare physics, IK solve time, startup, memory.

Run: python benchmarks/bench_core.py [--steps N]. Prints a table and the ratios the project
tracks (goals on this 2-core machine: loop/physics >= 0.7, first step < 0.5 s, RSS < 200 MB),
next to robosuite 1.5.2's Lift here (about 170 control steps/s, 1.1 s to build, 760 MB).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import mujoco
import numpy as np

from mjteleop.devices.scripted import ScriptedExpert
from mjteleop.env import TeleopEnv
from table import print_table  # benchmarks/table.py, beside this script

ROBOSUITE = {"steps_per_s": 170.0, "build_s": 1.1, "rss_mb": 760.0}

# Runs in a fresh interpreter: time from process start to the first control step, and peak RSS.
CHILD = r"""
import json, resource, sys, time
import numpy as np
from mjteleop.devices.scripted import ScriptedExpert
from mjteleop.env import TeleopEnv
env = TeleopEnv("lift")
device = ScriptedExpert("lift", seed=0)
obs = env.reset(0)
command = device.read(obs)
env.step(np.r_[command.twist, command.gripper])
first = time.time()
for _ in range(2000):
    command = device.read(env.obs)
    env.step(np.r_[command.twist, command.gripper])
    if env.success():
        env.reset(env.steps)
        device.reset()
print(json.dumps({"first_step": first, "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def full_loop(env: TeleopEnv, steps: int) -> tuple[float, np.ndarray, list]:
    """Scripted device + IK + physics + success check, episodes back to back.

    Returns the rate, the IK solve times, and per control step the (episode seed, action) so the
    physics floor can replay the same motion.
    """
    solver = env.ik.solver
    solve = solver.solve
    ik_times = []

    def timed_solve(position, quat):
        start = time.perf_counter()
        result = solve(position, quat)
        ik_times.append(time.perf_counter() - start)
        return result

    device = ScriptedExpert("lift", seed=0)
    obs, seed = env.reset(0), 0
    device.reset()
    action = np.zeros(7)
    trace = []
    solver.solve = timed_solve
    start = time.perf_counter()
    for _ in range(steps):
        command = device.read(obs)
        action[:6] = command.twist
        action[6] = command.gripper
        trace.append((seed, action.copy()))
        obs = env.step(action)
        if env.success() or env.steps >= env.task.horizon:
            seed += 1
            obs = env.reset(seed)
            device.reset()
    elapsed = time.perf_counter() - start
    solver.solve = solve
    return steps / elapsed, np.array(ik_times) * 1e6, trace


def physics_controls(env: TeleopEnv, trace: list) -> list[tuple[int, np.ndarray]]:
    """The controls the full loop wrote before each physics step of ``trace`` (one untimed replay)."""
    model, data = env.model, env.data
    written: list[np.ndarray] = []
    step = mujoco.mj_step

    def recording_step(m, d, *args, **kwargs):
        written.append(d.ctrl.copy())
        step(m, d, *args, **kwargs)

    def recording_step2(m, d):
        written.append(d.ctrl.copy())
        step2(m, d)

    step2 = mujoco.mj_step2
    mujoco.mj_step, mujoco.mj_step2 = recording_step, recording_step2
    controls, current = [], None
    try:
        for seed, action in trace:
            if seed != current:
                env.reset(seed)
                current = seed
            written.clear()
            env.step(action)
            controls.append((seed, np.array(written)))
    finally:
        mujoco.mj_step, mujoco.mj_step2 = step, step2
    return controls


def bare_physics(env: TeleopEnv, controls: list) -> float:
    """The floor: the same episodes' motion as 25 mj_step per control step, controls precomputed.

    Each physics step gets the controls the full loop wrote before it (the torque PD's output, or
    the servos' ramped targets), with no IK, no device and no driver, so contacts and motion are
    the same.
    """
    model, data = env.model, env.data
    current = None
    elapsed = 0.0
    for seed, ctrls in controls:
        if seed != current:
            env.reset(seed)
            current = seed
        start = time.perf_counter()
        for ctrl in ctrls:
            data.ctrl[:] = ctrl
            mujoco.mj_step(model, data)
        elapsed += time.perf_counter() - start
    return len(controls) / elapsed


def startup() -> dict[str, float]:
    """Process start to first control step, and peak RSS, of a fresh interpreter."""
    start = time.time()
    out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, check=True).stdout
    result = json.loads(out.strip().splitlines()[-1])
    return {"first_step_s": result["first_step"] - start, "rss_mb": result["rss_mb"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=3, help="best of N runs for each rate")
    args = parser.parse_args()

    env = TeleopEnv("lift")
    t0 = time.perf_counter()
    TeleopEnv("lift")
    build = time.perf_counter() - t0
    loop_runs = [full_loop(env, args.steps) for _ in range(args.repeats)]
    loop = max(rate for rate, _, _ in loop_runs)
    ik = np.concatenate([times for _, times, _ in loop_runs])
    controls = physics_controls(env, loop_runs[0][2])
    floor = max(bare_physics(env, controls) for _ in range(args.repeats))
    start = min((startup() for _ in range(args.repeats)), key=lambda r: r["first_step_s"])

    rows = [
        ("full loop (scripted + IK + physics)", f"{loop:,.0f} steps/s", f"{loop / ROBOSUITE['steps_per_s']:.1f}x robosuite"),
        ("bare physics, 25 mj_step calls", f"{floor:,.0f} steps/s", "same motion, controls precomputed"),
        ("loop / bare physics", f"{loop / floor:.2f}", "goal >= 0.7"),
        ("IK solve, median", f"{np.median(ik):.0f} us", ""),
        ("IK solve, p99", f"{np.percentile(ik, 99):.0f} us", ""),
        ("build TeleopEnv('lift')", f"{build * 1e3:.0f} ms", f"robosuite {ROBOSUITE['build_s']:.1f} s"),
        ("process start -> first control step", f"{start['first_step_s']:.2f} s", "goal < 0.5 s"),
        ("peak RSS (2000 steps)", f"{start['rss_mb']:.0f} MB", f"goal < 200 MB; robosuite {ROBOSUITE['rss_mb']:.0f} MB"),
    ]
    print_table("Lift, bundled Panda", rows)


if __name__ == "__main__":
    main()
