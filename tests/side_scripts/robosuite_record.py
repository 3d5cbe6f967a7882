"""Records Lift demonstrations with robosuite itself (side environment): its DataCollectionWrapper and its
collect_human_demonstrations gather-to-hdf5 path, driven by a scripted action sequence instead of a device.

Usage: python robosuite_record.py OUT_DIR EPISODES  (writes OUT_DIR/demo.hdf5, robosuite's own file)
"""

import json
import sys
import tempfile

import numpy as np
import robosuite
from robosuite.controllers import load_composite_controller_config
from robosuite.scripts.collect_human_demonstrations import gather_demonstrations_as_hdf5
from robosuite.wrappers import DataCollectionWrapper


def scripted_action(obs: dict, phase: str) -> np.ndarray:
    """A proportional reach-grasp-lift action in robosuite's OSC_POSE delta convention."""
    cube, eef = obs["cube_pos"], obs["robot0_eef_pos"]
    target = {"above": cube + [0, 0, 0.08], "descend": cube, "close": cube, "lift": cube + [0, 0, 0.2]}[phase]
    action = np.zeros(7)
    action[:3] = np.clip((target - eef) * 10.0, -1.0, 1.0) if phase != "lift" else [0, 0, 0.6]
    action[6] = -1.0 if phase in ("above", "descend") else 1.0
    return action


def record(out_dir: str, episodes: int) -> None:
    controller = load_composite_controller_config(controller="BASIC", robot="Panda")
    env_info = {"env_name": "Lift", "robots": "Panda", "controller_configs": controller}
    env = robosuite.make(**env_info, has_renderer=False, has_offscreen_renderer=False, use_camera_obs=False,
                         ignore_done=True, control_freq=20, reward_shaping=True)
    with tempfile.TemporaryDirectory(prefix="robosuite-raw-") as raw:
        _collect(DataCollectionWrapper(env, raw), episodes)
        gather_demonstrations_as_hdf5(raw, out_dir, json.dumps(env_info))


def _collect(env: DataCollectionWrapper, episodes: int) -> None:
    for episode in range(episodes):
        np.random.seed(episode)
        obs = env.reset()
        phase, held, count = "above", -1, 0
        for _ in range(200):
            obs, _, _, _ = env.step(scripted_action(obs, phase))
            count += 1
            gap = np.linalg.norm(obs["cube_pos"] - obs["robot0_eef_pos"])
            if phase == "above" and gap < 0.09 and count > 10:
                phase, count = "descend", 0
            elif phase == "descend" and (gap < 0.01 or count > 30):
                phase, count = "close", 0
            elif phase == "close" and count > 10:
                phase, count = "lift", 0
            if env._check_success():
                held += 1
            if held >= 10:
                break
        print(f"episode {episode}: success {held >= 0}")
    env.close()  # flushes the last episode


if __name__ == "__main__":
    record(sys.argv[1], int(sys.argv[2]))
