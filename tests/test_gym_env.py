"""The Gymnasium environments: Gymnasium's own checker, exact replay of a recorded demo, random steps."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from importlib.metadata import entry_points

import gymnasium
import h5py
import mujoco
import numpy as np
import pytest
from data_files import record

import mjteleop.gym  # noqa: F401  registers mjteleop/Lift-v0 and mjteleop/Stack-v0
from mjteleop.data.export_lerobot import STATE_KEYS
from mjteleop.data.layout import STATE_FLAGS
from mjteleop.env import TeleopEnv
from mjteleop.gym.env import GymEnvError

CHECK_ENV = """
import warnings, gymnasium, mjteleop.gym
from gymnasium.utils.env_checker import check_env
for name, kwargs in (("Lift-v0", {}), ("Stack-v0", {}), ("Lift-v0", {"obs_type": "lerobot", "cameras": ("agentview",)})):
    env = gymnasium.make("mjteleop/" + name, **kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    others = {str(w.message) for w in caught if "infinity" not in str(w.message)}
    print(name, "passed", len(caught), "warnings, others:", sorted(others))
"""
# 2 forked workers (Python 3.11's default start method on Linux), a camera each, 50 steps; MUJOCO_GL is left unset
ASYNC_CAMERAS = """
import multiprocessing, time, numpy as np, gymnasium
start = time.monotonic()
envs = gymnasium.make_vec("mjteleop.gym:mjteleop/Lift-v0", num_envs=2, vectorization_mode="async", cameras=("agentview",))
print("start method", multiprocessing.get_start_method(), flush=True)  # the default: no context asked for
print("workers", *[p.pid for p in envs.processes], flush=True)
envs.action_space.seed(0)
obs, _ = envs.reset(seed=[0, 1])
first = obs["agentview_image"].copy()
for _ in range(50):
    obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
images = obs["agentview_image"]
print("shape", *images.shape)
print("std", *[round(float(i.std()), 1) for i in images])
print("changed", *[int(np.abs(a.astype(int) - b).max()) for a, b in zip(images, first)])
print("differ", int(np.abs(first[0].astype(int) - first[1]).max()))  # two seeds: two cube placements
envs.close()
print("seconds", round(time.monotonic() - start, 1))
"""
# the parent renders a camera first, then forks: the workers refuse with a clear error instead of hanging
FORK_AFTER_RENDER = """
import gymnasium
env = gymnasium.make("mjteleop.gym:mjteleop/Lift-v0", cameras=("agentview",))
env.reset(seed=0)
envs = gymnasium.make_vec("mjteleop.gym:mjteleop/Lift-v0", num_envs=1, vectorization_mode="async", cameras=("agentview",))
try:
    envs.reset(seed=0)
except Exception as exc:
    print(type(exc).__name__, exc)
envs.close(terminate=True)
"""


def _headless_env() -> dict[str, str]:
    """This environment without a display and without MUJOCO_GL (mjteleop.gym chooses EGL itself)."""
    return {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY")}


def _alive(pid: int) -> bool:
    """Whether ``pid`` is a live process (not gone, not a zombie)."""
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_importing_registers_both_ids_without_loading_mujoco():
    code = "import sys, gymnasium, mjteleop.gym; print(sorted(k for k in gymnasium.registry if k.startswith('mjteleop/')), 'mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60).stdout
    assert out.split("]")[0] + "]" == "['mjteleop/Lift-v0', 'mjteleop/Stack-v0']"
    assert out.strip().endswith("False")
    (plugin,) = [ep for ep in entry_points(group="gymnasium.envs") if ep.name == "mjteleop"]
    assert plugin.value == "mjteleop.gym:register_envs"
    plugin.load()()  # what a plugin loader does: registering again is harmless
    assert gymnasium.spec("mjteleop/Lift-v0").max_episode_steps == 1000


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="the human render mode needs an X server: apt-get install xvfb")
def test_gymnasium_check_env_passes_for_both_envs_with_every_render_mode():
    """check_env makes each env again with render_mode "human" (the viewer) and "rgb_array"."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY")}
    proc = subprocess.run(["xvfb-run", "-a", sys.executable, "-c", CHECK_ENV], capture_output=True, text=True,
                          timeout=300, env=env, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = proc.stdout.strip().splitlines()
    print(*lines, sep="\n")
    assert [line.split(" warnings")[0].rsplit(" ", 1)[0] for line in lines] == ["Lift-v0 passed", "Stack-v0 passed", "Lift-v0 passed"]
    assert all(line.endswith("others: []") for line in lines), lines


def test_human_render_mode_without_a_display_names_the_gymnasium_ways_out():
    code = ("import gymnasium\nenv = gymnasium.make('mjteleop.gym:mjteleop/Lift-v0', render_mode='human')\n"
            "try:\n    env.reset(seed=0)\nexcept Exception as exc:\n    print(type(exc).__name__, exc)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=_headless_env(), check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    print(proc.stdout)
    assert proc.stdout.startswith("NoDisplayError no display for the viewer window (")
    assert proc.stdout.strip().endswith('use render_mode="rgb_array", or run under xvfb-run')
    assert "--render" not in proc.stdout


def test_async_vector_env_with_a_camera_runs_forked_workers_and_leaves_no_process():
    proc = subprocess.run([sys.executable, "-c", ASYNC_CAMERAS], capture_output=True, text=True, timeout=300,
                          env=_headless_env(), check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    print(proc.stdout)
    lines = dict(line.split(" ", 1) for line in proc.stdout.strip().splitlines())
    assert lines["start"] == "method fork"
    assert lines["shape"] == "2 84 84 3"
    assert min(float(v) for v in lines["std"].split()) > 10  # rendered scenes, not black frames
    assert min(int(v) for v in lines["changed"].split()) > 30  # 50 random steps move the arm in each image
    assert int(lines["differ"]) > 30
    workers = [int(pid) for pid in lines["workers"].split()]
    assert len(workers) == 2 and not any(_alive(pid) for pid in workers), workers
    assert float(lines["seconds"]) < 300


def test_forking_after_the_parent_rendered_a_camera_is_a_clear_error_not_a_hang():
    proc = subprocess.run([sys.executable, "-c", FORK_AFTER_RENDER], capture_output=True, text=True, timeout=300,
                          env=_headless_env(), check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    print(proc.stdout)
    assert proc.stdout.startswith("ForkedContextError this process was forked from one that had already rendered")
    assert "vector_kwargs={'context': 'spawn'}" in proc.stdout


def test_recorded_actions_through_gymnasium_make_reach_the_recorded_states_exactly(tmp_path):
    path = tmp_path / "demo.hdf5"
    assert record(path, episodes=1, seed=3) == 0
    with h5py.File(path) as f:
        demo = f["data/demo_1"]
        seed = int(demo.attrs["seed"])
        actions, states, physics = demo["actions"][()], demo["states"][()], demo["physics_state"][()]
        rewards = demo["rewards"][()]
        last_obs = {key: demo["next_obs"][key][()][-1] for key in demo["next_obs"]}
    env = gymnasium.make("mjteleop/Lift-v0")
    raw = env.unwrapped.teleop
    obs, _ = env.reset(seed=seed)
    state = np.zeros(physics.shape[1])
    state_divergence = physics_divergence = 0.0
    for i, action in enumerate(actions):
        state_divergence = max(state_divergence, np.abs(np.concatenate(([raw.data.time], raw.data.qpos, raw.data.qvel)) - states[i]).max())
        mujoco.mj_getState(raw.model, raw.data, state, STATE_FLAGS)
        physics_divergence = max(physics_divergence, np.abs(state - physics[i]).max())
        obs, reward, terminated, truncated, info = env.step(action)
        assert reward == rewards[i]
        assert terminated == (i == len(actions) - 1), i  # the collector ended this demo on held success
    assert state_divergence == 0.0 and physics_divergence == 0.0
    assert sorted(obs) == sorted(last_obs)
    assert max(np.abs(obs[key] - last_obs[key]).max() for key in obs) == 0.0
    assert info["success"] and not truncated
    env.close()


@pytest.mark.parametrize("name, task", [("Lift-v0", "lift"), ("Stack-v0", "stack")])
def test_a_thousand_random_steps_stay_finite_and_match_teleop_env_exactly(name, task):
    """One whole episode of random actions: no NaN, inside the spaces, and TeleopEnv with the same
    seed and actions gives the same observations and rewards bit for bit; truncated at the horizon."""
    env = gymnasium.make(f"mjteleop/{name}")
    twin = TeleopEnv(task)
    env.action_space.seed(7)
    obs, _ = env.reset(seed=7)
    twin.reset(7)
    divergence, ends = 0.0, []
    for step in range(1000):
        action = env.action_space.sample()
        obs, reward, terminated, truncated, _ = env.step(action)
        twin.step(action)
        assert np.isfinite(reward) and all(np.isfinite(value).all() for value in obs.values())
        assert env.observation_space.contains(obs)
        divergence = max(divergence, max(np.abs(obs[key] - twin.obs[key]).max() for key in obs), abs(reward - twin.reward()))
        if terminated or truncated:
            ends.append((step, terminated, truncated))
    assert divergence == 0.0
    assert ends == [(999, False, True)]  # random actions never succeed; the horizon ends the episode
    env.close()


def test_camera_observations_and_rgb_frames_are_rendered_images():
    env = gymnasium.make("mjteleop/Lift-v0", cameras=("agentview",), image_size=64, render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    image = obs["agentview_image"]
    assert image.shape == (64, 64, 3) and image.dtype == np.uint8 and image.std() > 10
    frame = env.render()
    assert frame.shape == (480, 640, 3) and frame.std() > 10
    obs2, *_ = env.step(np.r_[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0])  # the arm rises 5 cm: the image changes
    assert np.abs(obs2["agentview_image"].astype(int) - image).max() > 30
    env.close()


def test_robot_xml_option_puts_another_arm_in_the_scene_and_it_follows_actions():
    torque_arm = os.path.join(os.path.dirname(__file__), "models", "torque_arm.xml")
    env = gymnasium.make("mjteleop/Lift-v0", robot_xml=torque_arm, ee_site="tcp")
    assert env.unwrapped.teleop.robot.name == "torque_arm"
    obs, _ = env.reset(seed=0)
    start = obs["robot0_eef_pos"].copy()
    for _ in range(10):  # 10 steps of 1 cm up
        obs, *_ = env.step(np.r_[0.0, 0.0, 0.2, 0.0, 0.0, 0.0, -1.0])
    for _ in range(20):
        obs, *_ = env.step(np.r_[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0])
    rise_mm = (obs["robot0_eef_pos"][2] - start[2]) * 1e3
    assert abs(rise_mm - 100.0) < 5.0, rise_mm
    env.close()


def test_lerobot_observations_are_the_exported_state_and_the_recorded_images(tmp_path):
    """obs_type="lerobot": agent_pos is export-lerobot's observation.state (same keys, same order), pixels the recorded
    camera images; float32 actions, rgb_array rendering, is_success and the task text, as LeRobot's gym envs have them."""
    path = tmp_path / "demo.hdf5"
    assert record(path, "--cameras", "agentview", episodes=1, seed=3) == 0
    with h5py.File(path) as f:
        demo = f["data/demo_1"]
        seed, actions = int(demo.attrs["seed"]), demo["actions"][()]
        state = np.concatenate([demo["obs"][key][()] for key in STATE_KEYS], axis=1)
        images = demo["obs"]["agentview_image"][()]
    env = gymnasium.make("mjteleop/Lift-v0", obs_type="lerobot", cameras=("agentview",))
    raw = env.unwrapped
    assert raw.render_mode == "rgb_array" and raw.metadata["render_fps"] == 20
    assert raw.task == raw.task_description == "lift the cube"
    assert env.action_space.dtype == np.float32 and env.action_space.shape == (7,)
    assert sorted(env.observation_space) == ["agent_pos", "pixels"] and list(env.observation_space["pixels"]) == ["agentview"]
    obs, info = env.reset(seed=seed)
    assert env.observation_space.contains(obs) and info["is_success"] is False
    state_error, image_error = 0.0, 0
    for i, action in enumerate(actions):
        state_error = max(state_error, np.abs(obs["agent_pos"] - state[i]).max())
        image_error = max(image_error, int(np.abs(obs["pixels"]["agentview"].astype(int) - images[i]).max()))
        obs, reward, terminated, truncated, info = env.step(action)
    print(f"{len(actions)} steps: state error {state_error}, image error {image_error} (of 255)")
    assert state_error == 0.0 and image_error == 0  # the recorded episode, bit for bit
    assert obs["agent_pos"].shape == (49,) and terminated and info["is_success"]
    assert env.render().shape == (480, 640, 3)
    env.close()


def test_obs_type_and_action_dtype_are_checked_and_float32_works_with_robosuite_keys():
    with pytest.raises(GymEnvError, match="unknown obs_type 'pixels'; choose one of: robosuite, lerobot"):
        gymnasium.make("mjteleop/Lift-v0", obs_type="pixels")
    with pytest.raises(GymEnvError, match="action_dtype must be float32 or float64, not int64"):
        gymnasium.make("mjteleop/Lift-v0", action_dtype=np.int64)
    env = gymnasium.make("mjteleop/Lift-v0", action_dtype=np.float32)
    assert env.action_space.dtype == np.float32 and env.unwrapped.render_mode is None
    obs, _ = env.reset(seed=0)
    assert "robot0_eef_pos" in obs and "agent_pos" not in obs
    env.close()


def test_record_video_writes_the_episode_with_the_gym_extra(tmp_path):
    """gymnasium.wrappers.RecordVideo needs moviepy, which the gym extra brings."""
    import imageio.v3 as iio

    env = gymnasium.wrappers.RecordVideo(gymnasium.make("mjteleop/Lift-v0", render_mode="rgb_array"), str(tmp_path / "videos"),
                                         episode_trigger=lambda episode: True, disable_logger=True)
    env.reset(seed=0)
    for _ in range(30):
        env.step(np.r_[0.0, 0.0, 0.5, 0.0, 0.0, 0.0, -1.0])
    env.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    frames = iio.imread(video)
    print(video.name, frames.shape)
    assert frames.shape[1:] == (480, 640, 3) and frames.shape[0] == 31  # the reset frame and one per step
    assert np.abs(frames[-1].astype(int) - frames[0]).max() > 30  # the arm rose 30 x 2.5 cm
