"""export-lerobot benchmark: seconds per 1,000 frames written through LeRobot, without and with one 84 px camera.

Run: MUJOCO_GL=egl python benchmarks/bench_lerobot.py [--episodes N] [--workers W] [--repeats R]. It records scripted Lift
episodes here, then times ``mjteleop export-lerobot`` in the LeRobot side environment of the tests
(tests/side_env.py, built once: LeRobot 0.4.4 on the CPU torch). Prints one table: the best and the
median of R runs (the machine is shared, so single runs vary by 2-3x).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from side_env import LEROBOT  # noqa: E402

from mjteleop.cli import main  # noqa: E402

CASES = (
    ("low-dim only", ()),
    ("agentview 84 px, rendered from the states (video)", ("--cameras", "agentview", "--image-size", "84")),
    ("agentview 84 px, from recorded images (video)", ("--cameras", "agentview", "--image-size", "84")),
)


def export_seconds(source: Path, out: Path, args: tuple[str, ...], workers: int) -> float:
    """Seconds of one export in the side environment, timed inside it after LeRobot is imported."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1"}
    code = (
        "import sys, time; from mjteleop.data.export_lerobot import _lerobot_dataset; _lerobot_dataset(); "
        "from mjteleop.cli import main; t = time.perf_counter(); code = main(sys.argv[1:]); "
        "print(time.perf_counter() - t); sys.exit(code)"
    )
    proc = LEROBOT.run(["-c", code, "export-lerobot", str(source), str(out), *args, "--workers", str(workers)],
                       env=env, timeout=1800)
    if proc.returncode != 0:
        raise SystemExit(proc.stderr[-2000:])
    return float(proc.stdout.strip().splitlines()[-1])


def run(episodes: int, workers: int, repeats: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        low_dim, with_images = folder / "lift.hdf5", folder / "lift_images.hdf5"
        common = ["lift", "--device", "scripted", "--render", "none", "--max-fr", "0", "--episodes", str(episodes),
                  "--seed", "0"]
        assert main([*common, "--out", str(low_dim)]) == 0
        assert main([*common, "--out", str(with_images), "--cameras", "agentview", "--image-size", "84"]) == 0
        import h5py

        with h5py.File(low_dim, "r") as f:
            frames = sum(f["data"][n]["actions"].shape[0] for n in f["data"])
        print(f"{episodes} Lift episodes, {frames} frames, --workers {workers}, LeRobot 0.4.4 (libsvtav1), {repeats} runs\n")
        print("| export | s per 1,000 frames, best | median |")
        print("|---|---|---|")
        for i, (label, args) in enumerate(CASES):
            source = with_images if "recorded" in label else low_dim
            runs = [1000 * export_seconds(source, folder / f"out{i}_{r}", args, workers) / frames for r in range(repeats)]
            print(f"| {label} | {min(runs):.2f} | {statistics.median(runs):.2f} |")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    run(args.episodes, args.workers, args.repeats)
