"""Run in the LeRobot side environment: a checkpoint of `lerobot-train`, loaded with LeRobot's API, drives mjteleop/Lift-v0.

``python lerobot_policy.py CHECKPOINT REPO_ID ROOT SEED EPISODES STEPS OUT.json`` loads the policy and its processors
the way ``lerobot-eval`` does, compares the env's first observation after ``reset(seed=SEED)`` with frame 0 of the
dataset (the export of a demo recorded with that seed), then runs EPISODES episodes of at most STEPS steps through
LeRobot's own ``preprocess_observation`` and ``select_action`` with the env's observations as they are.
"""

from __future__ import annotations

import json
import sys

import gymnasium
import numpy as np
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.envs.utils import preprocess_observation
from lerobot.policies.act.modeling_act import ACTPolicy
from lerobot.policies.factory import make_pre_post_processors


def main(checkpoint: str, repo_id: str, root: str, seed: str, episodes: str, steps: str, out: str) -> None:
    policy = ACTPolicy.from_pretrained(checkpoint)
    policy.eval()
    preprocessor, postprocessor = make_pre_post_processors(policy.config, pretrained_path=checkpoint)
    env = gymnasium.make("mjteleop.gym:mjteleop/Lift-v0", obs_type="lerobot", cameras=("agentview",))
    frame = LeRobotDataset(repo_id, root=root, video_backend="pyav")[0]
    obs, _ = env.reset(seed=int(seed))
    state_error = float(np.abs(obs["agent_pos"] - frame["observation.state"].numpy().astype(np.float64)).max())
    decoded = (frame["observation.images.agentview"].permute(1, 2, 0).numpy() * 255).round()
    image_error = float(np.abs(obs["pixels"]["agentview"].astype(float) - decoded).mean())
    batch = preprocess_observation(obs)
    lengths, successes, actions = [], [], []
    for episode in range(int(episodes)):
        policy.reset()
        obs, info = env.reset(seed=int(seed) + episode)
        for step in range(1, int(steps) + 1):
            observation = preprocessor(preprocess_observation(obs))
            with torch.inference_mode():
                action = postprocessor(policy.select_action(observation))
            action = action.numpy()[0]
            actions.append(action.tolist())
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        lengths.append(step)
        successes.append(bool(info["is_success"]))
    env.close()
    with open(out, "w") as handle:
        json.dump({
            "state_error": state_error, "image_error": image_error, "batch_keys": sorted(batch),
            "input_features": sorted(policy.config.input_features), "parameters": sum(p.numel() for p in policy.parameters()),
            "lengths": lengths, "successes": successes, "action_dtype": str(env.action_space.dtype),
            "actions_finite": bool(np.isfinite(actions).all()), "action_std": float(np.std(actions, axis=0).mean()),
            "task": env.unwrapped.task, "render_mode": env.unwrapped.render_mode,
        }, handle)


if __name__ == "__main__":
    main(*sys.argv[1:])
