"""Recorded files are robosuite's: the names its playback looks up, its observation conventions, and
model_files that MuJoCo 3.3 and 3.9 (robosuite's MuJoCo) compile to the same state as ours."""

import json
import textwrap

import h5py
import mujoco
import numpy as np
import pytest

from data_files import record
from side_env import MUJOCO_33, MUJOCO_39

# Every name robosuite 1.5.2 looks up with <kind>_name2id when it loads a Lift or Stack model_file
# for states or action playback with the default Panda (traced from robosuite itself).
PANDA_NAMES = {
    mujoco.mjtObj.mjOBJ_CAMERA: ["frontview", "birdview", "agentview", "sideview", "robot0_eye_in_hand"],
    mujoco.mjtObj.mjOBJ_GEOM: [f"robot0_g{k}_vis" for k in range(50)]
    + [f"robot0_link{k}_collision" for k in range(8)]
    + ["fixed_mount0_torso_vis", "fixed_mount0_pedestal_vis", "fixed_mount0_controller_box_col",
       "fixed_mount0_pedestal_feet_col", "fixed_mount0_pedestal_col", "gripper0_right_hand_visual",
       "gripper0_right_finger1_visual", "gripper0_right_finger2_visual", "gripper0_right_hand_collision",
       "gripper0_right_finger1_collision", "gripper0_right_finger1_pad_collision",
       "gripper0_right_finger2_collision", "gripper0_right_finger2_pad_collision"],
    mujoco.mjtObj.mjOBJ_SITE: ["robot0_right_center", "gripper0_right_ft_frame", "gripper0_right_grip_site",
                               "gripper0_right_ee_x", "gripper0_right_ee_y", "gripper0_right_ee_z",
                               "gripper0_right_grip_site_cylinder"],
    mujoco.mjtObj.mjOBJ_JOINT: [f"robot0_joint{k}" for k in range(1, 8)]
    + ["gripper0_right_finger_joint1", "gripper0_right_finger_joint2"],
    mujoco.mjtObj.mjOBJ_ACTUATOR: [f"robot0_torq_j{k}" for k in range(1, 8)]
    + ["gripper0_right_gripper_finger_joint1", "gripper0_right_gripper_finger_joint2"],
    mujoco.mjtObj.mjOBJ_BODY: ["robot0_base", "robot0_right_hand"],
    mujoco.mjtObj.mjOBJ_SENSOR: ["gripper0_right_force_ee", "gripper0_right_torque_ee"],
}
OBJECTS = {"lift": ["cube"], "stack": ["cubeA", "cubeB"]}

# Franka's modified DH table (a, d, alpha), robosuite's flange and grip site: independent of models/*.xml.
DH = [(0, 0.333, 0), (0, 0, -np.pi / 2), (0, 0.316, np.pi / 2), (0.0825, 0, np.pi / 2),
      (-0.0825, 0.384, -np.pi / 2), (0, 0, np.pi / 2), (0.088, 0, np.pi / 2)]
BASE = np.array([-0.56, 0.0, 0.912])
FLANGE_D, GRIP_D = 0.1065, 0.097
FLANGE_ANGLE = -2 * np.arctan2(0.383, 0.924)  # robosuite's right_hand quaternion (0.924, 0, 0, -0.383)


def _flange(q):
    def rx(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])

    def rz(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])

    def tr(x, y, z):
        m = np.eye(4)
        m[:3, 3] = (x, y, z)
        return m

    t = tr(*BASE)
    for (a, d, alpha), qi in zip(DH, q):
        t = t @ rx(alpha) @ tr(a, 0, 0) @ rz(qi) @ tr(0, 0, d)
    return t @ tr(0, 0, FLANGE_D) @ rz(FLANGE_ANGLE)


@pytest.fixture(scope="module", params=["lift", "stack"])
def recorded(request, tmp_path_factory):
    task = request.param
    path = tmp_path_factory.mktemp(f"robosuite_{task}") / f"{task}.hdf5"
    assert record(path, task=task, episodes=2, seed=3) == 0
    return task, path


def test_model_file_has_every_name_robosuite_looks_up(recorded):
    task, path = recorded
    names = {kind: list(values) for kind, values in PANDA_NAMES.items()}
    for obj in OBJECTS[task]:
        names[mujoco.mjtObj.mjOBJ_GEOM] += [f"{obj}_g0", f"{obj}_g0_vis"]
        names[mujoco.mjtObj.mjOBJ_SITE].append(f"{obj}_default_site")
        names[mujoco.mjtObj.mjOBJ_JOINT].append(f"{obj}_joint0")
        names[mujoco.mjtObj.mjOBJ_BODY].append(f"{obj}_main")
    with h5py.File(path, "r") as f:
        for demo in f["data"]:
            model = mujoco.MjModel.from_xml_string(f["data"][demo].attrs["model_file"])
            missing = [f"{kind.name}:{name}" for kind, values in names.items() for name in values
                       if mujoco.mj_name2id(model, kind, name) < 0]
            assert not missing, missing
            # robosuite's playback drives these: torques into the arm motors, finger targets into the servos
            assert all(model.actuator(f"robot0_torq_j{k}").biastype == mujoco.mjtBias.mjBIAS_NONE for k in range(1, 8))
            np.testing.assert_allclose(model.actuator("gripper0_right_gripper_finger_joint1").ctrlrange, [0, 0.04])
            np.testing.assert_allclose(model.actuator("gripper0_right_gripper_finger_joint2").ctrlrange, [-0.04, 0])


def test_env_info_is_what_robosuite_make_takes(recorded):
    task, path = recorded
    with h5py.File(path, "r") as f:
        env_info = json.loads(f["data"].attrs["env_info"])
        settings = json.loads(f["data"].attrs["mjteleop"])
    assert env_info["env_name"] == task.capitalize() and env_info["robots"] == ["Panda"]
    assert set(env_info) == {"env_name", "robots", "controller_configs"}  # nothing robosuite.make would reject
    assert settings["task"] == task and "ik_settings" in settings


def test_eef_obs_are_robosuites_grip_site_and_flange_quaternion(recorded):
    """robot0_eef_pos: 0.097 past robosuite's flange; robot0_eef_quat: the flange body's quaternion (xyzw),
    both from the recorded joint angles through the published DH table, not through our model."""
    _, path = recorded
    worst_pos = worst_quat = 0.0
    with h5py.File(path, "r") as f:
        for demo in f["data"].values():
            obs = {k: demo["obs"][k][()] for k in ("robot0_joint_pos", "robot0_eef_pos", "robot0_eef_quat",
                                                   "robot0_gripper_qpos")}
            for q, pos, quat in zip(obs["robot0_joint_pos"], obs["robot0_eef_pos"], obs["robot0_eef_quat"]):
                t = _flange(q)
                worst_pos = max(worst_pos, np.abs(t[:3, 3] + GRIP_D * t[:3, 2] - pos).max())
                wxyz = np.zeros(4)
                mujoco.mju_mat2Quat(wxyz, t[:3, :3].ravel())
                expected = np.r_[wxyz[1:], wxyz[0]]
                worst_quat = max(worst_quat, min(np.abs(expected - quat).max(), np.abs(expected + quat).max()))
            fingers = obs["robot0_gripper_qpos"]
            assert np.all(fingers[:, 0] >= -1e-3) and np.all(fingers[:, 1] <= 1e-3)  # joint2 is mirrored
            np.testing.assert_allclose(fingers[:, 1], -fingers[:, 0], atol=2e-3)
            np.testing.assert_allclose(fingers[0], [0.04, -0.04], atol=1e-3)  # open at the start
    print(f"eef position vs DH: {worst_pos * 1e3:.2e} mm, eef quaternion: {worst_quat:.1e}")
    # the model_file keeps 6 significant digits of robosuite's flange quaternion (MjSpec.to_xml)
    assert worst_pos < 1e-9 and worst_quat < 1e-6


_FORWARD = textwrap.dedent("""
    import sys, mujoco, numpy as np
    folder = sys.argv[1]
    model = mujoco.MjModel.from_xml_path(folder + "/model.xml")
    data = mujoco.MjData(model)
    states = np.load(folder + "/states.npy")
    out = {"xpos": [], "xquat": [], "site_xpos": [], "qfrc_bias": [], "sizes": np.array([model.nq, model.nv, model.nu, model.ngeom, model.nsite])}
    for state in states:
        data.time = state[0]
        data.qpos[:] = state[1:1 + model.nq]
        data.qvel[:] = state[1 + model.nq:]
        mujoco.mj_forward(model, data)
        for key in ("xpos", "xquat", "site_xpos", "qfrc_bias"):
            out[key].append(getattr(data, key).copy())
    np.savez(folder + "/out_" + mujoco.__version__ + ".npz", **{k: np.array(v) for k, v in out.items()})
    print(mujoco.__version__)
""")


@pytest.mark.parametrize("side", [MUJOCO_33, MUJOCO_39], ids=["mujoco3.3.0", "mujoco3.9.0"])
def test_model_file_compiles_on_mujoco_3_to_the_same_state(recorded, side, tmp_path):
    _, path = recorded
    with h5py.File(path, "r") as f:
        demo = f["data/demo_1"]
        xml = demo.attrs["model_file"]
        states = demo["states"][()][::5]
    (tmp_path / "model.xml").write_text(xml)
    np.save(tmp_path / "states.npy", states)
    proc = side.run(["-c", _FORWARD, str(tmp_path)], timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    version = proc.stdout.split()[-1]
    assert version.startswith(("3.3.", "3.9."))
    theirs = np.load(tmp_path / f"out_{version}.npz")
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    np.testing.assert_array_equal(theirs["sizes"], [model.nq, model.nv, model.nu, model.ngeom, model.nsite])
    worst = {}
    for i, state in enumerate(states):
        mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS
                           | mujoco.mjtState.mjSTATE_QVEL)
        mujoco.mj_forward(model, data)
        for key in ("xpos", "xquat", "site_xpos", "qfrc_bias"):
            worst[key] = max(worst.get(key, 0.0), float(np.abs(getattr(data, key) - theirs[key][i]).max()))
    print(f"MuJoCo {version} vs {mujoco.__version__} after mj_forward of {len(states)} states: {worst}")
    assert max(worst.values()) < 1e-9
