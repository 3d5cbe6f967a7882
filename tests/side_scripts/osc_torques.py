"""robosuite 1.5.2's own OSC_POSE torques at recorded (state, action) pairs of a file (side environment).

For each demo asked for: robosuite's env from the file's env_info, reset to the demo's model_file as robosuite's
playback does (so the controller's null-space target is robosuite's deterministic init_qpos). Then for every step
up to the last one asked for, in order (the gripper's ramp carries over from step to step as in an episode): the
recorded state set, and substep 0 of robosuite's env.step with lite_physics: sim.step1(), then
env._pre_action(action, policy_step=True), which runs robot.control -> composite controller update_state,
set_goal(action) and run_controller, clips to the actuators' ctrl ranges and writes data.ctrl.

Prints one JSON line: {"pairs": [{"demo", "step", "ctrl" (arm, clipped as written), "torques" (the arm
controller's output before clipping), "gripper_ctrl", "goal_pos", "goal_ori"}], "numba": bool}.

Usage: python osc_torques.py FILE.hdf5 PAIRS.json   (PAIRS.json: [["demo_1", 0], ["demo_1", 7], ...])
"""

import json
import sys
from collections import defaultdict

import h5py
import numpy as np
import robosuite.macros as macros
from osc_common import demo_names, env_from_file, reset_to_model_file, set_state


def torques(path: str, pairs: list[tuple[str, int]]) -> list[dict]:
    wanted: dict[str, set[int]] = defaultdict(set)
    for demo, step in pairs:
        wanted[demo].add(int(step))
    out = []
    with h5py.File(path, "r") as f:
        env = env_from_file(f)
        for demo in (name for name in demo_names(f) if name in wanted):
            group = f[f"data/{demo}"]
            states, actions = group["states"][()], group["actions"][()]
            reset_to_model_file(env, group.attrs["model_file"])
            robot = env.robots[0]  # env.reset() builds the robot, reset_from_xml_string its controllers, anew
            controller = robot.part_controllers["right"]
            arm = robot._ref_actuators_indexes_dict["right"]
            hand = robot._ref_actuators_indexes_dict["right_gripper"]
            for step in range(max(wanted[demo]) + 1):
                set_state(env, states[step])
                env.sim.step1()
                env._pre_action(actions[step], policy_step=True)
                if step in wanted[demo]:
                    out.append({
                        "demo": demo, "step": step,
                        "ctrl": env.sim.data.ctrl[arm].tolist(),
                        "torques": np.asarray(controller.torques, dtype=float).tolist(),
                        "gripper_ctrl": env.sim.data.ctrl[hand].tolist(),
                        "goal_pos": np.asarray(controller.goal_pos, dtype=float).tolist(),
                        "goal_ori": np.asarray(controller.goal_ori, dtype=float).reshape(-1).tolist(),
                    })
        env.close()
    return out


def main(path: str, pairs_path: str) -> None:
    with open(pairs_path) as handle:
        pairs = [(str(demo), int(step)) for demo, step in json.load(handle)]
    print(json.dumps({"pairs": torques(path, pairs), "numba": bool(macros.ENABLE_NUMBA)}))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
