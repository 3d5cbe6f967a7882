"""What rewind costs: the per-step snapshot, the memory it keeps, and one rewind (restore).

Run: python benchmarks/bench_rewind.py [--episodes N]. Scripted Lift and Stack episodes through the
real Session (no pacing, no display, no recorder), with and without a snapshot before every step
(the session always takes them; here the capture is switched off to see what it costs).
"""

from __future__ import annotations

import argparse
import io
import time

import numpy as np

from mjteleop.devices.scripted import ScriptedExpert
from mjteleop.env import TeleopEnv
from mjteleop.session import Session


def run(task: str, episodes: int, capture: bool) -> tuple[float, int]:
    """Control steps per second over ``episodes`` episodes, and the snapshots kept at the end."""
    env = TeleopEnv(task)
    session = Session(env, ScriptedExpert(task, seed=0), max_fr=0, log=io.StringIO(), rumble=False)
    if not capture:
        session.rewinder.capture = lambda held: None  # type: ignore[method-assign]
    start = time.perf_counter()
    results = session.run(episodes, seed=0)
    return sum(r.steps for r in results) / (time.perf_counter() - start), len(session.rewinder.moments)


def snapshot_bytes(task: str) -> int:
    """Memory of one step's snapshot (arrays only)."""
    env = TeleopEnv(task)
    env.reset(0)
    snap = env.snapshot()
    ik, driver, _ = snap.controller
    arrays = [snap.physics, ik[0], ik[1][0], *[a for a in driver[:3]]]
    return sum(a.nbytes for a in arrays)


def snapshot_time(task: str, repeats: int = 2000) -> float:
    """Seconds for one step's capture (environment and scripted-device snapshot)."""
    env = TeleopEnv(task)
    device = ScriptedExpert(task, seed=0)
    env.reset(0)
    start = time.perf_counter()
    for _ in range(repeats):
        env.snapshot()
        device.snapshot()
    return (time.perf_counter() - start) / repeats


def restore_time(task: str, repeats: int = 200) -> float:
    """Seconds for one rewind's restore (physics, IK, driver, observations)."""
    env = TeleopEnv(task)
    env.reset(0)
    for _ in range(30):
        env.step(np.r_[0.3, 0, 0, 0, 0, 0, -1])
    snap = env.snapshot()
    start = time.perf_counter()
    for _ in range(repeats):
        env.restore(snap)
    return (time.perf_counter() - start) / repeats


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=10)
    args = parser.parse_args()
    print("| task | steps/s without snapshots | with | ratio | capture | snapshot size | 1000 steps | restore |")
    print("|---|---|---|---|---|---|---|---|")
    for task in ("lift", "stack"):
        run(task, 1, True)  # warm up
        # best of three, interleaved: the machine is shared, the best run is the least disturbed
        rounds = [(run(task, args.episodes, False)[0], run(task, args.episodes, True)[0]) for _ in range(3)]
        without, with_ = max(r[0] for r in rounds), max(r[1] for r in rounds)
        size = snapshot_bytes(task)
        print(f"| {task} | {without:,.0f} | {with_:,.0f} | {with_ / without:.2f} | {snapshot_time(task) * 1e6:.0f} us | {size / 1024:.1f} kB | "
              f"{size * 1000 / 2**20:.1f} MB | {restore_time(task) * 1e6:.0f} us |")


if __name__ == "__main__":
    main()
