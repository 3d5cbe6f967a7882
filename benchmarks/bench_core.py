"""Core benchmark for Lift: full teleop loop vs bare physics, IK solve time, startup, memory.

Run: python benchmarks/bench_core.py [--steps N] [--repeats N] [--robosuite-steps N]. In one run, for
the bundled Panda and gym-hil 0.1.14's torque Panda (+ 2F-85), each with the native torque driver
(mjteleop.sim.native, the default) and today's Python one: the full loop's control steps per
second, the bare-physics floor of the same motion, their ratio (goal >= 0.8), the IK's share, and
where the rest of a control step goes; then robosuite 1.5.2's Lift in its side environment (mujoco 3.9)
and our ratio to it (goal >= 8x); then startup and memory (goals: first step < 0.5 s, RSS < 200 MB).

The floor is the fastest honest way to run the same physics alone: the 25 mj_step of each control step
with the controls the loop wrote before each (and with the native driver its tendon coefficients, set
untimed before each control step, on the same run-time model), as one ``mujoco.rollout`` call per control
step (the native driver's own way of stepping: Python runs once per control step, not 25 times); the
user-input rows it needs are built untimed, the start state and warmstart it takes are timed. A control
step is the most one call can batch (the next one's controls depend on the device and the IK). The same
floor as a Python loop of ``data.ctrl[:] = row; mj_step`` (the definition before the native driver
batched its substeps) is printed beside it.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import mujoco
import mujoco.rollout
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from bench_osc_speed import robosuite as robosuite_rate  # noqa: E402  beside this script
from side_env import GYM_HIL  # noqa: E402
from table import print_table  # noqa: E402  benchmarks/table.py, beside this script

from mjteleop.devices.scripted import ScriptedExpert  # noqa: E402
from mjteleop.env import TeleopEnv  # noqa: E402
from mjteleop.sim.actuation import PDGains  # noqa: E402
from mjteleop.sim.compose import RobotOptions, task_scene  # noqa: E402
from mjteleop.sim.native import NativeTorqueDriver  # noqa: E402

ROBOSUITE = {"build_s": 1.1, "rss_mb": 760.0}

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


def full_loop(env: TeleopEnv, steps: int) -> tuple[float, float, np.ndarray, list]:
    """Scripted device + IK + physics + success check, episodes back to back.

    Returns the rate by the wall clock and by this process's CPU time, the IK solve times, and per
    control step the (episode seed, action) so the physics floor can replay the same motion.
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
    start, cpu = time.perf_counter(), time.process_time()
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
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
    solver.solve = solve
    return steps / elapsed, steps / cpu, np.array(ik_times) * 1e6, trace


def physics_controls(env: TeleopEnv, trace: list) -> list[tuple[int, np.ndarray, np.ndarray | None]]:
    """The controls the full loop wrote before each physics step of ``trace`` (one untimed replay), and the
    native driver's tendon coefficients of each control step."""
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
    driver, nu = env.driver, env.model.nu
    native = isinstance(driver, NativeTorqueDriver)
    try:
        for seed, action in trace:
            if seed != current:
                env.reset(seed)
                current = seed
            written.clear()
            env.step(action)
            if native:  # one rollout call, no mj_step to record: the user inputs it set before each physics step
                controls.append((seed, driver._batch.inputs[:, :nu].copy(), driver._coef.copy()))
            else:
                controls.append((seed, np.array(written), None))
    finally:
        mujoco.mj_step, mujoco.mj_step2 = step, step2
    return controls


def bare_physics(env: TeleopEnv, controls: list, batched: bool = True) -> tuple[float, float]:
    """The floor: the same episodes' motion as 25 mj_step per control step, controls precomputed (see the module).

    Each physics step gets the controls the full loop wrote before it (the Python torque PD's output,
    the native driver's ramp with its tendons as the loop set them, or the servos' ramped targets),
    with no IK, no device and no driver, so contacts and motion are the same. ``batched``: one
    ``mujoco.rollout`` call per control step (its user-input rows built untimed); else a Python loop.
    """
    model, data = env.model, env.data
    current = None
    elapsed = cpu = 0.0
    driver = env.driver
    physics, user = mujoco.mjtState.mjSTATE_FULLPHYSICS.value, mujoco.mjtState.mjSTATE_USER.value
    runner = mujoco.rollout.Rollout(nthread=0)
    models, datas = [model], [data]
    start_state = np.zeros((1, mujoco.mj_stateSize(model, physics)))
    warmstart = np.zeros(model.nv)
    for seed, ctrls, coef in controls:
        if seed != current:
            env.reset(seed)
            current = seed
        if coef is not None:  # the native driver's tendons for this control step (untimed)
            driver._coef[:] = coef
        if batched:  # untimed: every user input as it is, ctrl as the loop wrote it
            inputs = np.empty((len(ctrls), mujoco.mj_stateSize(model, user)))
            mujoco.mj_getState(model, data, inputs[0], user)
            inputs[1:] = inputs[0]
            inputs[:, : model.nu] = ctrls
        start, cpu_start = time.perf_counter(), time.process_time()
        if batched:
            mujoco.mj_getState(model, data, start_state[0], physics)
            np.copyto(warmstart, data.qacc_warmstart)
            runner.rollout(models, datas, start_state, inputs, control_spec=user, skip_checks=True, nstep=len(ctrls),
                           initial_warmstart=warmstart)
        else:
            for ctrl in ctrls:
                data.ctrl[:] = ctrl
                mujoco.mj_step(model, data)
        elapsed += time.perf_counter() - start
        cpu += time.process_time() - cpu_start
    return len(controls) / elapsed, len(controls) / cpu


def startup() -> dict[str, float]:
    """Process start to first control step, and peak RSS, of a fresh interpreter."""
    start = time.time()
    out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, check=True).stdout
    result = json.loads(out.strip().splitlines()[-1])
    return {"first_step_s": result["first_step"] - start, "rss_mb": result["rss_mb"]}


def hil_env(gains: PDGains) -> TeleopEnv:
    """gym-hil 0.1.14's torque Panda + 2F-85 in Lift, as ``--robot-xml .../panda.xml --ee-site pinch`` builds it."""
    xml = GYM_HIL.extracted() / "gym_hil" / "assets" / "panda.xml"
    scene, robot, _ = task_scene("lift", RobotOptions(robot_xml=str(xml), ee_site="pinch"))
    return TeleopEnv("lift", robot=robot, scene=scene, gains=gains)


def breakdown(env: TeleopEnv, steps: int) -> dict[str, float]:
    """CPU microseconds per control step of the loop's parts, from one instrumented run (its timers cost a
    little; the timed runs have none): device, IK solve, the driver's per-control-step setup, the physics steps
    (with their ctrl writes), observations, and the rest (env.step glue, success check, resets)."""
    totals = {"device": 0.0, "IK solve": 0.0, "driver setup": 0.0, "physics": 0.0, "observations": 0.0}
    wrap = [(env.ik.solver, "solve", "IK solve"), (env.driver, "begin", "driver setup"), (env.driver, "step", "physics"),
            (env, "_observe", "observations")]
    for owner, name, key in wrap:
        original = getattr(owner, name)

        def timed(*args, _original=original, _key=key):
            start = time.process_time()
            result = _original(*args)
            totals[_key] += time.process_time() - start
            return result

        setattr(owner, name, timed)
    device = ScriptedExpert("lift", seed=0)
    obs, seed = env.reset(0), 0
    device.reset()
    action = np.zeros(7)
    begin = time.process_time()
    try:
        for _ in range(steps):
            start = time.process_time()
            command = device.read(obs)
            totals["device"] += time.process_time() - start
            action[:6] = command.twist
            action[6] = command.gripper
            obs = env.step(action)
            if env.success() or env.steps >= env.task.horizon:
                seed += 1
                obs = env.reset(seed)
                device.reset()
    finally:
        for owner, name, _ in wrap:
            delattr(owner, name)  # the instance attribute set above: back to the class's method
    elapsed = time.process_time() - begin
    totals["physics"] -= totals["driver setup"]  # step() calls begin()
    totals["rest"] = elapsed - sum(totals.values())
    return {key: value / steps * 1e6 for key, value in totals.items()}


def measure(label: str, make, steps: int, repeats: int) -> tuple[list[tuple[str, ...]], float, float]:
    """Rows for one robot and driver: loop, floor, ratio, IK, the rest of a control step; returns the loop rate too."""
    env = make()
    trace = full_loop(env, steps)[3]  # the loop is deterministic: every run has this trace
    controls = physics_controls(env, trace)
    loops, floors, looped_floors, ik = [], [], [], []
    for _ in range(repeats):  # interleaved, so a busy moment of the machine slows both
        wall, cpu, times, _ = full_loop(env, steps)
        loops.append((wall, cpu))
        ik.append(times)
        floors.append(bare_physics(env, controls))
        looped_floors.append(bare_physics(env, controls, batched=False)[0])
    loop, loop_cpu = max(w for w, _ in loops), max(c for _, c in loops)
    floor, floor_cpu = max(w for w, _ in floors), max(c for _, c in floors)
    looped_floor = max(looped_floors)
    ik = np.concatenate(ik)
    parts = breakdown(env, min(steps, 500))
    per_step = 1e6 / loop
    physics = 1e6 / floor
    ik_mean = float(np.mean(ik))
    driver = env.driver
    scaled = (f"; PD scaled down in {driver.scaled_steps / max(driver.control_steps, 1):.0%} of control steps"
              if isinstance(driver, NativeTorqueDriver) else "")
    rows = [
        (f"{label}: full loop", f"{loop:,.0f} steps/s", f"{per_step:.0f} us per control step{scaled}"),
        (f"{label}: bare physics", f"{floor:,.0f} steps/s", f"{physics:.0f} us (same motion, controls precomputed, one "
         f"rollout call per control step; as a Python loop of mj_step {looped_floor:,.0f} steps/s)"),
        (f"{label}: loop / bare physics", f"{loop / floor:.2f}", f"goal >= 0.8; by CPU time {loop_cpu / floor_cpu:.2f}; "
         f"against the Python-loop floor {loop / looped_floor:.2f}"),
        (f"{label}: same, without the IK solve", f"{physics / (per_step - ik_mean):.2f}",
         f"IK {ik_mean:.0f} us mean, {np.median(ik):.0f} median, {np.percentile(ik, 99):.0f} p99"),
        (f"{label}: one control step, instrumented (CPU)", f"{sum(parts.values()):.0f} us",
         ", ".join(f"{key} {value:.0f}" for key, value in parts.items()) + " us"),
    ]
    return rows, loop, floor


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--repeats", type=int, default=3, help="best of N interleaved runs for each rate")
    parser.add_argument("--robosuite-steps", type=int, default=500, help="robosuite Lift steps timed (0: skip it)")
    args = parser.parse_args()
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")

    start = min((startup() for _ in range(args.repeats)), key=lambda r: r["first_step_s"])  # first: the child's peak
    t0 = time.perf_counter()  # RSS must not start from this process's at fork
    TeleopEnv("lift")
    build = time.perf_counter() - t0
    rows, rates, floors = [], {}, {}
    robots = [
        ("bundled Panda, native", lambda: TeleopEnv("lift")),
        ("bundled Panda, Python PD", lambda: TeleopEnv("lift", gains=PDGains(driver="python"))),
        ("gym-hil Panda, native", lambda: hil_env(PDGains())),
        ("gym-hil Panda, Python PD", lambda: hil_env(PDGains(driver="python"))),
    ]
    for label, make in robots:
        more, rates[label], floors[label] = measure(label, make, args.steps, args.repeats)
        rows += more
    for robot in ("bundled Panda", "gym-hil Panda"):  # the native model's physics costs a little more per mj_step
        rows.append((f"{robot}: native loop / the Python PD's bare physics", f"{rates[robot + ', native'] / floors[robot + ', Python PD']:.2f}",
                     "against the plain model's floor (its own motion)"))
    if args.robosuite_steps:
        robosuite = robosuite_rate(args.robosuite_steps, 200)
        rows.append(("robosuite 1.5.2 Lift, OSC_POSE (side env, mujoco 3.9)", f"{robosuite:,.0f} steps/s", "same machine, same run"))
        for label in ("bundled Panda, native", "gym-hil Panda, native"):
            rows.append((f"{label} / robosuite", f"{rates[label] / robosuite:.1f}x", "goal >= 8x"))
    rows += [
        ("build TeleopEnv('lift')", f"{build * 1e3:.0f} ms", f"robosuite {ROBOSUITE['build_s']:.1f} s"),
        ("process start -> first control step", f"{start['first_step_s']:.2f} s", "goal < 0.5 s"),
        ("peak RSS (2000 steps)", f"{start['rss_mb']:.0f} MB", f"goal < 200 MB; robosuite {ROBOSUITE['rss_mb']:.0f} MB"),
    ]
    print_table("Lift, scripted expert, headless", rows)
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())} ({os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
