"""A robomimic BC checkpoint, trained on our own recorded file, runs in our scenes through --policy robomimic:...

robomimic 0.3.0 and a CPU torch live in a side environment next to mjteleop's own dependencies
(tests/side_env.py: ROBOMIMIC); the checkout runs there from PYTHONPATH, so no robosuite is involved.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import pytest
from data_files import record
from side_env import ROBOMIMIC

from mjteleop.cli import main

CHECKOUT = Path(__file__).resolve().parent.parent
OBS_KEYS = ["robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos", "object"]

# robomimic's own training pieces, as its train script uses them: config, dataset, BC, epochs, save_model.
TRAIN = r"""
import json, sys
import numpy as np
import torch
from torch.utils.data import DataLoader
from robomimic.config import config_factory
from robomimic.algo import algo_factory
import robomimic.utils.obs_utils as ObsUtils
import robomimic.utils.file_utils as FileUtils
import robomimic.utils.train_utils as TrainUtils

data, ckpt, keys = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
torch.manual_seed(0)
config = config_factory("bc")
with config.values_unlocked():
    config.train.data = data
    config.train.cuda = False
    config.train.batch_size = 64
    config.train.num_epochs = 4
    config.train.seq_length = 1
    config.train.hdf5_cache_mode = "all"
    config.experiment.validate = False
    config.observation.modalities.obs.low_dim = keys
    config.observation.modalities.obs.rgb = []
    config.algo.actor_layer_dims = (64, 64)
    config.algo.optim_params.policy.learning_rate.initial = 1e-3
ObsUtils.initialize_obs_utils_with_config(config)
env_meta = FileUtils.get_env_metadata_from_dataset(dataset_path=data)
shape_meta = FileUtils.get_shape_metadata_from_dataset(dataset_path=data, all_obs_keys=config.all_obs_keys)
model = algo_factory(config.algo_name, config, obs_key_shapes=shape_meta["all_shapes"], ac_dim=shape_meta["ac_dim"],
                     device=torch.device("cpu"))
trainset, _ = TrainUtils.load_data_for_training(config, obs_keys=shape_meta["all_obs_keys"])
loader = DataLoader(trainset, sampler=trainset.get_dataset_sampler(), batch_size=64, shuffle=True, num_workers=0, drop_last=True)
losses = []
for epoch in range(1, config.train.num_epochs + 1):
    log = TrainUtils.run_epoch(model=model, data_loader=loader, epoch=epoch, num_steps=100)
    losses.append(log["Loss"])
TrainUtils.save_model(model=model, config=config, env_meta=env_meta, shape_meta=shape_meta, ckpt_path=ckpt)
print(json.dumps({"losses": losses, "samples": len(trainset), "env_name": env_meta["env_name"]}))
"""

# Our wrapper against robomimic's own RolloutPolicy on the recorded observations: same actions,
# and closer to the recorded actions than a policy that always outputs their mean.
COMPARE = r"""
import json, sys
import h5py, numpy as np, torch
import robomimic.utils.file_utils as FileUtils
from mjteleop.devices.robomimic_policy import RobomimicPolicy
data, ckpt = sys.argv[1], sys.argv[2]
ours = RobomimicPolicy(ckpt)
theirs, _ = FileUtils.policy_from_checkpoint(ckpt_path=ckpt, device=torch.device("cpu"))
with h5py.File(data) as f:
    demo = f["data/demo_1"]
    obs = {key: demo["obs"][key][()] for key in demo["obs"]}
    actions = demo["actions"][()]
    mean = np.concatenate([f["data"][name]["actions"][()] for name in f["data"]]).mean(axis=0)
ours.reset(); theirs.start_episode()
predicted, difference = [], 0.0
for i in range(len(actions)):
    step = {key: value[i] for key, value in obs.items()}
    a = ours(step)
    difference = max(difference, float(np.abs(a - theirs({k: step[k] for k in ours.keys})).max()))
    predicted.append(a)
mse = float(((np.array(predicted) - actions) ** 2).mean())
print(json.dumps({"difference": difference, "mse": mse, "mean_mse": float(((actions - mean) ** 2).mean())}))
"""


def test_a_bc_checkpoint_trained_on_our_file_runs_two_episodes_through_the_cli(tmp_path):
    data = tmp_path / "lift.hdf5"
    assert record(data, episodes=10, seed=0) == 0
    python = str(ROBOMIMIC.python())  # built once, cached (torch 2.13.0 CPU, robomimic 0.3.0 --no-deps, stubs)
    env = {**os.environ, "PYTHONPATH": str(CHECKOUT), "MUJOCO_GL": "egl"}
    ckpt = tmp_path / "bc.pth"
    train = ROBOMIMIC.run(["-c", TRAIN, str(data), str(ckpt), json.dumps(OBS_KEYS)], env=env, cwd=tmp_path, timeout=600)
    assert train.returncode == 0, train.stderr[-3000:]
    trained = json.loads(train.stdout.strip().splitlines()[-1])
    print(f"robomimic BC: {trained['samples']} samples, loss per epoch {[round(x, 3) for x in trained['losses']]}")
    assert trained["env_name"] == "Lift" and trained["samples"] > 300
    assert trained["losses"][-1] < trained["losses"][0]  # it learned something from our file
    compare = ROBOMIMIC.run(["-c", COMPARE, str(data), str(ckpt)], env=env, cwd=tmp_path, timeout=300)
    assert compare.returncode == 0, compare.stderr[-3000:]
    fit = json.loads(compare.stdout.strip().splitlines()[-1])
    print(f"on demo_1: action MSE {fit['mse']:.4f} vs {fit['mean_mse']:.4f} for the mean action; "
          f"differs from robomimic's own RolloutPolicy by {fit['difference']:g}")
    assert fit["difference"] == 0.0
    assert fit["mse"] < 0.25 * fit["mean_mse"]  # 4 short epochs on 10 demos: a real fit, not yet a solver
    run = ROBOMIMIC.run(["-m", "mjteleop", "lift", "--device", "none", "--policy", f"robomimic:{ckpt}", "--episodes", "2",
                         "--seed", "100"], env=env, cwd=tmp_path, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    episodes = re.findall(r"^episode (\d): (success|failure) in (\d+) steps", run.stdout, re.MULTILINE)
    last = run.stdout.strip().splitlines()[-1]
    print(f"robomimic policy in mjteleop: {episodes}; {last}")
    assert [e[0] for e in episodes] == ["0", "1"]
    assert re.fullmatch(r"2 episodes, success rate \d+%, mean length [\d.]+ steps", last)
    assert "Traceback" not in run.stderr


@pytest.mark.parametrize("make, message", [
    (lambda p: p / "missing.pth", "no such checkpoint file"),
    (lambda p: (p / "bad.pth").write_bytes(b"not a checkpoint") and p / "bad.pth", "robomimic"),
])
def test_a_bad_robomimic_checkpoint_is_one_line_exit_2(make, message, tmp_path, capsys):
    path = make(tmp_path)
    assert main(["lift", "--device", "none", "--policy", f"robomimic:{path}", "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err
