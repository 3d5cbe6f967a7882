"""OSC-mode Lift control steps per second, mjteleop against robosuite 1.5.2, in one run.

Both sides step the same action sequence (smooth OSC_POSE deltas, the gripper opening and closing) from the Lift
home, resetting every ``--episode`` steps (the reset is not timed): mjteleop's ``TeleopEnv("lift", controller="osc")``
here (mujoco 4.1, its observations every step) and ``robosuite.make("Lift", robots="Panda")`` with its default
OSC_POSE controller in the ROBOSUITE side environment of tests/side_env.py (mujoco 3.9, numba; observations every
step, no renderer, no camera). mjteleop's IK mode runs too, for reference. The rounds alternate between the
simulators so a busy machine slows both alike; the table gives each one's median.

Before that, the OSC's cost per physics substep by part (mj_step1 + mj_step2, reading the state, the torques,
writing ctrl), timed on the states of one Lift episode; ``--against REV`` also times the OSC of git revision REV
(mjteleop/osc/ as it was there) on the same states, interleaved with today's, and prints the largest torque
difference between the two.

Run: python benchmarks/bench_osc_speed.py [--steps 1000] [--rounds 3] [--against REV]
"""

from __future__ import annotations

import argparse
import functools
import importlib.util
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from side_env import ROBOSUITE  # noqa: E402
from table import print_table  # noqa: E402  benchmarks/table.py, beside this script

from mjteleop.env import TeleopEnv  # noqa: E402

# Runs in robosuite's side environment: argv = steps, episode length; prints {"steps_per_s": ...}.
ROBOSUITE_CHILD = r"""
import json, sys, time
import numpy as np
import robosuite
steps, episode = int(sys.argv[1]), int(sys.argv[2])
env = robosuite.make("Lift", robots="Panda", has_renderer=False, has_offscreen_renderer=False, use_camera_obs=False,
                     ignore_done=True, control_freq=20)
def action(t):
    return np.array([0.5 * np.sin(t / 7), 0.5 * np.cos(t / 9), 0.3 * np.sin(t / 11), 0, 0, 0, np.sign(np.sin(t / 20 + 0.1))])
env.reset()
env.step(action(0))  # numba compiles on the first step
elapsed, done = 0.0, 0
while done < steps:
    env.deterministic_reset = True
    env.reset()
    start = time.perf_counter()
    for t in range(min(episode, steps - done)):
        env.step(action(t))
    elapsed += time.perf_counter() - start
    done += min(episode, steps - done)
print(json.dumps({"steps_per_s": steps / elapsed}))
"""


def action(t: int) -> np.ndarray:
    """The action sequence both sides step (the same formula as ROBOSUITE_CHILD's)."""
    return np.array([0.5 * np.sin(t / 7), 0.5 * np.cos(t / 9), 0.3 * np.sin(t / 11), 0, 0, 0, np.sign(np.sin(t / 20 + 0.1))])


def ours(controller: str, steps: int, episode: int, osc_class: type | None = None) -> float:
    """mjteleop's control steps per second with ``controller`` (``osc_class``: another revision's OSCController)."""
    env = TeleopEnv("lift", controller=controller)
    if osc_class is not None:
        osc, model = env.osc, env.model
        env.osc = osc_class(model, osc.arm.frame_name(model), "robot0_right_center",
                            joints=[model.joint(j).name for j in osc.arm.joint_ids], gripper=osc.gripper.ids.tolist(),
                            nullspace_qpos=osc.q0, control_dt=env.control_dt)
    env.reset(0)
    env.step(action(0))
    elapsed, done = 0.0, 0
    while done < steps:
        env.reset(0)
        start = time.perf_counter()
        for t in range(min(episode, steps - done)):
            env.step(action(t))
        elapsed += time.perf_counter() - start
        done += min(episode, steps - done)
    return steps / elapsed


def robosuite(steps: int, episode: int) -> float:
    proc = ROBOSUITE.run(["-c", ROBOSUITE_CHILD, str(steps), str(episode)], env={"PATH": "/usr/bin:/bin"}, timeout=1800)
    if proc.returncode != 0:
        sys.exit(f"robosuite side run failed:\n{proc.stderr[-2000:]}")
    return float(json.loads(proc.stdout.strip().splitlines()[-1])["steps_per_s"])


@functools.cache
def _controller_at(rev: str):  # noqa: ANN202  (the OSCController class of that revision)
    """mjteleop/osc/ of git revision ``rev``, imported under another package name beside today's."""
    root = Path(__file__).resolve().parent.parent
    folder = Path(tempfile.mkdtemp()) / "osc_then"
    folder.mkdir()
    for name in ("__init__", "controller", "opspace", "rotations", "dynamics"):
        text = subprocess.run(["git", "show", f"{rev}:mjteleop/osc/{name}.py"], cwd=root, capture_output=True,
                              text=True, check=True).stdout
        (folder / f"{name}.py").write_text(text.replace("mjteleop.osc.", "osc_then."))
    sys.path.insert(0, str(folder.parent))
    spec = importlib.util.spec_from_file_location("osc_then", folder / "__init__.py",
                                                  submodule_search_locations=[str(folder)])
    module = importlib.util.module_from_spec(spec)
    sys.modules["osc_then"] = module
    spec.loader.exec_module(module)
    return sys.modules["osc_then.controller"].OSCController


def substep_costs(against: str | None, repeats: int = 15) -> list[tuple[str, ...]]:
    """us per physics substep by part (best of ``repeats`` passes over 100 states of a Lift episode; the whole
    substep and physics alone as whole control steps from every fourth state, best of 5)."""
    env = TeleopEnv("lift", controller="osc")
    model, data, osc = env.model, env.data, env.osc
    env.reset(0)
    kind = mujoco.mjtState.mjSTATE_INTEGRATION
    states = []
    for t in range(100):
        state = np.empty(mujoco.mj_stateSize(model, kind))
        mujoco.mj_getState(model, data, state, kind)
        states.append(state)
        env.step(action(t))
    scratch = mujoco.MjData(model)
    substeps = osc.substeps

    def each(work, per: int = 1) -> float:  # best mean us per substep over the states (a control step: per = 25)
        chosen = states if per == 1 else states[::4]
        best = np.inf
        for _ in range(repeats if per == 1 else 5):
            start = time.perf_counter()
            for state in chosen:
                mujoco.mj_setState(model, scratch, state, kind)
                work()
            best = min(best, (time.perf_counter() - start) / len(chosen) / per)
        return best * 1e6

    def physics() -> None:  # one control step of bare physics
        for _ in range(substeps):
            mujoco.mj_step1(model, scratch)
            mujoco.mj_step2(model, scratch)

    def controller(c):  # noqa: ANN001, ANN202
        def control_step() -> None:
            c.step(scratch, action(7))
        return control_step

    then = None
    if against:
        then = _controller_at(against)(model, osc.arm.frame_name(model), "robot0_right_center",
                                       joints=[model.joint(j).name for j in osc.arm.joint_ids],
                                       gripper=osc.gripper.ids.tolist(), nullspace_qpos=osc.q0)
        then.reset(scratch)
        worst = 0.0
        for state in states:
            torques = []
            for c in (then, osc):
                mujoco.mj_setState(model, scratch, state, kind)
                mujoco.mj_step1(model, scratch)
                c._read(scratch)
                c.goal_pos, c.goal_ori = osc.goal_pos, osc.goal_ori
                torques.append(c._compute().copy())
            worst = max(worst, float(np.abs(torques[0] - torques[1]).max()))
    def step1() -> None:
        mujoco.mj_step1(model, scratch)

    def step1_read() -> None:
        mujoco.mj_step1(model, scratch)
        osc._read(scratch)

    def step1_read_compute() -> None:
        step1_read()
        osc._compute()

    parts = {"mj_step1": (step1, 1), "mj_step1 + mj_step2": (physics, substeps), "+ read": (step1_read, 1),
             "+ torques": (step1_read_compute, 1), "today": (controller(osc), substeps)}
    if then is not None:
        parts["then"] = (controller(then), substeps)
    costs: dict[str, list[float]] = {name: [] for name in parts}
    for _ in range(3):  # interleaved rounds
        for name, (work, per) in parts.items():
            costs[name].append(each(work, per))
    best = {name: min(v) for name, v in costs.items()}
    rows = [
        ("physics: mj_step1 + mj_step2", f"{best['mj_step1 + mj_step2']:.1f} us"),
        ("read: Jacobians, mj_fullM, the state", f"{best['+ read'] - best['mj_step1']:.1f} us"),
        ("torques: task inertias, wrench, null space", f"{best['+ torques'] - best['+ read']:.1f} us"),
        ("whole substep", f"{best['today']:.1f} us", f"OSC in Python {best['today'] - best['mj_step1 + mj_step2']:.1f} us"),
    ]
    if then is not None:
        rows.append((f"whole substep, mjteleop/osc at {against}", f"{best['then']:.1f} us",
                     f"OSC in Python {best['then'] - best['mj_step1 + mj_step2']:.1f} us"))
        rows.append((f"at {against} / today", f"{best['then'] / best['today']:.2f}x"))
        rows.append(("max |torque today - then|", f"{worst:.2g} N*m", f"{len(states)} states"))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1000, help="timed control steps per simulator and round")
    parser.add_argument("--episode", type=int, default=200, help="steps between (untimed) resets")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--against", help="git revision whose mjteleop/osc/ to time beside today's")
    args = parser.parse_args()
    print(f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())} (2 cores, shared)")
    print_table("OSC per physics substep (Lift)", substep_costs(args.against))
    print()
    rates: dict[str, list[float]] = {"osc": [], "robosuite": [], "ik": []}
    then = _controller_at(args.against) if args.against else None
    if then is not None:
        rates["then"] = []
    for _ in range(args.rounds):
        rates["osc"].append(ours("osc", args.steps, args.episode))
        if then is not None:
            rates["then"].append(ours("osc", args.steps, args.episode, then))
        rates["robosuite"].append(robosuite(args.steps, args.episode))
        rates["ik"].append(ours("ik", args.steps, args.episode))
    median = {name: statistics.median(values) for name, values in rates.items()}
    spread = {name: f"{min(v):.0f}-{max(v):.0f}" for name, v in rates.items()}
    rows = [
        ("mjteleop lift, controller osc (mujoco 4.1)", f"{median['osc']:.0f} steps/s", f"rounds {spread['osc']}"),
        ("robosuite 1.5.2 Lift, OSC_POSE (mujoco 3.9)", f"{median['robosuite']:.0f} steps/s", f"rounds {spread['robosuite']}"),
        ("ratio mjteleop osc / robosuite", f"{median['osc'] / median['robosuite']:.2f}x", ""),
        ("mjteleop lift, controller ik (reference)", f"{median['ik']:.0f} steps/s", f"rounds {spread['ik']}"),
    ]
    if then is not None:
        rows.insert(1, (f"mjteleop lift, controller osc at {args.against}", f"{median['then']:.0f} steps/s",
                        f"rounds {spread['then']}"))
    print_table("OSC-mode Lift, control steps per second", rows)
    print(f"({args.steps} timed steps x {args.rounds} rounds per simulator, observations every step, 25 physics substeps each)")


if __name__ == "__main__":
    main()
