"""ACT trained by LeRobot's own lerobot-train on an export of scripted Lift demos, evaluated by lerobot-eval in mjteleop/Lift-v0.

Records ``--demos`` scripted-expert Lift demos, exports them with ``mjteleop export-lerobot`` (state + one 84 px
agentview camera, AV1 video), trains LeRobot 0.4.4's ACT in the LEROBOT side environment of tests/side_env.py
(CPU torch; offline: the ResNet18 backbone starts from random weights, ``--policy.pretrained_backbone_weights=null``)
for as many steps as fit in ``--minutes`` (measured from a short timing run), then runs the last checkpoint with
``lerobot-eval --env.discover_packages_path=mjteleop.gym --env.type=mjteleop`` over ``--seeds`` episodes (seeds
1000.., lerobot-eval's default start seed). Prints one table: steps, loss, success rate, mean episode length.

Run: python benchmarks/bench_act_lerobot.py [--demos 50] [--minutes 30] [--seeds 20] [--episode-length 300] [--out DIR]
(CPU only; the defaults take about an hour on this shared 2-core machine: 30 min training, then the rollouts).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from side_env import LEROBOT  # noqa: E402
from table import print_table  # noqa: E402  benchmarks/table.py, beside this script

REPO_ID = "mjteleop/bench_act_lift"
LOSS = re.compile(r"step:(\d+) .*?loss:([0-9.]+)")


def side_env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1", "WANDB_MODE": "disabled"}


def record_and_export(folder: Path, demos: int) -> Path:
    """Scripted demos through the real command line, exported by LeRobot's writer in the side environment."""
    subprocess.run([sys.executable, "-m", "mjteleop", "lift", "--device", "scripted", "--render", "none", "--max-fr", "0",
                    "--episodes", str(demos), "--out", str(folder / "lift.hdf5")], check=True, stdout=subprocess.DEVNULL,
                   env={**os.environ, "MUJOCO_GL": "egl"})
    dataset = folder / "dataset"
    proc = LEROBOT.run(["-m", "mjteleop", "export-lerobot", str(folder / "lift.hdf5"), str(dataset), "--repo-id", REPO_ID,
                        "--cameras", "agentview", "--image-size", "84", "--workers", "2"], env=side_env(), timeout=7200)
    if proc.returncode != 0:
        raise SystemExit(proc.stderr[-3000:])
    return dataset


def train(dataset: Path, out: Path, steps: int, batch: int) -> tuple[list[tuple[int, float]], float]:
    """lerobot-train, as installed; returns the logged (step, loss) pairs and the wall seconds."""
    command = [str(LEROBOT.python().parent / "lerobot-train"), f"--dataset.repo_id={REPO_ID}", f"--dataset.root={dataset}",
               "--dataset.video_backend=pyav", "--policy.type=act", "--policy.device=cpu", "--policy.push_to_hub=false",
               "--policy.pretrained_backbone_weights=null", f"--batch_size={batch}", f"--steps={steps}",
               f"--log_freq={max(1, steps // 20)}", f"--save_freq={steps}", "--num_workers=0", "--eval_freq=0",
               "--wandb.enable=false", "--seed=0", f"--output_dir={out}"]
    start = time.perf_counter()
    proc = subprocess.run(command, capture_output=True, text=True, env=side_env(), check=False)
    if proc.returncode != 0:
        raise SystemExit((proc.stdout + proc.stderr)[-3000:])
    return [(int(s), float(v)) for s, v in LOSS.findall(proc.stdout + proc.stderr)], time.perf_counter() - start


def evaluate(checkpoint: Path, out: Path, seeds: int, length: int) -> dict:
    """lerobot-eval, as installed, on mjteleop/Lift-v0 (the env config comes from mjteleop.gym.lerobot)."""
    command = [str(LEROBOT.python().parent / "lerobot-eval"), f"--policy.path={checkpoint}", "--policy.device=cpu",
               "--env.discover_packages_path=mjteleop.gym", "--env.type=mjteleop", "--env.task=Lift-v0",
               f"--env.episode_length={length}", f"--eval.n_episodes={seeds}", "--eval.batch_size=1", f"--output_dir={out}"]
    proc = subprocess.run(command, capture_output=True, text=True, env=side_env(), check=False)
    if proc.returncode != 0:
        raise SystemExit((proc.stdout + proc.stderr)[-3000:])
    return json.loads((out / "eval_info.json").read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--demos", type=int, default=50)
    parser.add_argument("--minutes", type=float, default=30.0, help="training budget; steps are fitted to it")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--episode-length", type=int, default=300, help="steps before an episode is cut (demos take ~35)")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    folder = args.out or Path(tempfile.mkdtemp(prefix="bench_act_"))
    folder.mkdir(parents=True, exist_ok=True)
    dataset = record_and_export(folder, args.demos)
    _, probe = train(dataset, folder / "probe", 5, args.batch)  # start-up plus 5 steps: the pace on this machine
    steps = max(10, int(5 * args.minutes * 60 / probe))
    losses, seconds = train(dataset, folder / "train", steps, args.batch)
    info = evaluate(folder / "train" / "checkpoints" / "last" / "pretrained_model", folder / "eval", args.seeds, args.episode_length)
    episodes = info["per_task"][0]["metrics"]
    rewards = episodes["sum_rewards"]
    print_table(f"ACT (lerobot-train) on {args.demos} scripted Lift demos, lerobot-eval in mjteleop/Lift-v0", [
        ("training steps (batch size)", f"{steps} ({args.batch})", f"{seconds / 60:.0f} min wall, CPU"),
        ("loss: first / last logged", f"{losses[0][1]:.3f} / {losses[-1][1]:.3f}"),
        ("success rate", f"{info['overall']['pc_success']:.0f}%", f"{args.seeds} seeds (1000..), {args.episode_length} steps at most"),
        ("mean sum of shaped reward", f"{sum(rewards) / len(rewards):.1f}"),
        ("eval seconds per episode", f"{info['overall']['eval_ep_s']:.0f}"),
    ])
    print(f"(files in {folder})")


if __name__ == "__main__":
    main()
