"""The IK teleop engine: tracking, drift, robustness to any command, determinism, QP failure."""

import mujoco
import numpy as np
import pytest

from mjteleop.env import TeleopEnv

OPEN = -1.0


@pytest.fixture(scope="module")
def env():
    return TeleopEnv("lift")


def _step(env, twist, gripper=OPEN):
    env.step(np.r_[twist, gripper])


def _tcp_quat(env):
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, env.data.site_xmat[env.arm.tcp_site_id])
    return quat


def _angle_deg(qa, qb):
    diff = np.zeros(3)
    mujoco.mju_subQuat(diff, qa, qb)
    return float(np.degrees(np.linalg.norm(diff)))


def _move_to(env, goal, steps=60):
    """Bring the TCP to a start pose with small proportional commands."""
    for _ in range(steps):
        _step(env, np.r_[np.clip(10 * (goal - env.obs["robot0_eef_pos"]), -0.3, 0.3), np.zeros(3)])


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("sign", [1, -1])
def test_10cm_move_ends_within_5mm_within_1s(env, axis, sign):
    env.reset(0)
    start = env.obs["robot0_eef_pos"].copy()
    goal = start.copy()
    goal[axis] += sign * 0.10
    twist = np.zeros(6)
    twist[axis] = sign * 0.2  # 1 cm per step: the 10 cm command takes 10 steps (0.5 s)
    errors = []
    for k in range(40):
        _step(env, twist if k < 10 else np.zeros(6))
        errors.append(np.linalg.norm(env.obs["robot0_eef_pos"] - goal))
    errors = np.array(errors) * 1e3
    within = np.flatnonzero(errors < 5.0)
    print(f"axis {axis} sign {sign}: {errors[19]:.2f} mm after 1 s, {errors[-1]:.3f} mm after 2 s")
    assert within.size and (within[0] + 1) * env.control_dt <= 1.0
    assert np.all(errors[within[0]:] < 5.0)  # and it stays there
    off_axis = np.delete(env.obs["robot0_eef_pos"] - start, axis)
    assert np.abs(off_axis).max() < 2e-3  # a straight move


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("sign", [1, -1])
def test_30_degree_rotation_within_2_degrees(env, axis, sign):
    # From the working pose over the table centre. (From the home pose, pitching back 30 degrees
    # would need joint 6 beyond its 3.7525 rad limit: the Panda cannot do that there.)
    env.reset(0)
    _move_to(env, np.array([0.0, 0.0, 1.0]))
    start_pos, start_quat = env.obs["robot0_eef_pos"].copy(), _tcp_quat(env)
    angle = np.radians(30)
    rotvec = np.zeros(3)
    rotvec[axis] = sign
    delta, goal = np.zeros(4), np.zeros(4)
    mujoco.mju_axisAngle2Quat(delta, rotvec, angle)
    mujoco.mju_mulQuat(goal, delta, start_quat)
    per_step = 0.1 * 0.5  # rad per step at twist 0.1
    full, rest = divmod(angle, per_step)
    errors = []
    for k in range(int(full) + 21):
        twist = np.zeros(6)
        twist[3 + axis] = sign * (0.1 if k < full else (rest / per_step * 0.1 if k == full else 0.0))
        _step(env, twist)
        errors.append(_angle_deg(goal, _tcp_quat(env)))
    print(f"rotation axis {axis} sign {sign}: {errors[-1]:.3f} deg after 1 s of holding")
    assert errors[-1] < 2.0
    assert np.linalg.norm(env.obs["robot0_eef_pos"] - start_pos) < 5e-3  # rotation about the TCP


def test_zero_command_for_10s_drifts_under_1mm(env):
    env.reset(0)
    start, quat = env.obs["robot0_eef_pos"].copy(), _tcp_quat(env)
    for _ in range(200):
        _step(env, np.zeros(6))
    drift = np.linalg.norm(env.obs["robot0_eef_pos"] - start)
    print(f"drift over 10 s: {drift * 1e3:.2e} mm, {_angle_deg(quat, _tcp_quat(env)):.2e} deg")
    assert drift < 1e-3


def test_10000_random_commands_stay_finite_and_inside_joint_limits(env):
    """Random twists, long pushes into the table, joint limits and a stretched-out arm."""
    rng = np.random.default_rng(1)
    env.reset(1)
    low, high = env.arm.joint_range.T
    worst = np.inf
    for k in range(10_000):
        phase = (k // 500) % 4
        if phase == 0:
            action = rng.uniform(-1, 1, 7)
        elif phase == 1:  # press down into the table
            action = np.r_[rng.uniform(-0.2, 0.2, 2), -1.0, rng.uniform(-0.2, 0.2, 3), rng.uniform(-1, 1)]
        elif phase == 2:  # reach out along one direction until fully stretched
            direction = [1.0, 0.0, 0.3] if (k // 2000) % 2 == 0 else [0.0, 1.0, 1.0]
            action = np.r_[direction, 0, 0, 0, 1.0]
        else:  # spin the wrist into its limits
            action = np.r_[0, 0, 0, np.sign(rng.uniform(-1, 1, 3)), -1.0]
        obs = env.step(action)
        q = obs["robot0_joint_pos"]
        assert np.all(np.isfinite(env.data.qpos)) and np.all(np.isfinite(env.data.qvel))
        worst = min(worst, float(np.min(np.r_[q - low, high - q])))
        if k % 1000 == 999:
            env.reset(k)
    print(f"smallest distance to a joint limit over 10,000 commands: {worst:.4f} rad; QP failures: {env.ik.solver.failures}")
    assert worst >= 0.0


def test_target_is_leashed_to_a_blocked_arm(env):
    """Pressing into the table for 5 s: the target never runs more than the leash below the TCP."""
    env.reset(2)
    _move_to(env, np.array([0.1, 0.1, 0.84]))
    for _ in range(100):
        _step(env, np.r_[0, 0, -1.0, 0, 0, 0])
        gap = np.linalg.norm(env.ik.target.position - env.obs["robot0_eef_pos"])
        assert gap <= env.ik.target.leash.distance + 0.05 * 1.0 + 1e-9  # leash plus one step
    assert env.ik.target.position[2] >= 0.81  # the workspace box
    # Letting go: the arm comes back up at once, no wound-up target to unwind.
    z = env.obs["robot0_eef_pos"][2]
    for _ in range(10):
        _step(env, np.r_[0, 0, 0.2, 0, 0, 0])
    assert env.obs["robot0_eef_pos"][2] > z + 0.05


def test_same_start_and_commands_give_bit_identical_states():
    flags = mujoco.mjtState.mjSTATE_INTEGRATION
    rng = np.random.default_rng(3)
    actions = rng.uniform(-1, 1, (300, 7))

    def run():
        env = TeleopEnv("stack")
        env.reset(4)
        states = np.empty((len(actions), mujoco.mj_stateSize(env.model, flags)))
        for i, action in enumerate(actions):
            env.step(action)
            mujoco.mj_getState(env.model, env.data, states[i], flags)
        return states

    assert np.array_equal(run(), run())


def test_failed_qp_holds_the_last_joint_targets(env):
    env.reset(0)
    solver = env.ik.solver
    held = solver.joint_targets.copy()
    # An IK configuration far outside joint 4's range makes the limits contradict each other:
    # the configuration limit demands a step back larger than the velocity limit allows.
    q = solver.configuration.q.copy()
    q[3] = -3.5
    solver.configuration.update(q)
    held = solver.joint_targets.copy()
    failures = solver.failures
    targets = env.ik.step(env.data, np.r_[0.5, 0, 0, 0, 0, 0])
    assert solver.failures == failures + 1
    np.testing.assert_array_equal(targets, held)
