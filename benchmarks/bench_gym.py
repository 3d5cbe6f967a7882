"""Gymnasium wrapper cost: ``gymnasium.make("mjteleop/Lift-v0").step()`` vs ``TeleopEnv.step()``.

The same pre-drawn random actions (the arm wanders, as an RL agent's does) run through the bare
TeleopEnv, the Gymnasium env itself (``env.unwrapped``: clip, success, reward, observation copy)
and what ``gymnasium.make`` returns (plus Gymnasium's order, checker and time-limit wrappers),
interleaved in short chunks so machine load hits them alike, timed in process CPU time (the
machine is shared: wall time swings with other users' load); median chunk each. Goal: overhead < 5%.
Also: a fresh process from ``import gymnasium`` to the first ``step()`` (goal < 0.5 s), wall and CPU.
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
from table import print_table  # benchmarks/table.py, beside this script

# Runs in a fresh interpreter; prints the seconds from before `import gymnasium` to after the first step.
CHILD = r"""
import json, time
start, cpu = time.perf_counter(), time.process_time()
import gymnasium, mjteleop.gym
env = gymnasium.make("mjteleop/Lift-v0")
env.reset(seed=0)
env.step(env.action_space.sample())
print(json.dumps({"wall_s": time.perf_counter() - start, "cpu_s": time.process_time() - cpu}))
"""


def run_teleop(env: TeleopEnv, actions: np.ndarray) -> float:
    """Steps per CPU second of the bare env on ``actions`` from the seed-0 episode."""
    env.reset(0)
    start = time.process_time()
    for action in actions:
        env.step(action)
        env.success()
        env.reward()
    return len(actions) / (time.process_time() - start)


def run_gym(env: gymnasium.Env, actions: np.ndarray) -> float:
    """The same through a Gymnasium env (same seed, so the same motion)."""
    env.reset(seed=0)
    start = time.process_time()
    for action in actions:
        env.step(action)
    return len(actions) / (time.process_time() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300, help="steps per chunk (within one episode)")
    parser.add_argument("--rounds", type=int, default=20, help="chunks of each kind, interleaved")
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
    best = {key: float(np.median(values)) for key, values in rates.items()}
    starts = [json.loads(subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, check=True)
                         .stdout.strip().splitlines()[-1]) for _ in range(5)]
    wall = [s["wall_s"] for s in starts]
    cpu = [s["cpu_s"] for s in starts]

    rows = [
        ("TeleopEnv.step (+ success, reward)", f"{best['teleop']:,.0f} steps/s", ""),
        ("TeleopGymEnv.step (env.unwrapped)", f"{best['unwrapped']:,.0f} steps/s",
         f"overhead {100 * (best['teleop'] / best['unwrapped'] - 1):.1f}%"),
        ("gymnasium.make(...).step (with wrappers)", f"{best['made']:,.0f} steps/s",
         f"overhead {100 * (best['teleop'] / best['made'] - 1):.1f}%, goal < 5%"),
        ("fresh process: import gymnasium -> first step", f"{min(wall):.2f} s", f"wall, best of 5 (median {np.median(wall):.2f} s); goal < 0.5 s"),
        ("  the same in CPU time", f"{min(cpu):.2f} s", f"median {np.median(cpu):.2f} s"),
    ]
    print_table("Lift, random actions (CPU time)", rows)


if __name__ == "__main__":
    main()
