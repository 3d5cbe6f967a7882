"""Policy transfer both ways with OSC-mode actions: robomimic BC evaluated in robosuite's Lift and in mjteleop's Lift.

1. Trained on mjteleop data: ``--demos`` scripted-expert Lift demos recorded with ``mjteleop lift --controller osc``.
2. Trained on robosuite data: as many Lift demos recorded by robosuite 1.5.2 itself (tests/side_scripts/osc_record.py:
   its DataCollectionWrapper and gather_demonstrations_as_hdf5, a scripted policy with seeded noise), turned into a
   robomimic dataset by robomimic's own convert_robosuite.py and dataset_states_to_obs.py.
Each is trained with robomimic 0.3.0's train.py (BC, low-dim, the config of bench_bc_robomimic.py) in the ROBOSUITE
side environment, whose rollouts after the last epoch run the policy in robosuite's own Lift; the saved checkpoint
then runs in mjteleop's Lift as ``mjteleop lift --device none --policy robomimic:CKPT --controller osc`` runs it (the
same policy device and environment, in the ROBOMIMIC side environment with this checkout on PYTHONPATH), under
robomimic's rollout rules: the same horizon, success on the first successful step.
Prints one table: each policy's success rate in both simulators, side by side.

Run: python benchmarks/bench_bc_transfer.py [--demos 200] [--epochs 100] [--rollouts 50] [--out DIR]
(CPU only; hours on a shared 2-core machine with the defaults; --demos 50 --epochs 20 --rollouts 20 for a quick look).
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from bench_bc_robomimic import ROLLOUT, bc_config  # noqa: E402  benchmarks/, beside this script
from side_env import ROBOMIMIC, ROBOSUITE  # noqa: E402
from table import print_table  # noqa: E402

SIDE_SCRIPTS = ROOT / "tests" / "side_scripts"
SIDE_ENV = {"MUJOCO_GL": "egl", "PATH": "/usr/bin:/bin", "OMP_NUM_THREADS": "2"}
EVALUATION_SEED = 100000  # first seed of the evaluation episodes in our scene (training demos use seeds from 0)

# What `mjteleop lift --device none --policy robomimic:CKPT --controller osc --episodes N` runs (the same policy device,
# environment and action conversion), with robomimic's rollout rules: at most HORIZON steps, success on the first
# successful step (the CLI runs 1000-step episodes and ends one once success has held 10 more steps).
EVALUATE = r"""
import json, sys
import numpy as np
from mjteleop.devices.policy import make_policy
from mjteleop.env import TeleopEnv
spec, episodes, horizon, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
env = TeleopEnv("lift", controller="osc")
device = make_policy(spec, task="lift", seed=seed)
action, successes, lengths = np.zeros(7), 0, []
for k in range(episodes):
    obs = env.reset(seed + k)
    device.reset()
    for step in range(1, horizon + 1):
        env.command_action(device.read(obs), action)
        obs = env.step(action)
        if env.success():
            successes += 1
            break
    lengths.append(step)
    print(f"episode {k}: {'success' if env.success() else 'failure'} in {step} steps", flush=True)
print(json.dumps({"success_rate": successes / episodes, "mean_length": float(np.mean(lengths))}))
"""


def _run(command: list[str], log: Path, env: dict[str, str] | None = None, cwd: Path | None = None,
         timeout: float = 6 * 3600) -> str:
    """Run a command, keep its output in ``log``, stop the benchmark with the log's tail if it fails."""
    proc = subprocess.run(command, capture_output=True, text=True, env=env, cwd=cwd, timeout=timeout, check=False)
    log.write_text(proc.stdout + proc.stderr)
    if proc.returncode != 0:
        sys.exit(f"{' '.join(command[:3])} ... failed (exit {proc.returncode}); log {log}:\n{proc.stderr[-2000:]}")
    return proc.stdout


def record_ours(folder: Path, demos: int, reuse: bool) -> Path:
    """Scripted-expert Lift demos through the real command line in OSC mode."""
    path = folder / "ours.hdf5"
    if reuse and path.exists():
        return path
    _run([sys.executable, "-m", "mjteleop", "lift", "--device", "scripted", "--controller", "osc", "--render", "none",
          "--max-fr", "0", "--episodes", str(demos), "--out", str(path), "--overwrite"], folder / "record_ours.log",
         env={**os.environ, "MUJOCO_GL": "egl"})
    return path


def record_robosuite(folder: Path, demos: int, site: Path, reuse: bool) -> Path:
    """Lift demos recorded by robosuite itself, then robomimic's conversion and low-dim observations."""
    raw = folder / "robosuite_raw"
    if reuse and (raw / "low_dim.hdf5").exists():
        return raw / "low_dim.hdf5"
    shutil.rmtree(raw, ignore_errors=True)
    raw.mkdir()
    python = str(ROBOSUITE.python())
    _run([python, str(SIDE_SCRIPTS / "osc_record.py"), str(raw), str(demos), "1"], folder / "record_robosuite.log",
         env=SIDE_ENV, cwd=folder)
    _run([python, str(site / "robomimic" / "scripts" / "conversion" / "convert_robosuite.py"), "--dataset",
          str(raw / "demo.hdf5")], folder / "convert.log", env=SIDE_ENV, cwd=folder)
    _run([python, str(site / "robomimic" / "scripts" / "dataset_states_to_obs.py"), "--dataset", str(raw / "demo.hdf5"),
          "--output_name", "low_dim.hdf5", "--done_mode", "2"], folder / "states_to_obs.log", env=SIDE_ENV, cwd=folder)
    return raw / "low_dim.hdf5"


def train(folder: Path, data: Path, args: argparse.Namespace, site: Path) -> tuple[float, Path, float]:
    """robomimic's train.py with rollouts in robosuite's Lift after the last epoch; (success rate, checkpoint, s)."""
    config_path = bc_config(folder, args.epochs, args.steps_per_epoch, args.rollouts, args.horizon,
                            [int(n) for n in args.layers.split(",")])
    config = json.loads(config_path.read_text())
    config["experiment"]["save"] = {"enabled": True, "every_n_epochs": args.epochs, "epochs": [],
                                    "on_best_validation": False, "on_best_rollout_return": False,
                                    "on_best_rollout_success_rate": False}
    config_path.write_text(json.dumps(config, indent=1))
    shutil.rmtree(folder / "bc", ignore_errors=True)  # robomimic asks on stdin before reusing its output folder
    start = time.perf_counter()
    out = _run([str(ROBOSUITE.python()), str(site / "robomimic" / "scripts" / "train.py"), "--config", str(config_path),
                "--dataset", str(data)], folder / "train.log", env=SIDE_ENV, cwd=folder)
    seconds = time.perf_counter() - start
    found = ROLLOUT.findall(out)
    if not found:
        sys.exit(f"no rollout results in {folder / 'train.log'}")
    checkpoints = sorted(glob.glob(str(folder / "bc" / "**" / f"model_epoch_{args.epochs}*.pth"), recursive=True))
    if not checkpoints:
        sys.exit(f"train.py saved no checkpoint under {folder / 'bc'}")
    return float(json.loads(found[-1][2])["Success_Rate"]), Path(checkpoints[-1]), seconds


def evaluate_here(folder: Path, checkpoint: Path, args: argparse.Namespace) -> float:
    """The checkpoint in mjteleop's Lift (OSC mode): the success rate within the horizon."""
    env = {**SIDE_ENV, "PYTHONPATH": str(ROOT)}
    out = _run([str(ROBOMIMIC.python()), "-c", EVALUATE, f"robomimic:{checkpoint}", str(args.rollouts), str(args.horizon),
                str(EVALUATION_SEED)], folder / "evaluate.log", env=env, cwd=folder)
    return float(json.loads(out.strip().splitlines()[-1])["success_rate"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=int, default=200, help="demos per training set")
    parser.add_argument("--epochs", type=int, default=100)
    parser.add_argument("--steps-per-epoch", type=int, default=100, help="gradient steps per epoch (batch 100)")
    parser.add_argument("--rollouts", type=int, default=50, help="evaluation episodes in each simulator")
    parser.add_argument("--layers", default="256,256", help="MLP hidden sizes (robomimic's default is 1024,1024)")
    parser.add_argument("--horizon", type=int, default=200, help="evaluation horizon in control steps")
    parser.add_argument("--only", choices=("ours", "robosuite"), default=None, help="one training set only")
    parser.add_argument("--out", type=Path, default=None, help="keep data, configs, checkpoints and logs here")
    parser.add_argument("--reuse", action="store_true", help="train on the data an earlier run left in --out")
    args = parser.parse_args()

    root = args.out or Path(tempfile.mkdtemp(prefix="bench-transfer-"))
    root.mkdir(parents=True, exist_ok=True)
    site = Path(ROBOSUITE.run(["-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip())
    rows = []
    for source in ("ours", "robosuite"):
        if args.only not in (None, source):
            continue
        folder = root / source
        folder.mkdir(exist_ok=True)
        start = time.perf_counter()
        if source == "ours":
            data = record_ours(folder, args.demos, args.reuse)
        else:
            data = record_robosuite(folder, args.demos, site, args.reuse)
        record_s = time.perf_counter() - start
        in_robosuite, checkpoint, train_s = train(folder, data, args, site)
        here = evaluate_here(folder, checkpoint, args)
        own, other = (here, in_robosuite) if source == "ours" else (in_robosuite, here)
        label = "mjteleop OSC demos" if source == "ours" else "robosuite-made demos"
        rows += [
            (f"{label}: success in robosuite's Lift", f"{in_robosuite:.2f}",
             "own simulator" if source == "robosuite" else "other simulator"),
            (f"{label}: success in mjteleop's Lift (osc)", f"{here:.2f}",
             "own simulator" if source == "ours" else "other simulator"),
            (f"{label}: other minus own", f"{(other - own) * 100:+.0f} pts",
             f"{args.demos} demos {'reused' if args.reuse else 'recorded'} in {record_s:.0f} s, "
             f"trained + robosuite rollouts {train_s:.0f} s"),
        ]
    print_table("robomimic BC transfer, OSC_POSE actions (Lift)", rows)
    print(f"(BC MLP {args.layers}, {args.epochs} epochs x {args.steps_per_epoch} steps, batch 100; {args.rollouts} "
          f"episodes of horizon {args.horizon} per simulator)")
    print(f"(data, configs, checkpoints and logs in {root})")


if __name__ == "__main__":
    main()
