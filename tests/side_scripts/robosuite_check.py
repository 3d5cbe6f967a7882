"""robosuite 1.5.2's view of files recorded by mjteleop (side environment); prints one JSON object.

For each demo: robosuite's env from the file's env_info, reset_from_xml_string(model_file), every recorded
state set; robosuite's observations against the recorded obs (max |diff| per low-dim key) and its
_check_success() at the last state. Then the same states on robosuite's own robosuite.make(env, robots="Panda")
model (no model_file): robot0_eef_pos distance to the recorded one and the success check.

Usage: python robosuite_check.py FILE.hdf5
"""

import json
import sys

import h5py
import numpy as np
import robosuite

ROBOMIMIC_NAMES = {"object": "object-state"}  # robomimic's name for robosuite's concatenated object observation
FLAGS = dict(has_renderer=False, has_offscreen_renderer=False, use_camera_obs=False, ignore_done=True)


def from_model_file(f: h5py.File, demos: list[str]) -> dict:
    env_info = json.loads(f["data"].attrs["env_info"])
    env = robosuite.make(**env_info, **FLAGS)
    worst: dict[str, float] = {}
    success = {}
    for name in demos:
        group = f[f"data/{name}"]
        env.reset()
        env.reset_from_xml_string(env.edit_model_xml(group.attrs["model_file"]))
        env.sim.reset()
        for i, state in enumerate(group["states"][()]):
            env.sim.set_state_from_flattened(state)
            env.sim.forward()
            obs = env._get_observations(force_update=True)
            for key, recorded in group["obs"].items():
                theirs = obs.get(ROBOMIMIC_NAMES.get(key, key))
                if key.endswith("_image") or theirs is None:
                    continue
                diff = float(np.max(np.abs(np.asarray(theirs, dtype=np.float64) - recorded[i])))
                worst[key] = max(worst.get(key, 0.0), diff)
        success[name] = bool(env._check_success())
    env.close()
    missing = sorted(set(f[f"data/{demos[0]}/obs"]) - set(worst) - {k for k in f[f"data/{demos[0]}/obs"] if k.endswith("_image")})
    return {"obs_max_abs_diff": worst, "obs_keys_robosuite_lacks": missing, "success_at_last_state": success}


def on_own_model(f: h5py.File, demos: list[str]) -> dict:
    env = robosuite.make(str(f["data"].attrs["env"]), robots="Panda", **FLAGS)
    env.reset()
    distance = {}
    success = {}
    for name in demos:
        group = f[f"data/{name}"]
        states, eef = group["states"][()], group["obs/robot0_eef_pos"][()]
        gaps = []
        for state, ours in zip(states, eef):
            env.sim.set_state_from_flattened(state)
            env.sim.forward()
            theirs = env._get_observations(force_update=True)["robot0_eef_pos"]
            gaps.append(float(np.linalg.norm(theirs - ours)))
        distance[name] = max(gaps) * 1000.0
        success[name] = bool(env._check_success())
    env.close()
    return {"eef_pos_max_mm": distance, "success_at_last_state": success}


def main(path: str) -> None:
    with h5py.File(path, "r") as f:
        demos = sorted(f["data"], key=lambda n: int(n[5:]))
        recorded_success = {n: bool(f[f"data/{n}"].attrs.get("success", True)) for n in demos}
        report = {"demos": demos, "recorded_success": recorded_success}
        for section, check in (("model_file", from_model_file), ("own_model", on_own_model)):
            try:
                report[section] = check(f, demos)
            except Exception as exc:  # reported to the test, which shows robosuite's own words
                report[section] = {"error": f"{type(exc).__name__}: {exc}"}
    print(json.dumps(report))


if __name__ == "__main__":
    main(sys.argv[1])
