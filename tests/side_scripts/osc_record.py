"""Lift demonstrations recorded by robosuite 1.5.2 itself with OSC_POSE actions (side environment): its
DataCollectionWrapper and collect_human_demonstrations.gather_demonstrations_as_hdf5, as robosuite's collection
script uses them, driven by a scripted reach-grasp-lift policy with seeded noise on every action instead of a device.

Writes OUT_DIR/demo.hdf5 in robosuite's collector layout (gather keeps only successful episodes and numbers them in
the order it lists the raw folders) and prints one JSON line: {"demos": {demo name: {"final_grip": [x, y, z] (m, the
grip site after the last action), "steps", "success_at_end", "episode"}}, "episodes": N}.

Usage: python osc_record.py OUT_DIR EPISODES [SEED]
"""

import json
import sys
import tempfile

import h5py
import numpy as np
import robosuite
from osc_common import demo_names, grip_site
from robosuite.controllers import load_composite_controller_config
from robosuite.scripts.collect_human_demonstrations import gather_demonstrations_as_hdf5
from robosuite.wrappers import DataCollectionWrapper

HORIZON = 160
NOISE = 0.1  # std of the gaussian added to every arm action component (then clipped to [-1, 1])
HOLD = 5  # steps the lifted cube stays up before the episode ends


def policy(obs: dict, phase: str, rng: np.random.Generator) -> np.ndarray:
    """Proportional reach, descend, close and lift in OSC_POSE delta units, gripper -1 open / +1 closed."""
    cube, eef = obs["cube_pos"], obs["robot0_eef_pos"]
    target = {"above": cube + [0, 0, 0.08], "descend": cube + [0, 0, 0.005], "close": cube, "lift": cube}[phase]
    action = np.zeros(7)
    action[:3] = (target - eef) * 12.0 if phase != "lift" else [0.0, 0.0, 0.7]
    action[:3] += rng.normal(0.0, NOISE, 3)
    action[3:6] = rng.normal(0.0, NOISE / 4, 3)
    action[:6] = np.clip(action[:6], -1.0, 1.0)
    action[6] = -1.0 if phase in ("above", "descend") else 1.0
    return action


def episode(env: DataCollectionWrapper, rng: np.random.Generator) -> dict:
    obs = env.reset()
    start = env.env.sim.get_state().flatten()  # the state the wrapper's episode starts from: its states[0]
    phase, count, held, steps = "above", 0, 0, 0
    for steps in range(1, HORIZON + 1):
        obs, _, _, _ = env.step(policy(obs, phase, rng))
        count += 1
        gap = np.linalg.norm(obs["cube_pos"] - obs["robot0_eef_pos"])
        if phase == "above" and gap < 0.085 and count > 5:
            phase, count = "descend", 0
        elif phase == "descend" and (gap < 0.012 or count > 30):
            phase, count = "close", 0
        elif phase == "close" and count >= 8:
            phase, count = "lift", 0
        held = held + 1 if env._check_success() else 0
        if held >= HOLD:
            break
    return {"start": start, "final_grip": grip_site(env.env),
            "steps": steps, "success_at_end": bool(env._check_success())}


def record(out_dir: str, episodes: int, seed: int) -> dict:
    controller = load_composite_controller_config(controller="BASIC", robot="Panda")
    env_info = {"env_name": "Lift", "robots": "Panda", "controller_configs": controller}
    env = robosuite.make(**env_info, has_renderer=False, has_offscreen_renderer=False, use_camera_obs=False,
                         ignore_done=True, control_freq=20, reward_shaping=True, seed=seed)
    rng = np.random.default_rng(seed)
    ends = []
    with tempfile.TemporaryDirectory(prefix="robosuite-raw-") as raw:
        wrapped = DataCollectionWrapper(env, raw)
        for number in range(episodes):
            ends.append({**episode(wrapped, rng), "episode": number})
        wrapped.close()  # flushes the last episode
        gather_demonstrations_as_hdf5(raw, out_dir, json.dumps(env_info))
    demos = {}
    with h5py.File(f"{out_dir}/demo.hdf5", "r") as f:
        for name in demo_names(f):
            first = f[f"data/{name}/states"][0]
            match = [e for e in ends if e["start"].shape == first.shape and np.array_equal(e["start"], first)]
            assert len(match) == 1, f"{name}: {len(match)} episodes start at its first state"
            demos[name] = {k: match[0][k] for k in ("final_grip", "steps", "success_at_end", "episode")}
    return {"demos": demos, "episodes": episodes}


if __name__ == "__main__":
    print(json.dumps(record(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]) if len(sys.argv) > 3 else 0)))
