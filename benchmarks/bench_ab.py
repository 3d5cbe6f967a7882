"""A/B of two checkouts in one run: process start -> first control step, and Lift's loop / bare physics.

Run: ``python benchmarks/bench_ab.py OLD_TREE NEW_TREE [--rounds N] [--steps N]`` (a tree is a directory
holding mjteleop/, e.g. ``git worktree add /tmp/old REV`` or ``git archive REV | tar -x -C /tmp/old``).
Each round runs, for each tree in turn (interleaved, so a busy moment of a shared machine slows both),
bench_core.py's startup child and its full loop vs bare physics of the same motion (bundled Panda,
native driver), each in a fresh interpreter with that tree first on the path; best of the rounds.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

LOOP = r"""
import json, sys
sys.path.insert(0, sys.argv[1] + "/benchmarks")
from bench_core import bare_physics, full_loop, physics_controls
from mjteleop.env import TeleopEnv
steps = int(sys.argv[2])
env = TeleopEnv("lift")
trace = full_loop(env, steps)[3]
controls = physics_controls(env, trace)
loop = max(full_loop(env, steps)[0] for _ in range(2))
floor = max(bare_physics(env, controls)[0] for _ in range(2))
print(json.dumps({"loop": loop, "floor": floor}))
"""


def run(tree: Path, code: str, *args: str) -> tuple[dict, float]:
    """One fresh interpreter with ``tree`` first on the path (cwd elsewhere, so '' does not shadow it)."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    start = time.time()
    out = subprocess.run([sys.executable, "-c", code, str(tree), *args], capture_output=True, text=True, check=True,
                         env=env, cwd=tree.parent).stdout
    return json.loads(out.strip().splitlines()[-1]), start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trees", nargs=2, type=Path)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=600)
    args = parser.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_core import CHILD  # the same startup child as bench_core.py

    trees = [t.resolve() for t in args.trees]
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    results: dict[Path, dict[str, list[float]]] = {t: {"first_step_s": [], "loop": [], "floor": []} for t in trees}
    for _ in range(args.rounds):
        for tree in trees:
            child, start = run(tree, CHILD)
            results[tree]["first_step_s"].append(child["first_step"] - start)
            rates, _ = run(tree, LOOP, str(args.steps))
            results[tree]["loop"].append(rates["loop"])
            results[tree]["floor"].append(rates["floor"])
    old, new = (results[t] for t in trees)
    for tree in trees:
        r = results[tree]
        print(f"{str(tree):30s} first step {min(r['first_step_s']):.2f} s (of {', '.join(f'{x:.2f}' for x in r['first_step_s'])}); "
              f"loop {max(r['loop']):,.0f} steps/s (of {', '.join(f'{x:,.0f}' for x in r['loop'])}), bare physics {max(r['floor']):,.0f}, "
              f"loop / bare physics {max(r['loop']) / max(r['floor']):.2f}")
    print(f"new / old: first step {min(new['first_step_s']) / min(old['first_step_s']):.2f}, "
          f"loop {max(new['loop']) / max(old['loop']):.3f}, loop / bare physics {max(new['loop']) / max(new['floor']) / (max(old['loop']) / max(old['floor'])):.3f}")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())} ({os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
