"""OSC-mode Lift control steps per second, mjteleop against robosuite 1.5.2, in one run.

Both sides step the same action sequence (smooth OSC_POSE deltas, the gripper opening and closing) from the Lift
home, resetting every ``--episode`` steps (the reset is not timed): mjteleop's ``TeleopEnv("lift", controller="osc")``
here (mujoco 4.1, its observations every step) and ``robosuite.make("Lift", robots="Panda")`` with its default
OSC_POSE controller in the ROBOSUITE side environment of tests/side_env.py (mujoco 3.9, numba; observations every
step, no renderer, no camera). mjteleop's IK mode runs too, for reference. The rounds alternate between the
simulators so a busy machine slows both alike; the table gives each one's median.

Run: python benchmarks/bench_osc_speed.py [--steps 1000] [--rounds 3]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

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


def ours(controller: str, steps: int, episode: int) -> float:
    """mjteleop's control steps per second with ``controller``."""
    env = TeleopEnv("lift", controller=controller)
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1000, help="timed control steps per simulator and round")
    parser.add_argument("--episode", type=int, default=200, help="steps between (untimed) resets")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    rates: dict[str, list[float]] = {"osc": [], "robosuite": [], "ik": []}
    for _ in range(args.rounds):
        rates["osc"].append(ours("osc", args.steps, args.episode))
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
    print_table("OSC-mode Lift, control steps per second", rows)
    print(f"({args.steps} timed steps x {args.rounds} rounds per simulator, observations every step, 25 physics substeps each)")


if __name__ == "__main__":
    main()
