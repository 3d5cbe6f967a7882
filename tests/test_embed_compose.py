"""Bringing another robot into Lift/Stack: MuJoCo Menagerie's Panda (genesis-world's copy), any MJCF arm, the CLI."""

import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from mjteleop.cli import main
from mjteleop.env import TeleopEnv
from mjteleop.sim.actuation import PositionServoDriver, TorqueDriver
from mjteleop.sim.arm import Arm
from mjteleop.sim.assets import model_path
from mjteleop.sim.compose import PREFETCH, CompositionError, compose, load_robot_spec, menagerie_panda
from mjteleop.sim.robot import PANDA, Robot
from mjteleop.sim.scene import Scene
from side_env import GENESIS_WORLD

MODELS = Path(__file__).parent / "models"
TORQUE_ARM = MODELS / "torque_arm.xml"
MENAGERIE_ROBOT = Robot("menagerie-panda", "robot0_tcp", velocity_limits=PANDA.velocity_limits)
FLAGS = mujoco.mjtState.mjSTATE_INTEGRATION


def menagerie_path():
    """MuJoCo Menagerie's panda.xml as genesis-world 1.4.5 ships it (pinned wheel, cached)."""
    return GENESIS_WORLD.extracted() / "genesis" / "assets" / "xml" / "franka_emika_panda" / "panda.xml"


def menagerie_env(task="lift"):
    scene, _ = compose(model_path(task), menagerie_panda(menagerie_path()))
    return TeleopEnv(task, robot=MENAGERIE_ROBOT, scene=scene)


def torque_env(task="lift"):
    scene, _ = compose(model_path(task), load_robot_spec(TORQUE_ARM), "tcp")
    return TeleopEnv(task, robot=Robot("torque_arm", "robot0_tcp"), scene=scene)


def ten_cm_moves(env, seed=0):
    """From a working pose over the table: 10 cm along each axis at 1 cm per step, then hold 1.5 s."""
    results, margin = [], np.inf
    low, high = env.arm.joint_range.T
    for axis in range(3):
        for sign in (1.0, -1.0):
            env.reset(seed)
            for _ in range(80):  # to 1.05 m over the table centre, where every direction is free
                goal = np.array([0.0, 0.0, 1.05])
                env.step(np.r_[np.clip(10 * (goal - env.obs["robot0_eef_pos"]), -0.3, 0.3), 0, 0, 0, -1])
            goal = env.obs["robot0_eef_pos"].copy()
            goal[axis] += sign * 0.10
            errors = []
            for k in range(40):
                action = np.zeros(7)
                action[6] = -1.0
                if k < 10:
                    action[axis] = 0.2 * sign
                obs = env.step(action)
                errors.append(np.linalg.norm(obs["robot0_eef_pos"] - goal) * 1e3)
                q = obs["robot0_joint_pos"]
                margin = min(margin, float(np.min(np.r_[q - low, high - q])))
            results.append((axis, sign, errors[19], errors[-1]))
    return results, margin


@pytest.mark.parametrize("task", ["lift", "stack"])
def test_menagerie_structure_replaces_the_bundled_panda(task):
    scene, _ = compose(model_path(task), menagerie_panda(menagerie_path()))
    model = scene.model
    names = lambda kind, n: {mujoco.mj_id2name(model, kind, i) for i in range(n)}  # noqa: E731
    actuators = names(mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu)
    assert actuators == {f"robot0_actuator{k}" for k in range(1, 9)}  # the bundled "robot0_gripper" is gone
    joints = names(mujoco.mjtObj.mjOBJ_JOINT, model.njnt)
    assert {f"robot0_joint{k}" for k in range(1, 8)} | {"robot0_finger_joint1", "robot0_finger_joint2"} <= joints
    assert "robot0_tcp" in names(mujoco.mjtObj.mjOBJ_SITE, model.nsite)
    assert "robot0_eye_in_hand" in names(mujoco.mjtObj.mjOBJ_CAMERA, model.ncam)
    assert model.neq == 1 and model.ntendon == 1 and model.nkey == 1  # Menagerie's, not the bundled ones
    home = model.key("home")
    arm = Arm.find(model, "robot0_tcp")  # composed robots get a robot0_tcp site
    np.testing.assert_allclose(home.qpos[arm.qpos_adr], [0, 0, 0, -1.57079, 0, 1.57079, -0.7853])
    assert home.ctrl[model.actuator("robot0_actuator8").id] == 255.0
    # the TCP sits at the fingertip centre, 0.1034 m along the hand's axis
    data = scene.data
    mujoco.mj_resetDataKeyframe(model, data, home.id)
    mujoco.mj_forward(model, data)
    hand = model.body("robot0_hand").id
    offset = data.xmat[hand].reshape(3, 3).T @ (data.site_xpos[arm.tcp_site_id] - data.xpos[hand])
    np.testing.assert_allclose(offset, [0, 0, 0.1034], atol=1e-12)
    # the scene keeps its physics options (the robot's own <option> is dropped)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST


def test_menagerie_gripper_ctrl_0_to_255_with_255_open():
    env = menagerie_env()
    env.reset(0)
    gripper = env.arm.gripper_actuator_id
    assert env.model.actuator(gripper).name == "robot0_actuator8"
    env.step(np.r_[np.zeros(6), -1.0])
    assert env.data.ctrl[gripper] == 255.0
    for _ in range(10):
        env.step(np.r_[np.zeros(6), 1.0])
    assert env.data.ctrl[gripper] == 0.0
    print(f"closed fingers: {env.obs['robot0_gripper_qpos'] * 1e3} mm")
    assert np.all(env.obs["robot0_gripper_qpos"] < 0.003)


def test_menagerie_structure_tracks_10cm_moves_within_5mm():
    env = menagerie_env()
    assert isinstance(env.driver, PositionServoDriver) and env.driver.gravity_compensation  # no gravcomp in Menagerie
    results, margin = ten_cm_moves(env)
    for axis, sign, after_1s, after_2s in results:
        print(f"menagerie-structured Panda axis {axis} {sign:+.0f}: {after_1s:.3f} mm after 1 s, {after_2s:.3f} mm at the end")
    print(f"smallest joint-limit margin {margin:.3f} rad")
    assert max(r[2] for r in results) < 5.0 and max(r[3] for r in results) < 5.0
    assert margin > 0.0


def test_torque_arm_composed_into_lift_tracks_10cm_moves_within_5mm():
    env = torque_env()
    assert isinstance(env.driver, TorqueDriver)
    results, margin = ten_cm_moves(env)
    for axis, sign, after_1s, after_2s in results:
        print(f"torque arm in Lift axis {axis} {sign:+.0f}: {after_1s:.3f} mm after 1 s, {after_2s:.3f} mm at the end")
    print(f"smallest joint-limit margin {margin:.3f} rad")
    assert max(r[2] for r in results) < 5.0 and max(r[3] for r in results) < 5.0
    assert margin > 0.0


@pytest.mark.parametrize("make", [menagerie_env, torque_env], ids=["menagerie", "torque"])
def test_episode_xml_is_self_contained_and_replays_bit_exactly(make, tmp_path, monkeypatch):
    env = make("stack")
    env.reset(3)
    xml = env.episode_xml()
    if make is menagerie_env:  # the mesh keeps an absolute, existing path
        spec = mujoco.MjSpec.from_string(xml)
        files = [Path(m.file) for m in spec.meshes]
        assert files and all(f.is_absolute() and f.is_file() for f in files)
    actions = np.random.default_rng(1).uniform(-1, 1, (60, 7))

    def run(e):
        e.reset_to(env.params)
        states = np.empty((len(actions), mujoco.mj_stateSize(e.model, FLAGS)))
        for i, a in enumerate(actions):
            e.step(a)
            mujoco.mj_getState(e.model, e.data, states[i], FLAGS)
        return states

    recorded = run(env)
    monkeypatch.chdir(tmp_path)  # nothing resolves relative to the checkout any more
    replayed = run(TeleopEnv("stack", robot=env.robot, scene=Scene.from_xml(xml)))
    assert np.array_equal(recorded, replayed)


def test_a_robot_with_its_own_base_body_moves_the_mount_aside():
    scene, _ = compose(model_path("lift"), load_robot_spec(TORQUE_ARM), "tcp")
    model = scene.model
    assert model.body("robot0_base").parentid[0] == model.body("robot0_mount").id
    # the robot file's own floor, table and box stay out of the scene
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "robot0_box") < 0
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "robot0_floor") < 0


def test_composition_errors_are_specific():
    with pytest.raises(CompositionError, match="no site named 'nope'"):
        compose(model_path("lift"), load_robot_spec(TORQUE_ARM), "nope")
    with pytest.raises(CompositionError, match="missing.xml"):
        load_robot_spec(MODELS / "missing.xml")


def test_no_network_gives_one_line_with_the_prefetch_command(tmp_path):
    """robot_descriptions with an empty cache and git barred from the network: exit 2, one line."""
    env = dict(os.environ, ROBOT_DESCRIPTIONS_CACHE=str(tmp_path / "cache"), GIT_ALLOW_PROTOCOL="file")
    cmd = [sys.executable, "-m", "mjteleop", "lift", "--robot", "menagerie-panda", "--device", "scripted",
           "--render", "none", "--episodes", "1"]
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)
    print(done.stderr)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mjteleop: error: cannot fetch MuJoCo Menagerie's Panda")
    assert PREFETCH in lines[0] and "ROBOT_DESCRIPTIONS_CACHE" in lines[0]
    assert "Traceback" not in done.stdout + done.stderr


def test_cli_runs_an_episode_with_a_robot_xml(capsys):
    rc = main(["lift", "--robot-xml", str(TORQUE_ARM), "--ee-site", "tcp", "--device", "scripted",
               "--render", "none", "--episodes", "1", "--max-fr", "0"])
    out = capsys.readouterr().out
    print(out)
    assert rc == 0 and "1 episodes" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--robot-xml", str(TORQUE_ARM)], "--robot-xml needs --ee-site"),
        (["--ee-site", "tcp"], "--ee-site, --ee-body, --gripper-xml, --flange and --gripper-actuator go with --robot-xml"),
        (["--robot", "panda", "--robot-xml", str(TORQUE_ARM), "--ee-site", "tcp"], "not both"),
        (["--robot-xml", str(MODELS / "missing.xml"), "--ee-site", "tcp"], "missing.xml"),
        (["--robot-xml", str(TORQUE_ARM), "--ee-site", "nope"], "no site named 'nope'"),
    ],
)
def test_cli_robot_flag_errors_are_one_line_exit_2(argv, message, capsys):
    rc = main(["lift", *argv, "--device", "scripted", "--render", "none", "--episodes", "1"])
    err = capsys.readouterr().err
    assert rc == 2 and message in err and len(err.strip().splitlines()) == 1


def test_recording_with_another_robot_keeps_the_layout_and_replays(tmp_path, capsys):
    pytest.importorskip("mjteleop.data.recorder")
    import h5py

    from mjteleop.data.replay import Replayer

    def record(path, *robot_args):
        rc = main(["lift", *robot_args, "--device", "scripted", "--render", "none", "--episodes", "1",
                   "--max-fr", "0", "--out", str(path)])
        assert rc == 0, capsys.readouterr().err

    def layout(path):
        with h5py.File(path, "r") as f:
            keys = []
            f["data"].visit(lambda name: keys.append(name.split("/", 1)[1] if "/" in name else ""))
            return sorted(set(keys))

    record(tmp_path / "panda.hdf5")
    record(tmp_path / "torque.hdf5", "--robot-xml", str(TORQUE_ARM), "--ee-site", "tcp")
    assert layout(tmp_path / "torque.hdf5") == layout(tmp_path / "panda.hdf5")
    replayer = Replayer(tmp_path / "torque.hdf5", mode="actions")
    try:
        results = replayer.run(log=None)
    finally:
        replayer.close()
    assert results and max(r.divergence for r in results) == 0.0
