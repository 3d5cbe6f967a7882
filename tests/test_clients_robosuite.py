"""robosuite's and robomimic's own tools, unmodified, on files recorded here with mjteleop's CLI.

They run in the ROBOSUITE side environment (robosuite 1.5.2 on mujoco 3.9.0, robomimic 0.3.0, CPU torch):
robosuite's playback script in its on-screen viewer under Xvfb (states and --use-actions), robosuite's offscreen
renderer on our model_file (tests/side_scripts/robosuite_offscreen.py), robosuite's observations and success check
from our states (tests/side_scripts/robosuite_check.py), robomimic's playback_dataset.py, dataset_states_to_obs.py and train.py (BC with rollouts in robosuite's Lift/Stack).
"""

from __future__ import annotations

import json
import re
import subprocess
import time
from pathlib import Path

import h5py
import imageio.v3 as iio
import numpy as np
import pytest
from data_files import record
from side_env import ROBOSUITE
from test_display_native import xserver  # noqa: F401  (the Xvfb fixture)

SCRIPTS = Path(__file__).parent / "side_scripts"
TASKS = ("lift", "stack")
DEMOS = 2
OBS_TOLERANCE = 1e-5
EEF_TOLERANCE_MM = 2.0
SIDE_ENV = {"MUJOCO_GL": "egl", "PATH": "/usr/bin:/bin"}
PLAYING = "Playing back random episode"


@pytest.fixture(scope="module")
def site() -> Path:
    """The side environment's site-packages, where robosuite's and robomimic's scripts are."""
    proc = ROBOSUITE.run(["-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"])
    return Path(proc.stdout.strip())


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> dict[str, Path]:
    """A folder per task holding demo.hdf5 (robosuite's playback wants that name): scripted expert demos."""
    folders = {}
    for task in TASKS:
        folder = tmp_path_factory.mktemp(task)
        assert record(folder / "demo.hdf5", task=task, episodes=DEMOS) == 0
        folders[task] = folder
    return folders


def _side(args: list[str], cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    proc = ROBOSUITE.run(args, cwd=cwd, env=SIDE_ENV, timeout=timeout)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stdout[-2000:] + proc.stderr[-4000:]
    return proc


def _not_black(pixels: np.ndarray) -> bool:
    """A rendered scene, not a blank or loading screen: contrast and many colours (fewer in an 84 px image)."""
    colours = np.unique(pixels.reshape(-1, 3), axis=0).shape[0]
    return bool(pixels.std() > 20 and colours > min(500, pixels.shape[0] * pixels.shape[1] // 50))


def _red_pixels(pixels: np.ndarray) -> int:
    """Pixels of the red cube (Lift's cube, Stack's cube A: robosuite's red wood, about 0.72, 0.24, 0.28)."""
    r, g, b = (pixels[..., i].astype(int) for i in range(3))
    return int(np.sum((r > 100) & (r > 2 * g) & (r > 2 * b)))


def _playback(site: Path, folder: Path, env: dict[str, str], *extra: str, episodes: int, timeout: float = 600) -> str:
    """Run robosuite's playback script (it loops forever) until it started ``episodes`` + 1 episodes, i.e. played
    ``episodes`` to the end; returns its output."""
    script = site / "robosuite" / "scripts" / "playback_demonstrations_from_hdf5.py"
    log = folder / f"playback{'-'.join(extra)}.log"
    with open(log, "w") as out:
        proc = subprocess.Popen([str(ROBOSUITE.python()), "-u", str(script), "--folder", str(folder), *extra],
                                stdout=out, stderr=subprocess.STDOUT, env=env, cwd=folder)
    end = time.monotonic() + timeout
    try:
        while time.monotonic() < end and proc.poll() is None and log.read_text().count(PLAYING) <= episodes:
            time.sleep(0.25)
        alive = proc.poll() is None
    finally:
        proc.kill()
        proc.wait(timeout=30)
    text = log.read_text()
    assert alive and "Traceback" not in text, text[-4000:]
    assert text.count(PLAYING) > episodes, text[-2000:]
    return text


@pytest.mark.parametrize("task", TASKS)
def test_robosuite_playback_of_states_runs_in_its_viewer(site, recorded, xserver, task):  # noqa: F811
    text = _playback(site, recorded[task], {**xserver, "PATH": "/usr/bin:/bin"}, episodes=DEMOS, timeout=600)
    print(f"{task}: robosuite's states playback played {text.count(PLAYING) - 1} demos in its viewer")


@pytest.mark.parametrize("task", TASKS)
def test_robosuite_renders_our_scene_offscreen(recorded, task):
    """robosuite's own renderer (its camera observations, EGL) on our model_file at recorded states: the scene and the
    red cube in every camera. Offscreen, so nothing waits for a window to draw: the check holds on a loaded machine."""
    folder = recorded[task]
    cameras = ["agentview", "frontview", "robot0_eye_in_hand"]
    proc = _side([str(SCRIPTS / "robosuite_offscreen.py"), str(folder / "demo.hdf5"), *cameras], folder)
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    print(f"{task}: robosuite's offscreen renders of our states (contrast, colours, red cube pixels): {report}")
    assert len(report) == DEMOS * 3 * len(cameras)
    for key, shot in report.items():
        assert shot["std"] > 20, (key, shot)  # a blank or loading frame has no contrast
        if not key.endswith("robot0_eye_in_hand"):  # the wrist camera may look at the table alone, close up
            assert shot["colours"] > 50, (key, shot)
        if key.endswith("agentview"):  # the cube fills 50-150 px there (a few in the far frontview)
            assert shot["red"] >= 20, (key, shot)


@pytest.mark.parametrize("task", TASKS)
def test_robosuite_playback_of_actions_runs_and_diverges_this_much(site, recorded, xserver, task):  # noqa: F811
    text = _playback(site, recorded[task], {**xserver, "PATH": "/usr/bin:/bin"}, "--use-actions", episodes=DEMOS)
    divergence = [float(x) for x in re.findall(r"playback diverged by ([0-9.eE+-]+|nan|inf)", text)]
    print(f"{task}: robosuite's --use-actions divergence (norm of the state error per step): "
          f"{len(divergence)} warnings, max {max(divergence, default=0.0):.2f}, median {np.median(divergence or [0]):.2f}")
    assert all(np.isfinite(divergence))


@pytest.fixture(scope="module")
def robosuite_view(recorded) -> dict[str, dict]:
    """robosuite_check.py's report for each task."""
    reports = {}
    for task, folder in recorded.items():
        proc = _side([str(SCRIPTS / "robosuite_check.py"), str(folder / "demo.hdf5")], folder)
        reports[task] = json.loads(proc.stdout.strip().splitlines()[-1])
    return reports


@pytest.mark.parametrize("task", TASKS)
def test_robosuite_observations_from_our_states_equal_recorded_obs(robosuite_view, task):
    report = robosuite_view[task]["model_file"]
    assert "error" not in report, report["error"]
    print(f"{task}: max |robosuite obs - recorded obs| per key: {report['obs_max_abs_diff']}")
    assert report["obs_keys_robosuite_lacks"] == []
    assert {k: v for k, v in report["obs_max_abs_diff"].items() if not v <= OBS_TOLERANCE} == {}


@pytest.mark.parametrize("task", TASKS)
def test_robosuite_success_check_at_the_last_state_of_every_successful_demo(robosuite_view, task):
    report = robosuite_view[task]
    assert "error" not in report["model_file"], report["model_file"]["error"]
    successful = [name for name, ok in report["recorded_success"].items() if ok]
    assert len(successful) == DEMOS
    assert all(report["model_file"]["success_at_last_state"][name] for name in successful), report["model_file"]
    assert all(report["own_model"]["success_at_last_state"][name] for name in successful), report["own_model"]


def test_our_states_on_robosuites_own_lift_give_our_eef_pos(robosuite_view):
    report = robosuite_view["lift"]["own_model"]
    assert "error" not in report, report["error"]
    print(f"robot0_eef_pos on robosuite.make('Lift', robots='Panda') vs ours, max per demo (mm): {report['eef_pos_max_mm']}")
    assert max(report["eef_pos_max_mm"].values()) <= EEF_TOLERANCE_MM


@pytest.mark.parametrize("task", TASKS)
def test_robomimic_playback_dataset_renders_the_scene(site, recorded, task):
    folder = recorded[task]
    video = folder / "robomimic_playback.mp4"
    _side([str(site / "robomimic" / "scripts" / "playback_dataset.py"), "--dataset", str(folder / "demo.hdf5"),
           "--n", str(DEMOS), "--video_path", str(video), "--video_skip", "5"], folder)
    frames = iio.imread(video)
    print(f"{task}: robomimic playback_dataset.py wrote {len(frames)} frames")
    assert len(frames) >= 10 and all(_not_black(frame) for frame in frames[:: max(1, len(frames) // 5)])


# Lift only: robomimic 0.3.0's dataset_states_to_obs.py calls env.get_reward() -> robosuite's reward() without an
# action, which robosuite 1.5.2's Stack.reward(self, action) requires, so it fails on every Stack file (robosuite's own too).
@pytest.mark.parametrize("task", ["lift"])
def test_robomimic_dataset_states_to_obs_adds_84px_agentview(site, recorded, task):
    folder = recorded[task]
    _side([str(site / "robomimic" / "scripts" / "dataset_states_to_obs.py"), "--dataset", str(folder / "demo.hdf5"),
           "--output_name", "image.hdf5", "--done_mode", "2", "--camera_names", "agentview",
           "--camera_height", "84", "--camera_width", "84"], folder)
    with h5py.File(folder / "image.hdf5") as out, h5py.File(folder / "demo.hdf5") as ours:
        for name in ours["data"]:
            images = out[f"data/{name}/obs/agentview_image"][()]
            assert images.shape == (ours[f"data/{name}/actions"].shape[0], 84, 84, 3) and images.dtype == np.uint8
            assert _not_black(images[0]) and _not_black(images[-1]) and _red_pixels(images[0]) >= 5, _red_pixels(images[0])
            eef = np.max(np.abs(out[f"data/{name}/obs/robot0_eef_pos"][()] - ours[f"data/{name}/obs/robot0_eef_pos"][()]))
            assert eef <= OBS_TOLERANCE, eef


def _bc_config(folder: Path, keys: list[str]) -> Path:
    """A one-epoch BC config with rollouts in robosuite's env (robomimic fills in the rest from its defaults)."""
    config = {
        "algo_name": "bc",
        "experiment": {
            "name": "mjteleop_bc", "validate": False, "logging": {"terminal_output_to_txt": False, "log_tb": False},
            "save": {"enabled": False}, "epoch_every_n_steps": 5, "render_video": False,
            "rollout": {"enabled": True, "n": 1, "horizon": 40, "rate": 1, "warmstart": 0, "terminate_on_success": True},
        },
        "train": {"output_dir": str(folder / "bc"), "num_epochs": 1, "batch_size": 16, "seq_length": 1,
                  "hdf5_cache_mode": "low_dim", "num_data_workers": 0, "cuda": False},
        "algo": {"actor_layer_dims": [32, 32]},
        "observation": {"modalities": {"obs": {"low_dim": keys, "rgb": []}}},
    }
    path = folder / "bc.json"
    path.write_text(json.dumps(config))
    return path


@pytest.mark.parametrize("task", TASKS)
def test_robomimic_trains_bc_with_rollouts_in_robosuite(site, recorded, task):
    folder = recorded[task]
    keys = ["robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos", "object"]
    proc = _side([str(site / "robomimic" / "scripts" / "train.py"), "--config", str(_bc_config(folder, keys)),
                  "--dataset", str(folder / "demo.hdf5")], folder, timeout=900)
    rollout = re.search(r"Epoch 1 Rollouts took .*?with results:\nEnv: (\w+)\n(\{.*?\n\})", proc.stdout, re.S)
    assert rollout is not None, proc.stdout[-3000:]
    stats = json.loads(rollout.group(2))
    print(f"{task}: robomimic rollout in robosuite's {rollout.group(1)}: {stats}")
    assert rollout.group(1) == task.capitalize() and stats["Horizon"] > 0 and 0.0 <= stats["Success_Rate"] <= 1.0
