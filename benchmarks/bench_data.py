"""Demonstration benchmark: recording overhead, camera images against the 20 Hz budget, replay speed.

Run: MUJOCO_GL=egl python benchmarks/bench_data.py [--episodes N] [--repeats R]. Prints one table. For scale:
robosuite 1.5.2 replays 1000 Lift actions in about 5.7 s on this 2-core machine.
"""

from __future__ import annotations

import argparse
import io
import os
import statistics
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

from mjteleop.data.export_images import export_images
from mjteleop.data.images import CameraRenderer
from mjteleop.data.recorder import HDF5Recorder
from mjteleop.data.replay import Replayer
from mjteleop.devices.scripted import ScriptedExpert
from mjteleop.env import TeleopEnv
from mjteleop.session import Session
from table import print_table  # benchmarks/table.py, beside this script

CAMERAS = ("agentview", "robot0_eye_in_hand")
ROBOSUITE_REPLAY_1000 = 5.7  # s


def session(folder: Path, name: str, episodes: int, max_fr: float = 0.0, record: bool = True,
            cameras: tuple[str, ...] = (), pos_sensitivity: float = 1.0) -> dict:
    """Run scripted Lift episodes; returns steps/s, the append times and the session's status."""
    env = TeleopEnv("lift")
    recorder = None
    appends: list[float] = []
    if record:
        recorder = HDF5Recorder(folder / f"{name}.hdf5", env, device="scripted", keep_failed=True, overwrite=True,
                                cameras=cameras, image_size=84)
        end = recorder.end

        def timed_end(result):
            start = time.perf_counter()
            kept = end(result)
            appends.append(time.perf_counter() - start)
            return kept

        recorder.end = timed_end
    device = ScriptedExpert("lift", seed=0, pos_sensitivity=pos_sensitivity)
    loop = Session(env, device, max_fr=max_fr, recorder=recorder, log=io.StringIO())
    start = time.perf_counter()
    results = loop.run(episodes, seed=0)
    wall = time.perf_counter() - start
    if recorder is not None:
        recorder.close()
    steps = sum(r.steps for r in results)
    return {"steps": steps, "rate": steps / wall, "appends": appends, "status": loop.status, "results": results}


def render_ms(size: int, repeats: int = 100) -> float:
    """Median ms to render both observation cameras once, mid-episode."""
    env = TeleopEnv("lift")
    env.reset(0)
    device = ScriptedExpert("lift", seed=0)
    for _ in range(20):
        command = device.read(env.obs)
        env.step(np.r_[command.twist, command.gripper])
    renderer = CameraRenderer(env.model, CAMERAS, size, size)
    frames = renderer.frames()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        renderer.render(env.data, frames)
        times.append(time.perf_counter() - start)
    renderer.close()
    return 1e3 * statistics.median(times)


def replay_rate(path: Path, mode: str) -> tuple[float, float]:
    """(steps/s, max divergence) of replaying every demo of ``path`` headless."""
    replayer = Replayer(path, mode=mode, render="none")
    start = time.perf_counter()
    results = replayer.run(log=io.StringIO())
    wall = time.perf_counter() - start
    replayer.close()
    return sum(r.steps for r in results) / wall, max(r.divergence for r in results)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=3, help="runs of each recording mode; the median is shown")
    args = parser.parse_args()
    rows: list[tuple[str, str]] = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        runs: dict[str, list[dict]] = {"bare": [], "low_dim": [], "images": []}
        for _ in range(args.repeats):  # interleaved, so load from other processes hits all alike
            runs["bare"].append(session(folder, "bare", args.episodes, record=False))
            runs["low_dim"].append(session(folder, "low_dim", args.episodes))
            runs["images"].append(session(folder, "images", args.episodes, cameras=CAMERAS))
        bare, low_dim, images = (sorted(runs[k], key=lambda r: r["rate"])[len(runs[k]) // 2] for k in runs)
        rows += [
            ("teleop loop, no --out (steps/s)", f"{bare['rate']:.0f}"),
            ("with --out (steps/s)", f"{low_dim['rate']:.0f}  ({1 - low_dim['rate'] / bare['rate']:.0%} slower)"),
            ("  append of one kept episode (ms, median / max)",
             f"{1e3 * statistics.median(low_dim['appends']):.1f} / {1e3 * max(low_dim['appends']):.1f}"),
            ("  episode length (steps, median)", f"{statistics.median(r.steps for r in low_dim['results']):.0f}"),
            ("with --out --cameras agentview,robot0_eye_in_hand 84 px (steps/s)", f"{images['rate']:.0f}"),
            ("  append with images (ms, median)", f"{1e3 * statistics.median(images['appends']):.1f}"),
            ("render both cameras, 84 px (ms per step)", f"{render_ms(84):.1f}"),
            ("render both cameras, 128 px (ms per step)", f"{render_ms(128):.1f}"),
        ]
        realtime = session(folder, "realtime", 3, max_fr=20.0, cameras=CAMERAS)
        status = realtime["status"]
        factors = [r.steps * 0.05 / r.wall_time for r in realtime["results"]]
        rows += [
            ("at --max-fr 20 with both cameras: loop work per step (ms)", f"{1e3 * status.loop_time:.1f} of 50"),
            ("  real-time factor per episode", ", ".join(f"{f:.2f}" for f in factors)),
            ("  fell behind real time", "yes" if status.behind else "no"),
        ]
        long = session(folder, "long", 1, pos_sensitivity=0.0)  # the arm cannot move: a 1000-step episode
        assert long["steps"] == 1000
        rate, divergence = replay_rate(folder / "long.hdf5", "actions")
        rows += [
            ("action replay (steps/s)", f"{rate:.0f}"),
            ("  1000 Lift actions (s)", f"{1000 / rate:.2f}  (robosuite: {ROBOSUITE_REPLAY_1000} s)"),
            ("  max state divergence", f"{divergence:g}"),
        ]
        rate, divergence = replay_rate(folder / "low_dim.hdf5", "actions")
        rows.append((f"action replay of the {args.episodes} episodes (steps/s, divergence)", f"{rate:.0f}, {divergence:g}"))
        rate, _ = replay_rate(folder / "low_dim.hdf5", "states")
        rows.append(("states playback (steps/s)", f"{rate:.0f}"))
        for workers in (1, 2):
            start = time.perf_counter()
            export_images(folder / "low_dim.hdf5", CAMERAS, 84, workers=workers, progress=False)
            wall = time.perf_counter() - start
            rows.append((f"export-images 2 cameras 84 px, --workers {workers} (steps/s)", f"{low_dim['steps'] / wall:.0f}"))
    print_table("measure", rows)


if __name__ == "__main__":
    main()
