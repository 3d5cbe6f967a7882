"""How far robosuite 1.5.2's OSC_POSE moves the grip site per step for a held action, from the Lift home
(side environment).

Each held action (+1 x, +0.5 x, +1 y, -1 z; gripper -1, open) runs 10 env.step calls from a deterministic reset:
on robosuite.make("Lift", robots="Panda") with its defaults ("own"), and on FILE's first model_file through
robosuite's playback reset (env.reset, reset_from_xml_string, no state set: robosuite's home, "model_file").
Prints one JSON line: {source: {"start_state": [time, qpos, qvel], "actions": {name: {"action": [7],
"mm": [10 per-step distances], "grip": [11 positions, m]}}}}.

Usage: python osc_travel.py [FILE.hdf5]
"""

import sys

import h5py
import numpy as np
import robosuite
from osc_common import FLAGS, demo_names, env_from_file, grip_site

STEPS = 10
HELD = {"x+1": (0, 1.0), "x+0.5": (0, 0.5), "y+1": (1, 1.0), "z-1": (2, -1.0)}
GRIPPER = -1.0


def held_action(axis: int, value: float) -> np.ndarray:
    action = np.zeros(7)
    action[axis] = value
    action[6] = GRIPPER
    return action


def table(env, reset) -> dict:
    """Per held action: reset() (deterministic), then STEPS steps; the start state is the same for every action."""
    out: dict = {"actions": {}}
    for name, (axis, value) in HELD.items():
        reset()
        start = env.sim.get_state().flatten()
        out.setdefault("start_state", start.tolist())
        assert np.array_equal(np.asarray(out["start_state"]), start), "the deterministic reset moved"
        grip = [grip_site(env)]
        action = held_action(axis, value)
        for _ in range(STEPS):
            env.step(action)
            grip.append(grip_site(env))
        points = np.asarray(grip)
        mm = np.linalg.norm(np.diff(points, axis=0), axis=1) * 1000.0
        out["actions"][name] = {"action": action.tolist(), "mm": mm.tolist(), "grip": points.tolist()}
    return out


def own() -> dict:
    env = robosuite.make("Lift", robots="Panda", **FLAGS)

    def reset() -> None:
        env.deterministic_reset = True  # robosuite's own flag: init_qpos exactly, objects where the model has them
        env.reset()

    try:
        return table(env, reset)
    finally:
        env.close()


def from_model_file(path: str) -> dict:
    with h5py.File(path, "r") as f:
        env = env_from_file(f)
        xml = env.edit_model_xml(f[f"data/{demo_names(f)[0]}"].attrs["model_file"])

    def reset() -> None:
        env.reset()
        env.reset_from_xml_string(xml)  # deterministic: robosuite's init_qpos, the controller built there

    try:
        return table(env, reset)
    finally:
        env.close()


def main(args: list[str]) -> None:
    import json

    report = {"own": own()}
    if args:
        report["model_file"] = from_model_file(args[0])
    print(json.dumps(report))


if __name__ == "__main__":
    main(sys.argv[1:])
