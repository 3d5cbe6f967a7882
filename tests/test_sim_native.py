"""The native torque driver (mjteleop.sim.native) against today's Python PD: tracking in mm on the same commands,
exact replay of files recorded with it, old files still replayed by the Python PD, rewind, the embedding API, and
the batched physics steps (mjteleop.sim.batch) against the Python loop of mj_step, to the bit."""

from __future__ import annotations

import io
import json

import h5py
import mujoco
import numpy as np
import pytest

from data_files import record
from mjteleop.cli import main
from mjteleop.command import Command
from mjteleop.data.recorder import HDF5Recorder
from mjteleop.devices.scripted import ScriptedExpert
from mjteleop.env import TeleopEnv
from mjteleop.session import Session
from mjteleop.sim.actuation import PDGains, TorqueDriver
from mjteleop.sim.native import DRIVE_TENDON, NativeTorqueDriver

NATIVE, PYTHON = PDGains(), PDGains(driver="python")


@pytest.fixture(scope="module")
def envs():
    return {"native": TeleopEnv("lift", gains=NATIVE), "python": TeleopEnv("lift", gains=PYTHON)}


def _ten_cm(env, axis, sign):
    """mm from the goal after 1 s and 2 s of a 10 cm move (10 steps of 1 cm, then zero), and the TCP path."""
    env.reset(0)
    goal = env.obs["robot0_eef_pos"].copy()
    goal[axis] += sign * 0.10
    path = []
    for k in range(40):
        twist = np.zeros(6)
        twist[axis] = sign * 0.2 if k < 10 else 0.0
        env.step(np.r_[twist, -1.0])
        path.append(env.obs["robot0_eef_pos"].copy())
    path = np.array(path)
    errors = np.linalg.norm(path - goal, axis=1) * 1e3
    return errors[19], errors[-1], path


def test_the_native_driver_runs_on_a_run_time_model_and_model_file_keeps_the_plain_motors(envs):
    env = envs["native"]
    env.reset(0)
    assert isinstance(env.driver, NativeTorqueDriver) and type(envs["python"].driver) is TorqueDriver
    assert env.controller.gains.driver == "native" and "run by MuJoCo's actuators" in env.controller.summary()
    recorded = mujoco.MjModel.from_xml_string(env.episode_xml())
    assert recorded.ntendon == 0 and not np.any(recorded.body_gravcomp) and env.model.ntendon == 7
    assert mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_TENDON, DRIVE_TENDON.format(0)) >= 0
    arm = env.arm.actuator_ids
    assert np.all(recorded.actuator_trntype[arm] == mujoco.mjtTrn.mjTRN_JOINT) and np.all(recorded.actuator_biastype[arm] == 0)
    state = mujoco.mjtState.mjSTATE_INTEGRATION
    assert (recorded.nu, recorded.na, mujoco.mj_stateSize(recorded, state)) == (env.model.nu, env.model.na,
                                                                                mujoco.mj_stateSize(env.model, state))


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("sign", [1, -1])
def test_native_tracks_10cm_moves_as_the_python_pd_does(envs, axis, sign):
    native_1s, native_2s, native_path = _ten_cm(envs["native"], axis, sign)
    python_1s, python_2s, python_path = _ten_cm(envs["python"], axis, sign)
    apart = np.abs(native_path - python_path).max() * 1e3
    print(f"axis {axis} sign {sign}: native {native_1s:.3f} / {native_2s:.3f} mm after 1 / 2 s, python "
          f"{python_1s:.3f} / {python_2s:.3f} mm; paths at most {apart:.2f} mm apart")
    assert native_1s < 1.0 and native_2s < 1.0  # the test_core_ik limit is 5 mm
    assert apart < 3.0


def test_native_holds_still_for_10_s_under_1_um(envs):
    env = envs["native"]
    env.reset(0)
    start = env.obs["robot0_eef_pos"].copy()
    for _ in range(200):
        env.step(np.r_[np.zeros(6), -1.0])
    drift = np.linalg.norm(env.obs["robot0_eef_pos"] - start) * 1e6
    print(f"drift over 10 s: {drift:.4f} um")
    assert drift < 1.0


@pytest.mark.parametrize("task", ["lift", "stack"])
def test_the_expert_succeeds_as_often_and_how_often_the_pd_is_scaled(task):
    rows = {}
    for name, gains in (("native", NATIVE), ("python", PYTHON)):
        env = TeleopEnv(task, gains=gains)
        expert = ScriptedExpert(task, seed=0)
        successes, lengths = 0, []
        for seed in range(10):
            obs = env.reset(seed)
            expert.reset()
            while env.steps < env.task.horizon and not env.success():
                command = expert.read(obs)
                obs = env.step(np.r_[command.twist, command.gripper])
            successes += env.success()
            lengths.append(env.steps)
        rows[name] = successes, float(np.mean(lengths))
        if name == "native":
            scaled = env.driver.scaled_steps / env.driver.control_steps
    print(f"{task}: native {rows['native'][0]}/10 in {rows['native'][1]:.1f} steps, python {rows['python'][0]}/10 in "
          f"{rows['python'][1]:.1f}; the native PD was scaled down in {scaled:.0%} of its control steps")
    assert rows["native"][0] == 10 and rows["python"][0] == 10
    assert abs(rows["native"][1] - rows["python"][1]) < 5


def test_a_file_recorded_with_the_native_driver_replays_exactly_checks_and_merges(tmp_path, capsys):
    out = tmp_path / "native.hdf5"
    assert record(out, episodes=2) == 0
    with h5py.File(out, "r") as f:
        assert json.loads(f["data"].attrs["mjteleop"])["gains"]["driver"] == "native"
    assert record(out, episodes=1, seed=5) == 0  # appending to it
    capsys.readouterr()
    assert main(["replay", str(out), "--render", "none"]) == 0
    replayed = capsys.readouterr().out
    print(replayed)
    assert replayed.count("max divergence 0 ") == 3 and replayed.strip().endswith("max state divergence: 0")
    assert main(["info", str(out), "--check"]) == 0
    other, merged = tmp_path / "other.hdf5", tmp_path / "merged.hdf5"
    assert record(other, episodes=1, seed=9) == 0
    assert main(["merge", str(out), str(other), "--out", str(merged)]) == 0
    capsys.readouterr()
    assert main(["replay", str(merged), "--render", "none"]) == 0
    assert capsys.readouterr().out.strip().endswith("max state divergence: 0")


def test_files_recorded_before_the_driver_setting_replay_exactly_with_the_python_pd(tmp_path, capsys):
    """A file recorded with the Python PD, whose settings read as before "driver" existed: a session
    appends to it with the Python PD, replay rebuilds the Python PD (divergence 0); the same file with
    "driver": "native" written in diverges."""
    path = tmp_path / "old.hdf5"
    env = TeleopEnv("lift", gains=PYTHON)
    recorder = HDF5Recorder(path, env, device="scripted")
    try:
        Session(env, ScriptedExpert("lift", seed=0), max_fr=0, recorder=recorder, log=io.StringIO()).run(2, seed=0)
    finally:
        recorder.close()
    with h5py.File(path, "r") as f:
        settings = json.loads(f["data"].attrs["mjteleop"])
    assert settings["gains"] == {"frequency": 8.0, "damping_ratio": 1.0, "saturation": "scale"}  # as before "driver"
    assert record(path, episodes=1, seed=4) == 0  # a session appending to it runs the file's Python PD
    capsys.readouterr()
    assert main(["replay", str(path), "--render", "none"]) == 0
    replayed = capsys.readouterr().out
    assert replayed.count("max divergence 0 ") == 3 and replayed.strip().endswith("max state divergence: 0")
    changed = tmp_path / "changed.hdf5"
    changed.write_bytes(path.read_bytes())
    with h5py.File(changed, "r+") as f:
        f["data"].attrs["mjteleop"] = json.dumps({**settings, "gains": {**settings["gains"], "driver": "native"}})
    main(["replay", str(changed), "--render", "none"])
    worst = float(capsys.readouterr().out.strip().rsplit(" ", 1)[-1])
    print(f"the Python PD's file replayed by the native driver: max divergence {worst:.3g}")
    assert worst > 1e-6


def test_restore_continues_bit_exactly(envs):
    env = envs["native"]
    env.reset(3)
    actions = np.random.default_rng(1).uniform(-0.6, 0.6, (60, 7))
    snapshots, states = [], []
    for action in actions:
        snapshots.append(env.snapshot())
        env.step(action)
        states.append(env.snapshot().physics)
    for start in (40, 7):
        env.restore(snapshots[start])
        for i in range(start, 60):
            env.step(actions[i])
            assert np.array_equal(env.snapshot().physics, states[i]), (start, i)


def test_the_embedding_api_with_update_before_each_mj_step_tracks_as_step_does(envs):
    """TeleopController.apply() + update() + the caller's own mj_step give the very states of step()."""
    env = envs["native"]
    controller, model, data = env.controller, env.model, env.data
    commands = [Command(twist=np.r_[0.3, -0.2, 0.1, 0.0, 0.1, 0.0]) for _ in range(15)]
    env.reset(0)
    stepped = []
    for command in commands:
        controller.step(data, command)
        stepped.append(data.qpos.copy())
    env.reset(0)
    for i, command in enumerate(commands):
        controller.apply(data, command)
        for _ in range(controller.substeps):
            controller.update(data)
            mujoco.mj_step(model, data)
        assert np.array_equal(data.qpos, stepped[i]), i


def test_a_saturated_native_pd_keeps_its_direction():
    """Kinova Gen3 + 2F-85, every joint target 0.3 rad away: the native PD is scaled for all joints together
    (the twin of test_embed_robosuite_arms' Python-driver test): the torque beyond gravity is parallel to the PD's."""
    from test_embed_robosuite_arms import hil_gripper, robosuite_arm
    from mjteleop.sim.compose import RobotOptions, task_scene

    scene, robot, _ = task_scene("lift", RobotOptions(robot_xml=robosuite_arm("kinova3"), gripper_xml=hil_gripper(),
                                                      ee_site="pinch"))
    env = TeleopEnv("lift", robot=robot, scene=scene)
    env.reset(0)
    model, data, arm, driver = env.model, env.data, env.arm, env.driver
    assert isinstance(driver, NativeTorqueDriver)
    q = data.qpos[arm.qpos_adr].copy()
    target = q + 0.3
    driver.reset(target, -1.0)
    mujoco.mj_forward(model, data)
    applied = data.qfrc_actuator[arm.dof_adr] - data.qfrc_bias[arm.dof_adr]  # at rest: qfrc_bias is gravity
    pd = driver.inertia @ (driver.kp * (target - q) - driver.kd * data.qvel[arm.dof_adr])
    limits = model.jnt_actfrcrange[arm.joint_ids, 1]
    cosine = applied @ pd / (np.linalg.norm(applied) * np.linalg.norm(pd))
    total = np.abs(data.qfrc_actuator[arm.dof_adr]) / limits
    print(f"PD scaled by {driver.scale:.4f}; torques {np.round(total, 3)} x the limits; cosine to the PD {cosine:.9f}")
    assert 0.0 < driver.scale < 1.0 and np.isclose(total.max(), 1.0) and np.all(total <= 1 + 1e-9)
    assert cosine > 1 - 1e-9


def _after(data: mujoco.MjData, model: mujoco.MjModel) -> dict[str, np.ndarray]:
    state = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_INTEGRATION)  # time, physics, user inputs, warmstart
    return {"state": state, "sensordata": data.sensordata.copy(), "qacc": data.qacc.copy(), "xpos": data.xpos.copy(),
            "warnings": data.warning.number.copy(), "lastinfo": data.warning.lastinfo.copy()}


@pytest.mark.parametrize("case", ["plain", "pushed, earlier warnings", "a warning in the step"])
def test_the_batched_physics_steps_leave_data_as_the_python_loop_does(envs, case):
    """PhysicsBatch.run (mujoco.rollout) against ``data.ctrl[arm] = row; mj_step`` from one state, to the bit: with an
    applied force and warning counts from before (rollout resets both), and with a warning that stops rollout early."""
    env = envs["native"]
    env.reset(2)
    for _ in range(30):
        env.step(np.r_[0.3, -0.2, 0.1, 0.0, 0.1, 0.0, -1.0])
    model, data, driver = env.model, env.data, env.driver
    driver.begin(driver._previous + 0.01)
    rows = driver._rows_ctrl.copy()
    if case != "plain":
        data.xfrc_applied[model.nbody - 1, :3] = [0.4, -0.2, 0.9]
        data.warning[int(mujoco.mjtWarning.mjWARN_CONTACTFULL)].number = 3
    if case == "a warning in the step":
        data.xfrc_applied[model.nbody - 1, :3] = 1e12  # accelerations beyond MuJoCo's limit: a warning and a reset
    start = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_getState(model, data, start, mujoco.mjtState.mjSTATE_INTEGRATION)
    warnings = data.warning.number.copy()
    for row in rows:
        data.ctrl[env.arm.actuator_ids] = row
        mujoco.mj_step(model, data)
    looped = _after(data, model)
    mujoco.mj_setState(model, data, start, mujoco.mjtState.mjSTATE_INTEGRATION)
    data.warning.number[:] = warnings
    driver._batch.run(rows)
    batched = _after(data, model)
    print(f"{case}: warnings after the step {looped['warnings'].tolist()}")
    if case == "a warning in the step":
        assert looped["warnings"][int(mujoco.mjtWarning.mjWARN_BADQACC)] > 0
    for key in looped:
        assert np.array_equal(looped[key], batched[key]), key
    data.xfrc_applied[:] = 0.0
    data.warning.number[:] = 0


def test_a_physics_batch_of_scattered_actuators_matches_the_loop(envs):
    """PhysicsBatch on actuators that are no contiguous run, in no order (the gripper first), against the loop."""
    from mjteleop.sim.batch import PhysicsBatch

    env = envs["native"]
    env.reset(1)
    model, data = env.model, env.data
    actuators = np.array([int(env.arm.gripper_actuator_id), int(env.arm.actuator_ids[4]), int(env.arm.actuator_ids[1])])
    rows = data.ctrl[actuators] + np.random.default_rng(3).uniform(-0.05, 0.05, (10, 3))
    start = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_getState(model, data, start, mujoco.mjtState.mjSTATE_INTEGRATION)
    qpos = data.qpos.copy()
    for row in rows:
        data.ctrl[actuators] = row
        mujoco.mj_step(model, data)
    looped = _after(data, model)
    moved = np.abs(data.qpos - qpos).max()
    mujoco.mj_setState(model, data, start, mujoco.mjtState.mjSTATE_INTEGRATION)
    PhysicsBatch(model, data, len(rows), actuators).run(rows)
    batched = _after(data, model)
    print(f"10 physics steps of 3 scattered actuators: qpos moved up to {moved:.3g}, batched == looped")
    assert moved > 1e-6
    for key in looped:
        assert np.array_equal(looped[key], batched[key]), key
