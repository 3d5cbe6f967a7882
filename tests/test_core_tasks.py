"""Lift and Stack: seeded randomisation, success checks, staged rewards, observations."""

import mujoco
import numpy as np
import pytest

from mjteleop.env import TeleopEnv
from mjteleop.tasks.lift import HALF_SIZE_RANGE, PLACEMENT_RANGE


@pytest.fixture(scope="module")
def lift():
    return TeleopEnv("lift")


@pytest.fixture(scope="module")
def stack():
    return TeleopEnv("stack")


def _settle(env, steps=10):
    for _ in range(steps):
        env.step(np.r_[np.zeros(6), -1.0])


def test_lift_reset_draws_robosuite_ranges_and_is_seeded(lift):
    sizes, xy, yaws = [], [], []
    for seed in range(200):
        params = lift.task.sample(np.random.default_rng(seed))
        sizes.append(params["cube_half_size"])
        xy.append(params["cube_xy"])
        yaws.append(params["cube_yaw"])
    sizes, xy, yaws = np.array(sizes), np.array(xy), np.array(yaws)
    assert sizes.min() >= HALF_SIZE_RANGE[0] and sizes.max() <= HALF_SIZE_RANGE[1]
    assert np.ptp(sizes) > 0.0015  # the whole range is used, per axis independently
    assert not np.allclose(sizes[:, 0], sizes[:, 1])
    assert np.abs(xy).max() <= PLACEMENT_RANGE and np.abs(xy).max() > 0.9 * PLACEMENT_RANGE
    assert yaws.min() >= 0 and yaws.max() < 2 * np.pi and np.ptp(yaws) > 5.0
    assert lift.task.sample(np.random.default_rng(7)) == lift.task.sample(np.random.default_rng(7))


def test_lift_reset_places_the_resized_cube_at_rest_on_the_table(lift):
    obs = lift.reset(11)
    half = np.array(lift.params["cube_half_size"])
    np.testing.assert_array_equal(lift.model.geom_size[lift.task.cube.geom_id], half)
    assert obs["cube_pos"][2] == pytest.approx(0.8 + half[2])
    _settle(lift, 20)
    assert abs(obs["cube_pos"][2] - (0.8 + half[2])) < 5e-4  # neither sinks nor jumps
    assert not lift.success()


def test_lift_success_and_reward_stages(lift):
    lift.reset(3)
    cube = lift.task.cube
    dist = np.linalg.norm(lift.data.site_xpos[lift.arm.tcp_site_id] - lift.data.xpos[cube.body_id])
    assert lift.reward() == pytest.approx((1 - np.tanh(10 * dist)) / 2.25)  # reaching only
    # Raise the cube 5 cm above the table: success, full reward; 3.5 cm is not enough.
    lift.data.qpos[cube.qpos_adr : cube.qpos_adr + 3] = [0, 0, 0.8 + 0.05]
    mujoco.mj_forward(lift.model, lift.data)
    assert lift.success() and lift.reward() == 1.0
    lift.data.qpos[cube.qpos_adr + 2] = 0.8 + 0.035
    mujoco.mj_forward(lift.model, lift.data)
    assert not lift.success() and lift.reward() < 1 / 2.25


def test_lift_grasp_adds_the_grasp_stage(lift):
    """The expert's closed grip on the cube: both finger pads touch it, reward gains 0.25 / 2.25."""
    from mjteleop.devices.scripted import ScriptedExpert

    expert = ScriptedExpert("lift", seed=0)
    obs = lift.reset(0)
    expert.reset()
    while expert.phase_name != "lift":
        command = expert.read(obs)
        obs = lift.step(np.r_[command.twist, command.gripper])
    assert lift.task.gripper.grasping(lift.data, lift.task.cube.geom_id)
    dist = np.linalg.norm(lift.data.site_xpos[lift.arm.tcp_site_id] - lift.data.xpos[lift.task.cube.body_id])
    assert lift.reward() == pytest.approx((1 - np.tanh(10 * dist) + 0.25) / 2.25)


def test_stack_reset_never_overlaps(stack):
    for seed in range(300):
        params = stack.task.sample(np.random.default_rng(seed))
        a, b = np.array(params["cubeA_xy"]), np.array(params["cubeB_xy"])
        assert np.linalg.norm(a - b) >= 0.1
        assert np.abs(np.r_[a, b]).max() <= 0.08


def test_stack_success_needs_a_resting_on_b_and_released(stack):
    stack.reset(5)
    a, b = stack.task.cube_a, stack.task.cube_b
    assert not stack.success()
    # Put A on B and let it settle: success.
    b_pos = stack.data.qpos[b.qpos_adr : b.qpos_adr + 3].copy()
    stack.data.qpos[a.qpos_adr : a.qpos_adr + 3] = b_pos + [0, 0, 0.025 + 0.02 + 0.001]
    stack.data.qpos[a.qpos_adr + 3 : a.qpos_adr + 7] = stack.data.qpos[b.qpos_adr + 3 : b.qpos_adr + 7]
    mujoco.mj_forward(stack.model, stack.data)
    _settle(stack, 10)
    assert stack.success()
    assert stack.reward() == 1.0
    # A beside B on the table: not stacked.
    stack.data.qpos[a.qpos_adr : a.qpos_adr + 3] = b_pos + [0.06, 0, -0.005]
    mujoco.mj_forward(stack.model, stack.data)
    _settle(stack, 10)
    assert not stack.success() and stack.reward() < 0.5


def test_observations_have_robosuite_names_and_values(lift, stack):
    obs = lift.reset(0)
    for key, size in {"robot0_joint_pos": 7, "robot0_joint_pos_cos": 7, "robot0_joint_pos_sin": 7,
                      "robot0_joint_vel": 7, "robot0_eef_pos": 3, "robot0_eef_quat": 4,
                      "robot0_gripper_qpos": 2, "robot0_gripper_qvel": 2, "cube_pos": 3,
                      "cube_quat": 4, "gripper_to_cube_pos": 3, "object": 10}.items():
        assert obs[key].shape == (size,), key
    np.testing.assert_allclose(obs["robot0_joint_pos_cos"], np.cos(obs["robot0_joint_pos"]))
    # robosuite 1.5.2's conventions: cube - eef; finger_joint2 mirrored (open at -0.04)
    np.testing.assert_allclose(obs["gripper_to_cube_pos"], obs["cube_pos"] - obs["robot0_eef_pos"])
    np.testing.assert_allclose(obs["robot0_gripper_qpos"], [0.04, -0.04], atol=1e-3)
    w = np.cos(lift.params["cube_yaw"] / 2)
    assert abs(obs["cube_quat"][3]) == pytest.approx(abs(w))  # xyzw: w last
    np.testing.assert_array_equal(obs["object"], np.r_[obs["cube_pos"], obs["cube_quat"], obs["gripper_to_cube_pos"]])
    sobs = stack.reset(0)
    assert sobs["object"].shape == (23,)
    np.testing.assert_allclose(sobs["cubeA_to_cubeB"], sobs["cubeB_pos"] - sobs["cubeA_pos"])
    np.testing.assert_allclose(sobs["gripper_to_cubeA"], sobs["cubeA_pos"] - sobs["robot0_eef_pos"])
    np.testing.assert_allclose(sobs["gripper_to_cubeB"], sobs["cubeB_pos"] - sobs["robot0_eef_pos"])
    # robosuite's order of the object modality
    np.testing.assert_array_equal(sobs["object"], np.concatenate([sobs[k] for k in (
        "cubeA_pos", "cubeA_quat", "cubeB_pos", "cubeB_quat", "cubeA_to_cubeB", "gripper_to_cubeA", "gripper_to_cubeB")]))
