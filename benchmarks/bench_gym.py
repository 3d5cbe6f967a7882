"""Gymnasium wrapper cost: ``gymnasium.make("mjteleop/Lift-v0").step()`` vs ``TeleopEnv.step()``.

The same pre-drawn random actions (the arm wanders, as an RL agent's does) run through the bare
TeleopEnv, the Gymnasium env itself (``env.unwrapped``: clip, success, reward, observation copy)
and what ``gymnasium.make`` returns (plus Gymnasium's order, checker and time-limit wrappers),
interleaved in rounds so machine load hits them alike; best round each. Goal: overhead < 5%.
Also: a fresh process from ``import gymnasium`` to the first ``step()`` (goal < 0.5 s).
Run: ``python benchmarks/bench_gym.py [--steps N] [--rounds R]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import gymnasium
import numpy as np

import mjteleop.gym  # noqa: F401  registers the ids
from mjteleop.env import TeleopEnv

# Runs in a fresh interpreter; prints the seconds from before `import gymnasium` to after the first step.
CHILD = r"""
import json, time
start = time.perf_counter()
import gymnasium, mjteleop.gym
env = gymnasium.make("mjteleop/Lift-v0")
env.reset(seed=0)
env.step(env.action_space.sample())
first = time.perf_counter() - start
print(json.dumps({"make_to_first_step_s": first}))
"""


def run_teleop(env: TeleopEnv, actions: np.ndarray) -> float:
    env.reset(0)
    start = time.perf_counter()
    for action in actions:
        env.step(action)
        env.success()
        env.reward()
        if env.steps >= env.task.horizon:
            env.reset(env.steps)
    return len(actions) / (time.perf_counter() - start)


def run_gym(env: gymnasium.Env, actions: np.ndarray) -> float:
    env.reset(seed=0)
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return len(actions) / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()

    actions = np.random.default_rng(0).uniform(-1, 1, (args.steps, 7))
    teleop = TeleopEnv("lift")
    made = gymnasium.make("mjteleop/Lift-v0")
    raw = gymnasium.make("mjteleop/Lift-v0").unwrapped
    rates: dict[str, list[float]] = {"teleop": [], "unwrapped": [], "made": []}
    for _ in range(args.rounds):
        rates["teleop"].append(run_teleop(teleop, actions))
        rates["unwrapped"].append(run_gym(raw, actions))
        rates["made"].append(run_gym(made, actions))
    best = {key: max(values) for key, values in rates.items()}
    starts = [json.loads(subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, check=True)
                         .stdout.strip().splitlines()[-1])["make_to_first_step_s"] for _ in range(3)]

    rows = [
        ("TeleopEnv.step (+ success, reward)", f"{best['teleop']:,.0f} steps/s", ""),
        ("TeleopGymEnv.step (env.unwrapped)", f"{best['unwrapped']:,.0f} steps/s",
         f"overhead {100 * (best['teleop'] / best['unwrapped'] - 1):.1f}%"),
        ("gymnasium.make(...).step (with wrappers)", f"{best['made']:,.0f} steps/s",
         f"overhead {100 * (best['teleop'] / best['made'] - 1):.1f}%, goal < 5%"),
        ("fresh process: import gymnasium -> first step", f"{min(starts):.2f} s", f"median {np.median(starts):.2f} s, goal < 0.5 s"),
    ]
    width = max(len(r[0]) for r in rows)
    print(f"{'Lift, random actions':<{width}}  {'value':>16}  note")
    print("-" * (width + 40))
    for name, value, note in rows:
        print(f"{name:<{width}}  {value:>16}  {note}")


if __name__ == "__main__":
    main()
