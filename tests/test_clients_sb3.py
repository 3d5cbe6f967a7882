"""stable-baselines3 on mjteleop/Lift-v0, in its side environment (stable-baselines3 beside mjteleop and the CPU
torch): its env checker, with and without the float32 action space, and PPO's learn(2048)."""

from __future__ import annotations

import json
import os
from pathlib import Path

from side_env import SB3

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = """
import json, sys, time, warnings, numpy as np, gymnasium, torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_checker import check_env
torch.set_num_threads(1)  # a small MLP: threads only contend on a shared machine
result = {}
for dtype in ("float64", "float32"):
    env = gymnasium.make("mjteleop.gym:mjteleop/Lift-v0", action_dtype=dtype)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)  # raises on a failed check
    result[dtype] = [str(w.message) for w in caught]
start = time.monotonic()
model = PPO("MultiInputPolicy", env, n_steps=512, batch_size=128, n_epochs=2, seed=0, device="cpu")
model.learn(2048)
obs, _ = env.reset(seed=0)
action, _ = model.predict(obs)
result.update(timesteps=model.num_timesteps, seconds=round(time.monotonic() - start, 1), action_shape=list(action.shape),
              action_dtype=str(action.dtype), inside=bool(env.action_space.contains(np.clip(action, -1, 1).astype(np.float32))))
json.dump(result, open(sys.argv[1], "w"))
"""


def test_check_env_passes_without_a_dtype_warning_for_float32_and_ppo_learns_2048_steps(tmp_path):
    out = tmp_path / "sb3.json"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl"}
    proc = SB3.run(["-c", SCRIPT, str(out)], env=env, timeout=1800)
    assert proc.returncode == 0, proc.stderr[-4000:]
    got = json.loads(out.read_text())
    print(got)
    assert got["float64"] == ["Your action space has dtype float64, we recommend using np.float32 to avoid cast errors."]
    assert got["float32"] == []  # stable-baselines3's checker has nothing to say
    assert got["timesteps"] == 2048
    assert got["action_shape"] == [7] and got["action_dtype"] == "float32" and got["inside"]
