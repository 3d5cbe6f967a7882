"""What the osc_*.py side scripts share: robosuite's env built the way its playback script builds it, and the
grip site's position computed from a state (side environment: robosuite 1.5.2 on mujoco 3.9.0)."""

import json

import h5py
import mujoco
import numpy as np
import robosuite

FLAGS = dict(has_renderer=False, has_offscreen_renderer=False, use_camera_obs=False, ignore_done=True,
             reward_shaping=True, control_freq=20)  # robosuite's playback script's, without its viewer
GRIP_SITE = "gripper0_right_grip_site"


def env_from_file(f: h5py.File):
    """robosuite.make(**env_info) as robosuite's playback script calls it (no on-screen viewer)."""
    return robosuite.make(**json.loads(f["data"].attrs["env_info"]), **FLAGS)


def reset_to_model_file(env, model_file: str) -> None:
    """robosuite's playback reset: env.reset(), reset_from_xml_string(edit_model_xml(model_file)), sim.reset()."""
    env.reset()
    env.reset_from_xml_string(env.edit_model_xml(model_file))
    env.sim.reset()


def set_state(env, state: np.ndarray) -> None:
    """The flattened [time, qpos, qvel] state, then sim.forward(), as the playback script does."""
    env.sim.set_state_from_flattened(state)
    env.sim.forward()


def grip_site(env) -> list[float]:
    """The grip site's world position for the sim's current qpos, from mj_kinematics on a scratch MjData: after
    env.step, data.site_xpos still holds the poses of the last substep's start; the scratch copy changes nothing."""
    model = env.sim.model._model
    scratch = mujoco.MjData(model)
    scratch.qpos[:] = env.sim.data.qpos
    mujoco.mj_kinematics(model, scratch)
    return [float(x) for x in scratch.site_xpos[env.sim.model.site_name2id(GRIP_SITE)]]


def demo_names(f: h5py.File) -> list[str]:
    """demo_1, demo_2, ... in numeric order."""
    return sorted(f["data"], key=lambda name: int(name.split("_")[-1]))
