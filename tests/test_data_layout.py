"""The file the scripted Lift expert writes, read back with plain h5py: robosuite's layout, robomimic's
extras and the exact physics state (facts sections 1, 2 and 6)."""

from __future__ import annotations

import json
import re

import h5py
import mujoco
import numpy as np
import pytest
from data_files import LIFT_LOW_DIM, record

CONTROL_DT = 0.05


@pytest.fixture(scope="module")
def lift_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("layout") / "lift.hdf5"
    assert record(path, episodes=3, seed=4) == 0
    return path


def test_data_group_has_robosuites_attributes(lift_file):
    with h5py.File(lift_file, "r") as f:
        assert list(f.keys()) == ["data", "mask"]
        attrs = f["data"].attrs
        assert re.fullmatch(r"[1-9]\d?-[1-9]\d?-\d{4}", attrs["date"])  # M-D-YYYY, not zero-padded
        assert re.fullmatch(r"\d{1,2}:\d{1,2}:\d{1,2}", attrs["time"])
        assert attrs["repository_version"] == "0.1.0"
        assert attrs["env"] == "Lift"
        # exactly what robosuite.make(**env_info) takes: robosuite's Lift, its Panda, its default controller
        env_info = json.loads(attrs["env_info"])
        assert set(env_info) == {"env_name", "robots", "controller_configs"}
        assert env_info["env_name"] == "Lift" and env_info["robots"] == ["Panda"]
        controller = env_info["controller_configs"]
        assert controller["type"] == "BASIC" and set(controller["body_parts"]) == {"right"}
        arm = controller["body_parts"]["right"]
        assert arm["type"] == "OSC_POSE" and arm["input_type"] == "delta" and arm["input_ref_frame"] == "base"
        assert arm["output_max"] == [0.05] * 3 + [0.5] * 3 and arm["output_min"] == [-0.05] * 3 + [-0.5] * 3
        assert (arm["input_max"], arm["input_min"], arm["kp"], arm["gripper"]) == (1, -1, 150, {"type": "GRIP"})
        # mjteleop's own settings, in their own attribute
        settings = json.loads(attrs["mjteleop"])
        assert settings["task"] == "lift" and settings["control_freq"] == 20.0
        assert settings["robot"]["tcp_site"] == "gripper0_right_grip_site"
        assert {"ik_settings", "leash", "controller"} <= set(settings)


def test_each_demo_has_model_file_states_and_actions(lift_file):
    with h5py.File(lift_file, "r") as f:
        names = list(f["data"].keys())
        assert names == ["demo_1", "demo_2", "demo_3"]
        for name in names:
            demo = f["data"][name]
            model = mujoco.MjModel.from_xml_string(demo.attrs["model_file"])  # self-contained: no files needed
            states, actions = demo["states"], demo["actions"]
            steps = states.shape[0]
            assert states.dtype == np.float64 and states.shape == (steps, 1 + model.nq + model.nv)
            assert actions.dtype == np.float64 and actions.shape == (steps, 7)
            assert np.all(np.abs(actions[()]) <= 1.0)
            # states[i] is the state BEFORE actions[i]: the first is the reset at t = 0, one control step apart
            np.testing.assert_allclose(states[:, 0], np.arange(steps) * CONTROL_DT, atol=1e-9)


def test_model_file_holds_this_episodes_cube(lift_file):
    with h5py.File(lift_file, "r") as f:
        for name in f["data"]:
            demo = f["data"][name]
            model = mujoco.MjModel.from_xml_string(demo.attrs["model_file"])
            half = json.loads(demo.attrs["task_params"])["cube_half_size"]
            np.testing.assert_array_equal(model.geom("cube_g0").size, half)
        sizes = {tuple(json.loads(f["data"][n].attrs["task_params"])["cube_half_size"]) for n in f["data"]}
        assert len(sizes) == 3  # every episode its own cube


def test_physics_state_is_mujocos_integration_state_with_flag_names(lift_file):
    with h5py.File(lift_file, "r") as f:
        demo = f["data/demo_1"]
        model = mujoco.MjModel.from_xml_string(demo.attrs["model_file"])
        names = [n.decode() if isinstance(n, bytes) else n for n in demo["physics_state"].attrs["flags"]]
        flags = 0
        for name in names:
            flags |= int(getattr(mujoco.mjtState, name))
        assert flags == int(mujoco.mjtState.mjSTATE_INTEGRATION)
        physics = demo["physics_state"][()]
        assert physics.dtype == np.float64 and physics.shape == (len(demo["states"]), mujoco.mj_stateSize(model, flags))
        data = mujoco.MjData(model)
        robosuite = np.zeros(demo["states"].shape[1])
        spec = mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS | mujoco.mjtState.mjSTATE_QVEL
        for row, state in zip(physics, demo["states"][()], strict=True):
            mujoco.mj_setState(model, data, row, flags)
            mujoco.mj_getState(model, data, robosuite, spec)
            np.testing.assert_array_equal(robosuite, state)


def test_observations_use_robosuites_low_dim_keys(lift_file):
    with h5py.File(lift_file, "r") as f:
        for name in f["data"]:
            demo = f["data"][name]
            steps = demo.attrs["num_samples"]
            for group in ("obs", "next_obs"):
                assert {k: demo[group][k].shape for k in demo[group]} == {k: (steps, n) for k, n in LIFT_LOW_DIM.items()}
                assert all(demo[group][k].dtype == np.float64 for k in demo[group])
            for key in LIFT_LOW_DIM:  # next_obs[i] is obs[i + 1]
                np.testing.assert_array_equal(demo["next_obs"][key][:-1], demo["obs"][key][1:])
            quat = demo["obs/robot0_eef_quat"][()]
            np.testing.assert_allclose(np.linalg.norm(quat, axis=1), 1.0, atol=1e-9)
            obs = {k: demo["obs"][k][()] for k in LIFT_LOW_DIM}
            np.testing.assert_array_equal(obs["object"], np.hstack([obs["cube_pos"], obs["cube_quat"], obs["gripper_to_cube_pos"]]))
            np.testing.assert_allclose(obs["gripper_to_cube_pos"], obs["cube_pos"] - obs["robot0_eef_pos"], atol=1e-12)  # robosuite 1.5
            np.testing.assert_allclose(obs["robot0_joint_pos_cos"], np.cos(obs["robot0_joint_pos"]), atol=1e-12)
            # the cube ends lifted: more than 4 cm above the 0.8 m table top, with its centre at half size
            assert obs["cube_pos"][-1, 2] > 0.8 + 0.04 and demo["next_obs/cube_pos"][-1, 2] > 0.84


def test_per_episode_attributes(lift_file):
    with h5py.File(lift_file, "r") as f:
        for seed, name in zip((4, 5, 6), ("demo_1", "demo_2", "demo_3"), strict=True):
            attrs = f["data"][name].attrs
            assert attrs["success"] == True
            assert attrs["seed"] == seed
            assert attrs["device"] == "scripted"
            assert attrs["ended_by"] == "success"
            assert attrs["mujoco_version"] == mujoco.__version__
            assert attrs["mjteleop_version"] == "0.1.0"
            assert attrs["num_samples"] == f["data"][name]["actions"].shape[0]
            assert {"cube_half_size", "cube_xy", "cube_yaw"} <= set(json.loads(attrs["task_params"]))


def test_robomimic_requirements(lift_file):
    """What robomimic's SequenceDataset and env_utils read, with the dtypes they expect."""
    with h5py.File(lift_file, "r") as f:
        data = f["data"]
        env_args = json.loads(data.attrs["env_args"])
        assert set(env_args) == {"env_name", "env_version", "type", "env_kwargs"} and env_args["env_version"] == "1.5.2"
        assert env_args["env_name"] == "Lift" and env_args["type"] == 1 and isinstance(env_args["env_kwargs"], dict)
        kwargs = env_args["env_kwargs"]
        assert kwargs["robots"] == ["Panda"] and kwargs["controller_configs"]["body_parts"]["right"]["type"] == "OSC_POSE"
        assert kwargs["control_freq"] == 20.0 and kwargs["horizon"] == 1000
        names = sorted(data.keys(), key=lambda k: int(k[5:]))  # robomimic's own sort
        assert data.attrs["total"] == sum(int(data[n].attrs["num_samples"]) for n in names)
        for key in ("train", "valid"):
            assert f["mask"][key].dtype.kind == "S"
        train = [n.decode() for n in f["mask/train"][()]]
        valid = [n.decode() for n in f["mask/valid"][()]]
        assert sorted(train + valid) == sorted(names) and not set(train) & set(valid)
        for name in names:
            demo = data[name]
            steps = int(demo.attrs["num_samples"])
            assert demo["rewards"].shape == (steps,) and demo["rewards"].dtype.kind == "f"
            assert demo["dones"].shape == (steps,) and demo["dones"].dtype.kind in "iu"
            assert demo["dones"][-1] == 1 and demo["rewards"][-1] == 1.0  # success reward is 1
            assert set(demo["obs"]) == set(demo["next_obs"])


def test_mask_holds_every_tenth_demo_out_for_validation(tmp_path):
    path = tmp_path / "many.hdf5"
    assert record(path, episodes=12) == 0
    with h5py.File(path, "r") as f:
        assert [n.decode() for n in f["mask/valid"][()]] == ["demo_10"]
        assert len(f["mask/train"]) == 11
