"""The IK teleop engine: tracking, drift, robustness to any command, determinism, QP failure."""

import subprocess
import sys
from pathlib import Path

import daqp
import mink
import mujoco
import numpy as np
import pytest
from data_files import record

import mjteleop.controller as controller_module
from mjteleop.cli import main
from mjteleop.controller import TeleopController
from mjteleop.devices.scripted import ScriptedExpert
from mjteleop.env import TABLE_OBSTACLES, TeleopEnv
from mjteleop.ik.kinematic_model import kinematic_model
from mjteleop.ik.solver import DifferentialIK
from mjteleop.ik.teleop import TeleopIK
from mjteleop.sim.bundled import bundled_scene
from mjteleop.sim.robot import hand_geoms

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


# -- the IK's speed work changes no float: reduced kinematic model, QP built in place ------------------------


def _whole_scene_solver(env):
    """The IK on the kinematic model as it was built before it was reduced: every geom, site and body of the scene."""
    joints = [env.model.joint(j).name for j in env.arm.joint_ids]
    ik = TeleopIK(env.model, env.arm, env.control_dt, ik_model=kinematic_model(env.scene.spec, joints),
                  settings=env.ik.solver.settings, hand_geoms=hand_geoms(env.model, env.arm),
                  obstacle_geoms=TABLE_OBSTACLES)
    return ik.solver


def _mink_solve(solver, position, quat):
    """Plain mink: mink.build_ik, daqp on its problem, Configuration.integrate_inplace (the IK before this work)."""
    target = mink.SE3.identity()
    target.wxyz_xyz[:4] = quat
    target.wxyz_xyz[4:] = position
    solver.frame_task.set_target(target)
    problem = mink.build_ik(solver.configuration, solver.tasks, solver.dt, solver.settings.damping, solver.limits)
    delta, _, exitflag, _ = daqp.solve(problem.P, problem.q, problem.G, problem.h, np.full(problem.h.size, -1e30))
    if exitflag < 1 or not np.all(np.isfinite(delta)):
        solver.failures += 1
    else:
        solver.configuration.integrate_inplace(delta / solver.dt, solver.dt)
    return solver.configuration.q[solver.arm.qpos_adr]


def _recorded_solves(env, task, steps, random_commands=False):
    """Each IK solve's input (IK configuration before it, target position, target quaternion) and output, over
    scripted episodes back to back (or random commands)."""
    solver = env.ik.solver
    solve = solver.solve
    records = []

    def recording(position, quat):
        q = solver.configuration.data.qpos.copy()
        result = solve(position, quat)
        records.append((q, position.copy(), quat.copy(), result.copy()))
        return result

    device = ScriptedExpert(task, seed=0)
    rng = np.random.default_rng(7)
    obs, seed = env.reset(0), 0
    device.reset()
    solver.solve = recording
    try:
        for _ in range(steps):
            command = device.read(obs)
            action = rng.uniform(-1, 1, 7) if random_commands else np.r_[command.twist, command.gripper]
            obs = env.step(action)
            if env.success() or env.steps >= env.task.horizon:
                seed += 1
                obs = env.reset(seed)
                device.reset()
    finally:
        del solver.solve
    return records


@pytest.mark.parametrize("task", ["lift", "stack"])
def test_the_qp_built_in_place_is_mink_build_iks_float_for_float(task):
    env = TeleopEnv(task)
    solver = env.ik.solver
    records = _recorded_solves(env, task, 400)
    differing, collision_rows = 0, 0
    for q, position, quat, _ in records:
        solver.configuration.update(q)
        wxyz_xyz = solver.frame_task.transform_target_to_world.wxyz_xyz
        wxyz_xyz[:4] = quat
        wxyz_xyz[4:] = position
        built = [a.copy() for a in solver.qp.build()]
        reference = solver.mink_problem()
        differing += not all(np.array_equal(a, b) for a, b in zip(built, reference))
        collision_rows += int(np.isfinite(built[3][-len(solver.limits[2].geom_id_pairs):]).sum())
    print(f"{task}: {len(records)} QPs ({collision_rows} active hand-table rows), {differing} differ from mink.build_ik's")
    assert differing == 0
    assert collision_rows > 100  # the collision rows were exercised, not only the empty ones


@pytest.mark.parametrize("random_commands", [False, True])
def test_the_reduced_ik_gives_the_joint_targets_of_plain_mink_on_the_whole_scene(random_commands):
    env = TeleopEnv("lift")
    reference = _whole_scene_solver(env)
    reference.posture_task.set_target(env.ik.solver.posture_task.target_q)
    records = _recorded_solves(env, "lift", 400, random_commands)
    worst, differing = 0.0, 0
    for q, position, quat, targets in records:
        reference.configuration.update(q)
        expected = _mink_solve(reference, position, quat)
        worst = max(worst, float(np.abs(expected - targets).max()))
        differing += not np.array_equal(expected, targets)
    model, whole = env.ik.solver.model, reference.model
    print(f"{len(records)} solves ({'random' if random_commands else 'scripted'} commands): IK model {model.ngeom} geoms "
          f"{model.nbody} bodies (whole scene {whole.ngeom} / {whole.nbody}); largest difference {worst:.3g} rad, "
          f"{differing} differ")
    assert worst <= 1e-9
    assert differing == 0  # the same floats: replay of files recorded before stays exact


def test_the_kinematic_model_keeps_the_named_geoms_and_site_where_they_were():
    env = TeleopEnv("lift")
    reduced, whole = env.ik.solver.model, _whole_scene_solver(env).model
    hand = hand_geoms(env.model, env.arm)
    kept = sorted(reduced.geom(g).name for g in range(reduced.ngeom))
    assert kept == sorted([*hand, *TABLE_OBSTACLES])
    assert [reduced.site(s).name for s in range(reduced.nsite)] == [env.robot.tcp_site]
    assert reduced.nmesh == 0 and mujoco.mj_name2id(reduced, mujoco.mjtObj.mjOBJ_BODY, "cube_main") < 0
    reduced_data, whole_data = mujoco.MjData(reduced), mujoco.MjData(whole)
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rng.uniform(*reduced.jnt_range.T)
        for model, data in ((reduced, reduced_data), (whole, whole_data)):
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
        for name in kept:
            assert np.array_equal(reduced_data.geom(name).xpos, whole_data.geom(name).xpos)
            assert np.array_equal(reduced_data.geom(name).xmat, whole_data.geom(name).xmat)
        site = env.robot.tcp_site
        assert np.array_equal(reduced_data.site(site).xpos, whole_data.site(site).xpos)
        assert np.array_equal(reduced_data.subtree_com[reduced.body("robot0_base").id],
                              whole_data.subtree_com[whole.body("robot0_base").id])  # the frame of the Jacobians
    print(f"{reduced.ngeom} of {whole.ngeom} geoms, {reduced.nbody} of {whole.nbody} bodies, {reduced.nsite} of "
          f"{whole.nsite} sites; poses equal at 200 configurations")


def test_a_file_recorded_with_plain_mink_on_the_whole_scene_replays_exactly(tmp_path, monkeypatch, capsys):
    # Record as mjteleop did before the reduced model and the in-place QP, then replay with today's IK.
    whole_model = kinematic_model
    monkeypatch.setattr(controller_module, "kinematic_model", lambda spec, joints, *_: whole_model(spec, joints))
    calls = []
    monkeypatch.setattr(DifferentialIK, "solve", lambda self, p, q: calls.append(1) or _mink_solve(self, p, q))
    path = tmp_path / "plain_mink.hdf5"
    assert record(path, episodes=3, seed=11) == 0
    monkeypatch.undo()
    assert calls
    capsys.readouterr()
    assert main(["replay", str(path), "--mode", "actions", "--render", "none"]) == 0
    out = capsys.readouterr().out
    print(out)
    assert out.strip().splitlines()[-1] == "max state divergence: 0"


def test_the_qp_built_in_place_on_a_whole_model_with_a_free_cube_is_mink_build_iks():
    # Without spec= the IK runs on the simulated model itself: the cube's free joint, the fingers' equality.
    scene = bundled_scene("lift")
    model, data = scene.model, scene.data
    controller = TeleopController(model, "gripper0_right_grip_site", obstacle_geoms=TABLE_OBSTACLES)
    solver = controller.ik.solver
    assert solver.model is model and solver.posture_task._v_ids is not None
    controller.reset(data)
    rng = np.random.default_rng(2)
    differing = 0
    position, quat = controller.target.position.copy(), controller.target.quat.copy()  # on the TCP after reset
    for _ in range(100):
        solver.solve(position + rng.uniform(-0.03, 0.03, 3), quat)  # leaves its target set for the comparison
        built = [a.copy() for a in solver.qp.build()]
        reference = solver.mink_problem()
        differing += not all(np.array_equal(a, b) for a, b in zip(built, reference))
    print(f"whole model ({model.nv} dofs): {differing} of 100 QPs differ from mink.build_ik's")
    assert differing == 0


# -- daqp's C function called on the QP's arrays; collision pairs skipped without mj_geomDistance ----------------


def _rebuilt_qps(env, task, random_commands):
    """Each recorded solve's QP rebuilt in place (the solver's arrays hold it after each yield)."""
    solver = env.ik.solver
    for q, position, quat, _ in _recorded_solves(env, task, 300, random_commands):
        solver.configuration.update(q)
        wxyz_xyz = solver.frame_task.transform_target_to_world.wxyz_xyz
        wxyz_xyz[:4] = quat
        wxyz_xyz[4:] = position
        yield solver.qp.build()


@pytest.mark.parametrize("task", ["lift", "stack"])
def test_daqps_c_function_called_directly_solves_the_loops_qps_as_daqp_solve_does(task):
    env = TeleopEnv(task)
    solver = env.ik.solver
    assert solver._daqp is not None  # this install's daqp has the structs daqp_direct knows: the fast path runs
    solved, differing, iterations = 0, 0, []
    for random_commands in (False, True):
        for H, c, G, h in _rebuilt_qps(env, task, random_commands):
            expected, _, flag, info = daqp.solve(H, c, G, h, np.full(h.size, -1e30))
            x, direct_flag = solver._daqp.solve()
            differing += not (direct_flag == flag and np.array_equal(x, expected))
            solved += 1
            iterations.append(info["iterations"])
    print(f"{task}: {solved} QPs (daqp iterations up to {max(iterations)}, mean {np.mean(iterations):.2f}), "
          f"{differing} solved differently by the direct call")
    assert differing == 0
    assert max(iterations) >= 3  # QPs with active constraints, not only unconstrained steps


@pytest.mark.parametrize("unknown", ["release", "settings"])
def test_a_daqp_whose_structs_are_not_known_is_called_through_daqp_solve_with_the_same_targets(monkeypatch, unknown):
    from mjteleop.ik import daqp_direct

    direct = TeleopEnv("lift")
    if unknown == "release":
        monkeypatch.setattr(daqp_direct, "KNOWN_RELEASES", frozenset({"0.0.1"}))
    else:
        monkeypatch.setitem(daqp_direct._DEFAULTS, "primal_tol", 2e-6)  # a settings struct this module does not know
    wrapped = TeleopEnv("lift")
    assert direct.ik.solver._daqp is not None and wrapped.ik.solver._daqp is None
    targets = {}
    for name, env in (("direct", direct), ("wrapped", wrapped)):
        targets[name] = [records[3] for records in _recorded_solves(env, "lift", 300, random_commands=True)]
    same = sum(np.array_equal(a, b) for a, b in zip(targets["direct"], targets["wrapped"]))
    print(f"{same} of {len(targets['direct'])} joint targets the same through daqp.solve as through the direct call")
    assert same == len(targets["direct"]) == len(targets["wrapped"])


def _hil_lift() -> TeleopEnv:
    """Lift with gym-hil 0.1.14's Panda and 2F-85: mesh geoms on the hand, 15 collision pairs with the table."""
    from side_env import GYM_HIL
    from mjteleop.sim.compose import RobotOptions, task_scene

    xml = GYM_HIL.extracted() / "gym_hil" / "assets" / "panda.xml"
    scene, robot, _ = task_scene("lift", RobotOptions(robot_xml=str(xml), ee_site="pinch"))
    return TeleopEnv("lift", robot=robot, scene=scene)


@pytest.mark.parametrize("task", ["lift", "stack", "gym-hil lift"])
def test_collision_pairs_skipped_by_their_bounds_are_out_of_range(task):
    env = _hil_lift() if task == "gym-hil lift" else TeleopEnv(task)
    task = task.split()[-1]  # the scripted expert's task
    solver = env.ik.solver
    rows = next(block for block in solver.qp.rows if type(block).__name__ == "_CollisionRows")
    model, data = solver.model, solver.configuration.data
    distmax = rows.limit.collision_detection_distance
    pair_skips, group_skips, measured, wrong = 0, 0, 0, 0
    for q, *_ in _recorded_solves(env, task, 400, random_commands=False):
        solver.configuration.update(q)
        for group in rows.groups:
            group_out = group.gap() > group.limit
            beyond, heights = group.heights()
            for reach, index, _, geom1, geom2, *_ in group.members:
                height = heights[index]
                out = mujoco.mj_geomDistance(model, data, geom1, geom2, distmax, None)
                skipped = group_out or height - beyond > reach
                group_skips += group_out
                pair_skips += skipped and not group_out  # skipped by the pair's own bound, not the group's
                measured += not skipped
                wrong += skipped and abs(out - distmax) >= 1e-12
    print(f"{task}: {group_skips} pairs skipped with their group, {pair_skips} by their own bound, {measured} measured; "
          f"{wrong} of the skipped within the detection distance")
    assert wrong == 0
    assert pair_skips > 100 and group_skips > 100


STARTUP_CHILD = """
import sys
import numpy as np
from mjteleop.devices.scripted import ScriptedExpert
from mjteleop.env import TeleopEnv
env = TeleopEnv("lift")
device = ScriptedExpert("lift", seed=0)
obs = env.reset(0)
for _ in range(20):
    command = device.read(obs)
    obs = env.step(np.r_[command.twist, command.gripper])
loaded = sorted(name for name in ("qpsolvers", "scipy", "scipy.sparse") if name in sys.modules)
import mink, qpsolvers
solver = env.ik.solver
H, c, G, h = solver.mink_problem()
problem = mink.build_ik(solver.configuration, solver.tasks, solver.dt, solver.settings.damping, solver.limits)
velocity = mink.solve_ik(solver.configuration, solver.tasks, solver.dt, "daqp", solver.settings.damping, limits=solver.limits)
print(loaded, type(problem) is qpsolvers.Problem, np.array_equal(problem.P, H), velocity.shape == (solver.model.nv,))
"""


def test_teleop_steps_import_no_qpsolvers_and_mink_still_has_the_real_one_after():
    out = subprocess.run([sys.executable, "-c", STARTUP_CHILD], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).parent).stdout.strip().splitlines()[-1]
    print(f"imported by 20 teleop steps among qpsolvers/scipy, then build_ik is qpsolvers.Problem, same H, solve_ik: {out}")
    assert out == "[] True True True"
