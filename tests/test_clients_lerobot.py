"""LeRobot end to end, in its side environment (LeRobot 0.4.4 on the CPU torch): LeRobot's own `lerobot-train`
trains an ACT on an export of scripted Lift demos, the checkpoint loads with LeRobot's API and drives
`mjteleop/Lift-v0` (obs_type="lerobot") through LeRobot's preprocessing, and `lerobot-eval` runs it unmodified."""

from __future__ import annotations

import json
import os
import re
import subprocess
from pathlib import Path

import pytest
from data_files import record
from side_env import LEROBOT

ROOT = Path(__file__).resolve().parent.parent
REPO_ID = "mjteleop/lift_act"
SEED = 11
STEPS = 12  # training steps: a few, ACT at tiny width (ResNet18 backbone from scratch) is ~10 s a step on loaded cores
TINY_ACT = ("--policy.dim_model=64", "--policy.n_heads=2", "--policy.dim_feedforward=128", "--policy.n_encoder_layers=1",
            "--policy.n_decoder_layers=1", "--policy.latent_dim=8", "--policy.chunk_size=10", "--policy.n_action_steps=10")


def _side_env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1", "WANDB_MODE": "disabled"}


def _script(name: str) -> str:
    """A console script of the LeRobot side environment (lerobot-train, lerobot-eval), run as installed."""
    return str(LEROBOT.python().parent / name)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    """4 scripted Lift demos (seeds 11..14) exported with one 84 px camera."""
    folder = tmp_path_factory.mktemp("act")
    assert record(folder / "lift.hdf5", episodes=4, seed=SEED) == 0
    proc = LEROBOT.run(["-m", "mjteleop", "export-lerobot", str(folder / "lift.hdf5"), str(folder / "dataset"), "--repo-id",
                        REPO_ID, "--cameras", "agentview", "--image-size", "84", "--workers", "2"], env=_side_env(), timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return folder / "dataset"


@pytest.fixture(scope="module")
def trained(dataset) -> tuple[Path, list[tuple[int, float]]]:
    """LeRobot's own lerobot-train, offline (no pretrained backbone weights): the checkpoint and the logged losses."""
    out = dataset.parent / "train"
    command = [_script("lerobot-train"), f"--dataset.repo_id={REPO_ID}", f"--dataset.root={dataset}",
               "--dataset.video_backend=pyav", "--policy.type=act", "--policy.device=cpu", "--policy.push_to_hub=false",
               "--policy.pretrained_backbone_weights=null", "--policy.optimizer_lr=1e-4", *TINY_ACT, "--batch_size=4",
               f"--steps={STEPS}", "--log_freq=1", f"--save_freq={STEPS}", "--num_workers=0", "--eval_freq=0",
               "--wandb.enable=false", "--seed=0", f"--output_dir={out}"]
    proc = subprocess.run(command, capture_output=True, text=True, timeout=1800, env=_side_env(), check=False)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-4000:]
    losses = [(int(step), float(loss)) for step, loss in re.findall(r"step:(\d+) .*?loss:([0-9.]+)", log)]
    return out / "checkpoints" / "last" / "pretrained_model", losses


def test_lerobot_train_runs_on_an_export_and_its_loss_falls(trained):
    checkpoint, losses = trained
    print("losses", losses)
    assert [step for step, _ in losses] == list(range(1, STEPS + 1))
    first, last = losses[0][1], min(loss for _, loss in losses[-3:])
    assert last < 0.8 * first, losses
    assert (checkpoint / "model.safetensors").is_file() and (checkpoint / "config.json").is_file()


def test_the_checkpoint_drives_the_lerobot_observations_of_the_gym_env_with_no_glue(trained, dataset, tmp_path):
    checkpoint, _ = trained
    out = tmp_path / "policy.json"
    proc = LEROBOT.run([str(ROOT / "tests" / "lerobot_policy.py"), str(checkpoint), REPO_ID, str(dataset), str(SEED), "3", "20",
                        str(out)], env=_side_env(), timeout=900)
    assert proc.returncode == 0, proc.stderr[-4000:]
    got = json.loads(out.read_text())
    print(got)
    assert got["state_error"] < 1e-6  # the first observation is the exported frame 0 (LeRobot hands it over as float32)
    assert got["image_error"] < 8  # of 255, against LeRobot's decoding of the AV1 video
    assert got["batch_keys"] == got["input_features"] == ["observation.images.agentview", "observation.state"]
    assert got["lengths"] == [20, 20, 20] and len(got["successes"]) == 3
    assert got["actions_finite"] and got["action_std"] > 0  # the policy's actions, not a constant
    assert got["action_dtype"] == "float32" and got["render_mode"] == "rgb_array" and got["task"] == "lift the cube"


def test_lerobot_eval_loads_the_env_from_the_installed_package(trained, tmp_path):
    """lerobot-eval, unmodified: --env.discover_packages_path=mjteleop.gym registers --env.type=mjteleop."""
    checkpoint, _ = trained
    out = tmp_path / "eval"
    command = [_script("lerobot-eval"), f"--policy.path={checkpoint}", "--policy.device=cpu",
               "--env.discover_packages_path=mjteleop.gym", "--env.type=mjteleop", "--env.task=Lift-v0",
               "--env.episode_length=20", "--eval.n_episodes=3", "--eval.batch_size=1", f"--output_dir={out}"]
    proc = subprocess.run(command, capture_output=True, text=True, timeout=1800, env=_side_env(), check=False)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-4000:]
    info = json.loads((out / "eval_info.json").read_text())
    overall = info["overall"]
    print({k: overall[k] for k in ("pc_success", "avg_sum_reward", "n_episodes", "eval_ep_s")})
    assert overall["n_episodes"] == 3 and 0.0 <= overall["pc_success"] <= 100.0
    assert overall["avg_sum_reward"] > 0  # the shaped reward of Lift, summed over 20 steps
    assert len(overall["video_paths"]) == 3 and all(Path(p).stat().st_size > 1000 for p in overall["video_paths"])
