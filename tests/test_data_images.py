"""Camera observations: recorded live with --cameras, or added afterwards by export-images (which
must produce the very same pixels), with robomimic's key names and dtypes."""

from __future__ import annotations

import json
import shutil

import h5py
import numpy as np
import pytest
from data_files import cli, fingerprint, record

from mjteleop.cli import main

CAMERAS = ("agentview", "robot0_eye_in_hand")


@pytest.fixture(scope="module")
def with_images(tmp_path_factory):
    path = tmp_path_factory.mktemp("images") / "images.hdf5"
    assert record(path, "--cameras", ",".join(CAMERAS), "--image-size", "84", episodes=2, seed=2) == 0
    return path


@pytest.fixture(scope="module")
def low_dim(tmp_path_factory):
    path = tmp_path_factory.mktemp("low_dim") / "low_dim.hdf5"
    assert record(path, episodes=2, seed=2) == 0
    return path


def test_recorded_images_have_robosuites_keys_and_show_the_scene(with_images):
    with h5py.File(with_images, "r") as f:
        env_kwargs = json.loads(f["data"].attrs["env_args"])["env_kwargs"]
        assert env_kwargs["camera_names"] == list(CAMERAS) and env_kwargs["use_camera_obs"] is True
        assert env_kwargs["camera_heights"] == env_kwargs["camera_widths"] == 84
        for name in f["data"]:
            demo = f["data"][name]
            steps = demo.attrs["num_samples"]
            for camera in CAMERAS:
                key = f"{camera}_image"
                obs, next_obs = demo["obs"][key][()], demo["next_obs"][key][()]
                assert obs.dtype == next_obs.dtype == np.uint8
                assert obs.shape == next_obs.shape == (steps, 84, 84, 3)
                np.testing.assert_array_equal(next_obs[:-1], obs[1:])
                assert obs.std() > 10  # not blank
                change = np.abs(next_obs[-1].astype(int) - obs[0].astype(int)).mean()
                assert change > 1.0, camera  # the arm (or, from the wrist, the world) moved


def test_wrist_camera_sees_the_cube_grow_as_the_gripper_descends(with_images):
    with h5py.File(with_images, "r") as f:
        frames = f["data/demo_1/obs/robot0_eye_in_hand_image"][()].astype(int)
        red = (frames[..., 0] > 120) & (frames[..., 1] < 80) & (frames[..., 2] < 80)  # the red cube
        pixels = red.reshape(len(frames), -1).sum(axis=1)
        assert pixels[0] > 0 and pixels.max() > 3 * pixels[0]


def test_export_images_reproduces_the_live_pixels(low_dim, with_images, tmp_path):
    path = tmp_path / "exported.hdf5"
    shutil.copy(low_dim, path)
    proc = cli("export-images", str(path), "--cameras", ",".join(CAMERAS), "--image-size", "84", "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    assert "export-images: 100%" in proc.stderr and "2/2" in proc.stderr  # the progress bar
    with h5py.File(path, "r") as exported, h5py.File(with_images, "r") as live, h5py.File(low_dim, "r") as before:
        assert json.loads(exported["data"].attrs["env_args"]) == json.loads(live["data"].attrs["env_args"])
        for name in live["data"]:
            for group in ("obs", "next_obs"):
                assert set(exported["data"][name][group]) == set(live["data"][name][group])
                for camera in CAMERAS:
                    key = f"{group}/{camera}_image"
                    np.testing.assert_array_equal(exported["data"][name][key][()], live["data"][name][key][()])
            for key in ("states", "actions", "physics_state", "obs/object"):
                np.testing.assert_array_equal(exported["data"][name][key][()], before["data"][name][key][()])


def test_export_again_replaces_images_and_recording_appends_with_them(low_dim, tmp_path):
    path = tmp_path / "exported.hdf5"
    shutil.copy(low_dim, path)
    assert main(["export-images", str(path), "--cameras", "agentview", "--image-size", "32"]) == 0
    assert main(["export-images", str(path), "--cameras", "agentview", "--image-size", "48"]) == 0
    with h5py.File(path, "r") as f:
        assert f["data/demo_1/obs/agentview_image"].shape[1:] == (48, 48, 3)
    assert record(path, "--cameras", "agentview", "--image-size", "48", episodes=1, seed=30) == 0
    with h5py.File(path, "r") as f:
        assert f["data/demo_3/next_obs/agentview_image"].shape[1:] == (48, 48, 3)


def test_export_refuses_mixed_image_sizes(low_dim, tmp_path, capsys):
    path = tmp_path / "exported.hdf5"
    shutil.copy(low_dim, path)
    assert main(["export-images", str(path), "--cameras", "agentview", "--image-size", "32"]) == 0
    before = fingerprint(path)
    capsys.readouterr()
    assert main(["export-images", str(path), "--cameras", "robot0_eye_in_hand", "--image-size", "64"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "already has 32 px images of agentview" in err
    assert fingerprint(path) == before


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["export-images", "{path}", "--cameras", "topview"], "unknown camera 'topview'; choose from: "),
        (["export-images", "{path}", "--cameras", "agentview", "--image-size", "2000"], "does not fit the scene's offscreen buffer"),
        (["export-images", "{path}", "--cameras", "agentview", "--workers", "0"], "argument --workers: expected a positive integer, not '0'"),
        (["lift", "--device", "scripted", "--render", "none", "--cameras", "agentview"], "need --out FILE.hdf5"),
        (["lift", "--device", "scripted", "--render", "none", "--out", "{other}", "--cameras", "topview"], "unknown camera 'topview'"),
    ],
)
def test_bad_camera_requests_fail_in_one_line(low_dim, tmp_path, capsys, argv, needle):
    path = tmp_path / "copy.hdf5"
    shutil.copy(low_dim, path)
    before = fingerprint(path)
    argv = [a.format(path=path, other=tmp_path / "new.hdf5") for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err, err
    assert fingerprint(path) == before
    assert not (tmp_path / "new.hdf5").exists()


def test_recording_images_keeps_replay_exact(with_images, capsys):
    assert main(["replay", str(with_images), "--render", "none"]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == "max state divergence: 0"


def test_opengl_convention_stores_robosuites_flipped_images(with_images, low_dim, tmp_path, capsys):
    """--image-convention opengl: the same pixels as the upright recording, rows bottom to top, and the file says so."""
    path = tmp_path / "opengl.hdf5"
    assert record(path, "--cameras", ",".join(CAMERAS), "--image-size", "84", "--image-convention", "opengl",
                  episodes=2, seed=2) == 0
    with h5py.File(path, "r") as f, h5py.File(with_images, "r") as upright:
        assert f["data"].attrs["image_convention"] == "opengl" and upright["data"].attrs["image_convention"] == "upright"
        for name in f["data"]:
            for camera in CAMERAS:
                key = f"{camera}_image"
                flipped, straight = f["data"][name]["obs"][key][()], upright["data"][name]["obs"][key][()]
                assert np.abs(flipped[:, 0].astype(int) - flipped[:, -1].astype(int)).mean() > 1  # not symmetric
                np.testing.assert_array_equal(flipped, straight[:, ::-1])
    # export-images in the file's own convention by default, robosuite's on request
    exported = tmp_path / "exported.hdf5"
    shutil.copy(low_dim, exported)
    assert main(["export-images", str(exported), "--cameras", "agentview", "--image-convention", "opengl"]) == 0
    with h5py.File(exported, "r") as f, h5py.File(path, "r") as live:
        assert f["data"].attrs["image_convention"] == "opengl"
        np.testing.assert_array_equal(f["data/demo_1/obs/agentview_image"][()], live["data/demo_1/obs/agentview_image"][()])
    # appending upright images to an opengl file, or exporting another convention beside kept images, is refused
    before = fingerprint(exported)
    capsys.readouterr()
    assert main(["export-images", str(exported), "--cameras", "robot0_eye_in_hand", "--image-convention", "upright"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "opengl images of agentview" in err and "--image-convention opengl" in err
    assert fingerprint(exported) == before
    assert record(path, "--cameras", ",".join(CAMERAS), "--image-size", "84", episodes=1, seed=9) == 2
    assert "stores opengl images, this session upright ones" in capsys.readouterr().err
