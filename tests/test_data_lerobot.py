"""export-lerobot: a recorded Lift file written as a LeRobotDataset v3.0 by LeRobot's own writer and loaded
back by LeRobot itself, in a side environment (LeRobot 0.4.4 on the CPU torch)."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from data_files import cli, fingerprint, record
from side_env import LEROBOT

from mjteleop.cli import main

ROOT = Path(__file__).resolve().parent.parent
CAMERA = "agentview"
REPO_ID = "mjteleop/lift3"


@pytest.fixture(scope="module")
def lift(tmp_path_factory):
    path = tmp_path_factory.mktemp("lerobot") / "lift.hdf5"
    assert record(path, episodes=3, seed=5) == 0
    return path


@pytest.fixture(scope="module")
def reference(lift, tmp_path_factory):
    """The same file with agentview images rendered by export-images: what the video frames must show."""
    path = tmp_path_factory.mktemp("reference") / "lift_images.hdf5"
    shutil.copy(lift, path)
    assert main(["export-images", str(path), "--cameras", CAMERA, "--image-size", "84"]) == 0
    return path


def _side_env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1"}


def test_export_round_trips_through_lerobot(lift, reference, tmp_path):
    out = tmp_path / "dataset"
    proc = LEROBOT.run(["-m", "mjteleop", "export-lerobot", str(lift), str(out), "--repo-id", REPO_ID,
                        "--cameras", CAMERA, "--image-size", "84", "--workers", "2"], env=_side_env(), timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "export-lerobot: 100%" in proc.stderr and "3/3" in proc.stderr  # the progress bar over episodes
    assert (out / "data/chunk-000/file-000.parquet").is_file()
    assert (out / f"videos/observation.images.{CAMERA}/chunk-000/file-000.mp4").is_file()
    loaded = tmp_path / "loaded.npz"
    proc = LEROBOT.run([str(ROOT / "tests" / "lerobot_load.py"), REPO_ID, str(out), str(loaded), CAMERA], env=_side_env())
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = np.load(loaded)

    with h5py.File(lift, "r") as f, h5py.File(reference, "r") as ref:
        names = sorted(f["data"], key=lambda n: int(n[5:]))
        demos = [f["data"][n] for n in names]
        lengths = [d["actions"].shape[0] for d in demos]
        assert int(got["num_episodes"]) == 3
        assert int(got["num_frames"]) == sum(lengths)
        assert got["lengths"].tolist() == lengths
        actions = np.concatenate([d["actions"][()] for d in demos])
        keys = ("robot0_joint_pos", "robot0_joint_pos_cos", "robot0_joint_pos_sin", "robot0_joint_vel", "robot0_eef_pos",
                "robot0_eef_quat", "robot0_gripper_qpos", "robot0_gripper_qvel", "object")
        state = np.concatenate([np.concatenate([d["obs"][k][()] for k in keys], axis=1) for d in demos])
        assert got["action"].dtype == got["state"].dtype == np.float64
        np.testing.assert_array_equal(got["action"], actions)  # bit for bit
        np.testing.assert_array_equal(got["state"], state)
        np.testing.assert_array_equal(got["reward"], np.concatenate([d["rewards"][()] for d in demos]).astype(np.float32))
        np.testing.assert_array_equal(got["done"], np.concatenate([d["dones"][()] for d in demos]).astype(bool))
        np.testing.assert_array_equal(got["episode_index"], np.repeat(np.arange(3), lengths))
        frame_index = np.concatenate([np.arange(n) for n in lengths])
        np.testing.assert_array_equal(got["frame_index"], frame_index)
        np.testing.assert_array_equal(got["timestamp"], (frame_index / 20).astype(np.float32))

        expected = np.stack([ref["data"][n]["obs"][f"{CAMERA}_image"][i] for n in names for i in (0, -1)]).astype(float)
    ends = np.cumsum([0, *lengths])
    np.testing.assert_array_equal(got["first_last_index"], np.ravel([(a, b - 1) for a, b in zip(ends[:-1], ends[1:])]))
    np.testing.assert_array_equal(got["first_last_action"], actions[got["first_last_index"]].astype(np.float32))
    assert got["first_last_task"].tolist() == ["lift the cube"] * 6
    decoded = got["first_last"].astype(float)  # decoded by LeRobot's own video decoder
    errors = np.abs(decoded - expected).mean(axis=(1, 2, 3))
    assert errors.max() < 8, errors  # of 255, after AV1 compression
    swapped = np.abs(decoded[0::2] - expected[1::2]).mean(axis=(1, 2, 3))  # first frame against the last
    assert swapped.min() > 2 * errors.max(), (swapped, errors)  # the comparison tells frames apart

    info = json.loads(str(got["info"]))
    assert info["codebase_version"] == "v3.0" and info["fps"] == 20 and info["robot_type"] == "panda"
    assert info["features"]["action"]["names"] == ["dx", "dy", "dz", "drx", "dry", "drz", "gripper"]
    names = info["features"]["observation.state"]["names"]
    assert len(names) == state.shape[1] == 49
    assert names[28:31] == ["robot0_eef_pos.x", "robot0_eef_pos.y", "robot0_eef_pos.z"]
    assert names[-10:-7] == ["object.cube_pos.x", "object.cube_pos.y", "object.cube_pos.z"]
    assert info["features"][f"observation.images.{CAMERA}"]["dtype"] == "video"
    assert got["tasks"].tolist() == ["lift the cube"]


def test_without_lerobot_one_line_names_the_extra(lift, tmp_path):
    import importlib.util

    assert importlib.util.find_spec("lerobot") is None  # the main environment has no LeRobot
    before = fingerprint(lift)
    proc = cli("export-lerobot", str(lift), str(tmp_path / "out"))
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "pip install 'mjteleop[lerobot]'" in proc.stderr
    assert not (tmp_path / "out").exists() and fingerprint(lift) == before


def test_existing_out_dir_is_refused(lift, tmp_path):
    (tmp_path / "out").mkdir()
    proc = cli("export-lerobot", str(lift), str(tmp_path / "out"))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "already exists" in proc.stderr
    assert list((tmp_path / "out").iterdir()) == []


def test_unknown_camera_is_refused_before_lerobot_is_needed(lift, tmp_path):
    proc = cli("export-lerobot", str(lift), str(tmp_path / "out"), "--cameras", "nosuchcam")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "unknown camera 'nosuchcam'" in proc.stderr


def test_recorded_images_export_as_png_frames_equal_to_the_file(reference, tmp_path):
    """Without --cameras the file's own images are taken; --no-video keeps them lossless (PNG)."""
    out = tmp_path / "dataset"
    proc = LEROBOT.run(["-m", "mjteleop", "export-lerobot", str(reference), str(out), "--repo-id", REPO_ID, "--no-video"],
                       env=_side_env(), timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert not (out / "videos").exists()
    loaded = tmp_path / "loaded.npz"
    proc = LEROBOT.run([str(ROOT / "tests" / "lerobot_load.py"), REPO_ID, str(out), str(loaded), CAMERA], env=_side_env())
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = np.load(loaded)
    info = json.loads(str(got["info"]))
    assert info["features"][f"observation.images.{CAMERA}"]["dtype"] == "image"
    assert [k for k in info["features"] if k.startswith("observation.images.")] == [f"observation.images.{CAMERA}"]
    with h5py.File(reference, "r") as f:
        names = sorted(f["data"], key=lambda n: int(n[5:]))
        expected = np.stack([f["data"][n]["obs"][f"{CAMERA}_image"][i] for n in names for i in (0, -1)])
        actions = np.concatenate([f["data"][n]["actions"][()] for n in names])
    np.testing.assert_array_equal(got["first_last"], expected)  # bit for bit
    np.testing.assert_array_equal(got["action"], actions)
