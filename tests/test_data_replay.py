"""Replay: re-running recorded actions reproduces every recorded state bit for bit; states playback,
videos, the native viewer under Xvfb, and files robosuite could have written."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys

import h5py
import imageio.v3 as iio
import numpy as np
import pytest
from data_files import cli, fingerprint, record

from mjteleop.cli import main

DEMO_LINE = re.compile(r"^(demo_\d+): (\d+) steps, max divergence (\S+) \(", re.MULTILINE)


@pytest.fixture(scope="module")
def twenty(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "twenty.hdf5"
    assert record(path, episodes=20, seed=0) == 0
    return path


def _last_divergence(out: str) -> float:
    last = out.strip().splitlines()[-1]
    match = re.fullmatch(r"max state divergence: (\S+)", last)
    assert match, last
    return float(match.group(1))


def test_action_replay_of_twenty_episodes_is_exact(twenty, capsys):
    before = fingerprint(twenty)
    assert main(["replay", str(twenty), "--mode", "actions", "--render", "none"]) == 0
    out = capsys.readouterr().out
    demos = DEMO_LINE.findall(out)
    assert [d[0] for d in demos] == [f"demo_{k}" for k in range(1, 21)]
    with h5py.File(twenty, "r") as f:
        assert [int(d[1]) for d in demos] == [f["data"][d[0]]["actions"].shape[0] for d in demos]
    assert all(float(d[2]) == 0.0 for d in demos)
    assert _last_divergence(out) == 0.0
    assert fingerprint(twenty) == before  # replay opens the file read-only


def test_stack_action_replay_is_exact(tmp_path, capsys):
    path = tmp_path / "stack.hdf5"
    assert record(path, task="stack", episodes=2, seed=3) == 0
    capsys.readouterr()
    assert main(["replay", str(path), "--render", "none"]) == 0
    out = capsys.readouterr().out
    assert len(DEMO_LINE.findall(out)) == 2 and _last_divergence(out) == 0.0


def test_a_changed_action_shows_up_as_divergence(twenty, tmp_path, capsys):
    path = tmp_path / "edited.hdf5"
    shutil.copy(twenty, path)
    with h5py.File(path, "a") as f:
        f["data/demo_3/actions"][4, 0] += 0.1  # 5 mm more in x at step 4 (2.5 cm knocks the cube over)
    assert main(["replay", str(path), "--demo", "demo_3", "--render", "none"]) == 0
    divergence = _last_divergence(capsys.readouterr().out)
    assert 1e-4 < divergence < 1.0


def test_states_playback_matches_and_detects_an_inconsistent_file(twenty, tmp_path, capsys):
    assert main(["replay", str(twenty), "--mode", "states", "--demo", "demo_2", "--render", "none"]) == 0
    assert _last_divergence(capsys.readouterr().out) == 0.0
    path = tmp_path / "edited.hdf5"
    shutil.copy(twenty, path)
    with h5py.File(path, "a") as f:
        f["data/demo_2/states"][7, 1] += 0.25  # the robosuite states disagree with the physics state
    assert main(["replay", str(path), "--mode", "states", "--demo", "demo_2", "--render", "none"]) == 0
    assert _last_divergence(capsys.readouterr().out) == pytest.approx(0.25)


def test_replay_to_video_has_one_frame_per_step(twenty, tmp_path, capsys):
    video = tmp_path / "demo_1.mp4"
    assert main(["replay", str(twenty), "--demo", "demo_1", "--video", str(video), "--camera", "agentview"]) == 0
    assert _last_divergence(capsys.readouterr().out) == 0.0
    frames = np.stack(list(iio.imiter(video)))
    with h5py.File(twenty, "r") as f:
        steps = f["data/demo_1/actions"].shape[0]
    assert frames.shape == (steps, 480, 640, 3)
    assert frames.std() > 10  # a scene, not a blank frame
    assert np.abs(frames[-1].astype(int) - frames[0].astype(int)).mean() > 1  # the arm moved


def test_offscreen_replay_without_video(twenty, capsys):
    assert main(["replay", str(twenty), "--demo", "demo_4", "--render", "offscreen"]) == 0
    assert _last_divergence(capsys.readouterr().out) == 0.0


def test_robosuite_style_file_replays_from_states_only(twenty, tmp_path, capsys):
    """Only robosuite's layout (no physics_state, no mjteleop attributes): states work, actions say why not."""
    path = tmp_path / "robosuite.hdf5"
    with h5py.File(twenty, "r") as src, h5py.File(path, "w") as dst:
        data = dst.create_group("data")
        for key in ("date", "time", "repository_version", "env", "env_info"):
            data.attrs[key] = src["data"].attrs[key]
        demo = data.create_group("demo_1")
        demo.attrs["model_file"] = src["data/demo_1"].attrs["model_file"]
        for key in ("states", "actions"):
            demo.create_dataset(key, data=src["data/demo_1"][key][()])
    assert main(["replay", str(path), "--mode", "states", "--render", "none"]) == 0
    assert _last_divergence(capsys.readouterr().out) == 0.0
    assert main(["replay", str(path), "--mode", "actions", "--render", "none"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "was not recorded by mjteleop" in err and "--mode states" in err


def test_native_replay_without_a_display_says_what_to_use(twenty, capsys):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL")}
    proc = subprocess.run([sys.executable, "-m", "mjteleop", "replay", str(twenty), "--demo", "demo_1"],
                          check=False, capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "--render" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_native_replay_in_a_real_window(twenty):
    """The passive viewer in an Xvfb window, paced at the recorded 20 Hz, then closed by the replay."""
    if shutil.which("Xvfb") is None:
        pytest.skip("needs Xvfb: apt-get install xvfb")
    read_fd, write_fd = os.pipe()
    server = subprocess.Popen(["Xvfb", "-displayfd", str(write_fd), "-screen", "0", "1280x960x24", "-nolisten", "tcp"],
                              pass_fds=(write_fd,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write_fd)
    try:
        with os.fdopen(read_fd) as pipe:
            display = pipe.readline().strip()
        env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
        env["DISPLAY"] = f":{display}"
        proc = subprocess.run([sys.executable, "-m", "mjteleop", "replay", str(twenty), "--demo", "demo_5", "--render", "native"],
                              check=False, capture_output=True, text=True, timeout=120, env=env)
    finally:
        server.terminate()
        server.wait(timeout=10)
    assert proc.returncode == 0, proc.stderr
    assert _last_divergence(proc.stdout) == 0.0


def test_replay_in_a_subprocess_prints_divergence_last(twenty):
    proc = cli("replay", str(twenty), "--demo", "demo_7", "--render", "none")
    assert proc.returncode == 0, proc.stderr
    assert _last_divergence(proc.stdout) == 0.0


def test_files_with_settings_in_env_info_replay_and_refuse_appending(twenty, tmp_path, capsys):
    """Files of the earlier layout kept mjteleop's settings in env_info["mjteleop"]: still replayed exactly,
    but not appended to (their model and observations differ), in one line and without touching them."""
    path = tmp_path / "earlier.hdf5"
    shutil.copy(twenty, path)
    with h5py.File(path, "a") as f:
        data = f["data"]
        env_info = json.loads(data.attrs["env_info"])
        env_info["mjteleop"] = json.loads(data.attrs["mjteleop"])
        data.attrs["env_info"] = json.dumps(env_info)
        del data.attrs["mjteleop"]
    assert main(["replay", str(path), "--demo", "demo_2", "--render", "none"]) == 0
    assert _last_divergence(capsys.readouterr().out) == 0.0
    before = fingerprint(path)
    assert record(path, episodes=1) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "recorded by an older mjteleop" in err
    assert fingerprint(path) == before
