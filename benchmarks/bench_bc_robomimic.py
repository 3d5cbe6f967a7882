"""How well our data transfers: robomimic BC trained on scripted Lift demos from mjteleop, evaluated in robosuite's Lift.

Records ``--demos`` scripted-expert Lift demos with ``mjteleop lift --device scripted``, trains robomimic 0.3.0's
BC (low-dim obs, a 256x256 MLP by default to fit CPU time; robomimic's default is 1024x1024) on the file as it is in the ROBOSUITE side environment of tests/side_env.py
(robosuite 1.5.2, mujoco 3.9.0, CPU torch), and lets robomimic's own rollouts (train.py, after the last epoch)
run the policy in robosuite's own Lift, built from the file's env_args. Prints one table with the success rate.

Run: python benchmarks/bench_bc_robomimic.py [--demos 200] [--epochs 100] [--rollouts 50] [--out DIR]
(CPU only; about an hour on this shared 2-core machine with the defaults).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from side_env import ROBOSUITE  # noqa: E402
from table import print_table  # noqa: E402  benchmarks/table.py, beside this script

LOW_DIM = ["robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos", "object"]
ROLLOUT = re.compile(r"Epoch (\d+) Rollouts took .*?with results:\nEnv: (\w+)\n(\{.*?\n\})", re.S)


def record(out: Path, demos: int) -> float:
    """Record scripted Lift demos through the real command line; returns the seconds it took."""
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "mjteleop", "lift", "--device", "scripted", "--render", "none", "--max-fr", "0",
                    "--episodes", str(demos), "--out", str(out), "--overwrite"], check=True, stdout=subprocess.DEVNULL,
                   env={**os.environ, "MUJOCO_GL": "egl"})
    return time.perf_counter() - start


def bc_config(folder: Path, epochs: int, steps_per_epoch: int, rollouts: int, horizon: int, layers: list[int]) -> Path:
    """robomimic's BC with rollouts only after the last epoch (everything not set is robomimic's default)."""
    config = {
        "algo_name": "bc",
        "experiment": {
            "name": "mjteleop_bc_lift", "validate": False, "logging": {"terminal_output_to_txt": False, "log_tb": False},
            "save": {"enabled": False}, "epoch_every_n_steps": steps_per_epoch, "render_video": False,
            "rollout": {"enabled": True, "n": rollouts, "horizon": horizon, "rate": epochs, "warmstart": 0,
                        "terminate_on_success": True},
        },
        "train": {"output_dir": str(folder / "bc"), "num_epochs": epochs, "batch_size": 100, "seq_length": 1,
                  "hdf5_cache_mode": "all", "num_data_workers": 0, "cuda": False, "seed": 1},
        "algo": {"actor_layer_dims": layers},
        "observation": {"modalities": {"obs": {"low_dim": LOW_DIM, "rgb": []}}},
    }
    path = folder / "bc.json"
    path.write_text(json.dumps(config, indent=1))
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=int, default=200)
    parser.add_argument("--epochs", type=int, default=100)
    parser.add_argument("--steps-per-epoch", type=int, default=100, help="gradient steps per epoch (batch 100)")
    parser.add_argument("--rollouts", type=int, default=50, help="robomimic rollout episodes in robosuite's Lift")
    parser.add_argument("--layers", default="256,256", help="MLP hidden sizes (robomimic's default is 1024,1024)")
    parser.add_argument("--horizon", type=int, default=200, help="rollout horizon in control steps")
    parser.add_argument("--out", type=Path, default=None, help="keep the data, config and training log here")
    args = parser.parse_args()

    folder = args.out or Path(tempfile.mkdtemp(prefix="bench-bc-"))
    folder.mkdir(parents=True, exist_ok=True)
    data = folder / "lift.hdf5"
    record_s = record(data, args.demos)
    site = ROBOSUITE.run(["-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip()
    config = bc_config(folder, args.epochs, args.steps_per_epoch, args.rollouts, args.horizon,
                       [int(n) for n in args.layers.split(",")])
    shutil.rmtree(folder / "bc", ignore_errors=True)  # robomimic asks on stdin before reusing its output folder
    start = time.perf_counter()
    proc = ROBOSUITE.run([str(Path(site) / "robomimic" / "scripts" / "train.py"), "--config", str(config),
                          "--dataset", str(data)], timeout=6 * 3600, cwd=folder,
                         env={"MUJOCO_GL": "egl", "PATH": "/usr/bin:/bin", "OMP_NUM_THREADS": "2"})
    train_s = time.perf_counter() - start
    (folder / "train.log").write_text(proc.stdout + proc.stderr)
    found = ROLLOUT.findall(proc.stdout)
    if proc.returncode != 0 or not found:
        sys.exit(f"robomimic train.py failed (exit {proc.returncode}); log in {folder / 'train.log'}:\n{proc.stderr[-2000:]}")
    epoch, env_name, stats = found[-1][0], found[-1][1], json.loads(found[-1][2])
    rows = [
        ("demos recorded (scripted expert)", f"{args.demos} in {record_s:.0f} s"),
        (f"BC training (MLP {args.layers})", f"{epoch} epochs x {args.steps_per_epoch} steps, batch 100, {train_s:.0f} s with rollouts"),
        ("evaluated in", f"robosuite {env_name} (from the file's env_args), {args.rollouts} episodes, horizon {args.horizon}"),
        ("success rate", f"{stats['Success_Rate']:.2f}"),
        ("mean episode length", f"{stats['Horizon']:.1f} steps"),
    ]
    print_table("robomimic BC on mjteleop demos, rollouts in robosuite's Lift", rows)
    print(f"(data, config and log in {folder})")


if __name__ == "__main__":
    main()
