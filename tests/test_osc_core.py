"""The OSC controller mode (robosuite's OSC_POSE in mjteleop): exact replay and rewind, the scripted expert,
teleop actions, the command line's --controller, and what the files say about it. Real MuJoCo, real HDF5."""

import json

import h5py
import mujoco
import numpy as np
import pytest

from data_files import record
from mjteleop.cli import main
from mjteleop.command import Command
from mjteleop.data.replay import Replayer
from mjteleop.devices.scripted import ScriptedExpert
from mjteleop.env import ControllerError, TeleopEnv
from mjteleop.osc import PANDA_INIT_QPOS
from mjteleop.session import Session

STATE = mujoco.mjtState.mjSTATE_INTEGRATION


def _state(env: TeleopEnv) -> np.ndarray:
    out = np.empty(mujoco.mj_stateSize(env.model, STATE))
    mujoco.mj_getState(env.model, env.data, out, STATE)
    return out


@pytest.fixture(scope="module")
def osc_files(tmp_path_factory):
    """One scripted OSC-mode file per task, recorded through the real command line."""
    folder = tmp_path_factory.mktemp("osc")
    files = {}
    for task in ("lift", "stack"):
        files[task] = folder / f"{task}_osc.hdf5"
        assert record(files[task], "--controller", "osc", task=task, episodes=1, seed=3) == 0
    return files


@pytest.mark.parametrize("task", ["lift", "stack"])
def test_osc_files_replay_their_actions_with_divergence_0(osc_files, task):
    replayer = Replayer(osc_files[task], mode="actions")
    try:
        results = replayer.run()
    finally:
        replayer.close()
    print(task, [(r.demo, r.steps, r.divergence) for r in results])
    assert results and all(r.steps > 20 for r in results)
    assert max(r.divergence for r in results) == 0.0


def test_files_and_info_say_which_controller_made_the_actions(osc_files, tmp_path, capsys):
    ik_file = tmp_path / "lift_ik.hdf5"
    assert record(ik_file, task="lift", episodes=1) == 0
    for path, name, kind in ((osc_files["lift"], "osc", "OSC_POSE"), (ik_file, "ik", "MJTELEOP_IK_DELTA")):
        with h5py.File(path, "r") as f:
            controller = json.loads(f["data"].attrs["mjteleop"])["controller"]
        assert controller["name"] == name and controller["type"] == kind
        capsys.readouterr()
        assert main(["info", str(path)]) == 0
        first = capsys.readouterr().out.splitlines()[0]
        print(first)
        assert first.endswith(f"actions by controller {name}")
    with h5py.File(osc_files["lift"], "r") as f:
        controller = json.loads(f["data"].attrs["mjteleop"])["controller"]
    assert controller["kp"] == 150 and controller["output_max"] == [0.05] * 3 + [0.5] * 3
    assert np.allclose(controller["nullspace_qpos"], PANDA_INIT_QPOS, atol=0, rtol=0)


def test_replay_uses_the_recorded_controller_unless_told(osc_files, capsys):
    path = str(osc_files["lift"])
    assert main(["replay", path, "--mode", "actions", "--render", "none"]) == 0
    default = capsys.readouterr().out
    assert main(["replay", path, "--mode", "actions", "--render", "none", "--controller", "osc"]) == 0
    told_osc = capsys.readouterr().out
    assert main(["replay", path, "--mode", "actions", "--render", "none", "--controller", "ik"]) == 0
    told_ik = capsys.readouterr().out
    divergence = [float(text.rsplit("max state divergence: ", 1)[1]) for text in (default, told_osc, told_ik)]
    print("divergence: recorded controller, --controller osc, --controller ik:", divergence)
    assert divergence[0] == divergence[1] == 0.0
    assert divergence[2] > 0.01  # the IK does not reproduce OSC actions: the choice is real


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["lift", "--controller", "mpc"], "invalid choice: 'mpc'"),
        (["replay", "x.hdf5", "--controller", "pid"], "invalid choice: 'pid'"),
        (["replay", "x.hdf5", "--mode", "states", "--controller", "osc"], "use it with --mode actions"),
    ],
)
def test_bad_controller_values_give_one_line_and_exit_2(argv, needle, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    print(err)
    assert err.count("\n") == 1 and err.startswith("mjteleop: error:") and needle in err


def test_unknown_controller_in_the_api_is_one_clear_error():
    with pytest.raises(ControllerError, match="unknown controller 'mpc'; choose one of: ik, osc"):
        TeleopEnv("lift", controller="mpc")


def test_rewind_is_bit_exact_in_osc_mode():
    env = TeleopEnv("lift", controller="osc")
    rng = np.random.default_rng(4)
    actions = rng.uniform(-1, 1, size=(40, 7))
    env.reset(2)
    start = env.snapshot()  # before the first action, whose first substep is robosuite's special one
    for a in actions[:15]:
        env.step(a)
    middle = env.snapshot()
    first_run = []
    for a in actions[15:]:
        env.step(a)
        first_run.append(_state(env))
    env.restore(middle)
    again = []
    for a in actions[15:]:
        env.step(a)
        again.append(_state(env))
    worst = max(float(np.max(np.abs(x - y))) for x, y in zip(first_run, again))
    env.restore(start)
    for a in actions:
        env.step(a)
    from_start = float(np.max(np.abs(_state(env) - first_run[-1])))
    print(f"rewind: max state difference {worst} (mid-episode), {from_start} (from the episode's start)")
    assert worst == 0.0 and from_start == 0.0


def test_episode_starts_as_robosuite_playback_starts_it():
    env = TeleopEnv("lift", controller="osc")
    env.reset(1)
    state = env.robosuite_state()
    data = env.data
    assert not np.any(data.ctrl) and not np.any(data.qacc_warmstart) and not np.any(data.act)
    before = _state(env)
    env.set_robosuite_state(state)  # what robosuite's playback does with states[0]
    assert np.array_equal(_state(env), before)


@pytest.mark.parametrize(("task", "seeds"), [("lift", range(5)), ("stack", range(3))])
def test_scripted_expert_succeeds_in_osc_mode(task, seeds):
    env = TeleopEnv(task, controller="osc")
    successes = []
    for seed in seeds:
        device = ScriptedExpert(task, seed=seed)
        result = Session(env, device, max_fr=0, rumble=False).run(1, seed)[0]
        successes.append(result.success)
    rate = sum(successes) / len(successes)
    print(f"{task}: scripted expert in OSC mode {rate:.0%} over seeds {list(seeds)}")
    assert rate >= 0.95


def _travel(env: TeleopEnv, axis: int, value: float, steps: int = 10) -> list[float]:
    env.reset(0)
    action = np.zeros(7)
    action[axis] = value
    site = env.osc.site_id
    previous = env.data.site_xpos[site].copy()
    out = []
    for _ in range(steps):
        env.step(action)
        now = env.data.site_xpos[site].copy()
        out.append(float(np.linalg.norm(now - previous)) * 1e3)
        previous = now
    return out


def test_actions_move_the_arm_robosuite_s_distance_and_in_proportion():
    env = TeleopEnv("lift", controller="osc")
    full, half = _travel(env, 0, 1.0), _travel(env, 0, 0.5)
    print("x +1 mm per step:", np.round(full, 1), f"total {sum(full):.1f}")
    print("x +0.5 mm per step:", np.round(half, 1), f"total {sum(half):.1f}")
    assert 80 < sum(full) < 130  # robosuite: 111 mm; the IK mode: 282 mm
    assert 0.45 < sum(half) / sum(full) < 0.55  # robosuite: 50%; the IK mode: 88%
    assert max(full) < 0.05 * 1e3  # never more than one action's goal offset per step


def test_teleop_twist_is_clipped_and_the_goal_kept_in_the_workspace():
    env = TeleopEnv("lift", controller="osc")
    env.reset(0)
    action = np.zeros(7)
    command = Command()
    command.twist[:] = (3.0, 0.0, 0.0, 0.0, 0.0, -2.0)
    command.gripper = 1.0
    env.command_action(command, action)
    assert list(action) == [1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 1.0]  # robosuite's device loop: clip to [-1, 1]
    tcp = env.data.site_xpos[env.osc.site_id].copy()
    lower_z = env.ik.target.workspace.lower[2]
    for _ in range(80):  # push down into the table: the goal may not leave the box
        command.twist[:] = (0.0, 0.0, -1.0, 0.0, 0.0, 0.0)
        env.step(env.command_action(command, action))
        goal, _ = env.osc.goal_world(env.data)
        assert goal[2] >= lower_z - 1e-9
    print(f"grip site went from z {tcp[2]:.3f} to {env.data.site_xpos[env.osc.site_id][2]:.3f} m; box floor {lower_z} m")
    assert env.data.site_xpos[env.osc.site_id][2] > lower_z - 0.01


def test_absolute_targets_become_the_delta_toward_them():
    env = TeleopEnv("lift", controller="osc")
    env.reset(0)
    tcp = env.data.site_xpos[env.osc.site_id].copy()
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, env.data.site_xmat[env.osc.site_id])
    command = Command()
    command.target = np.concatenate((tcp + (0.02, -0.01, 0.0), quat))
    action = env.command_action(command, np.zeros(7))
    assert np.allclose(action[:3], (0.4, -0.2, 0.0)) and np.allclose(action[3:6], 0.0, atol=1e-9)
    command.target = np.concatenate((tcp + (0.5, 0.0, 0.0), quat))
    action = env.command_action(command, np.zeros(7))
    assert np.allclose(action[:3], (1.0, 0.0, 0.0))  # more than one step away: the largest step toward it


def test_gymnasium_env_takes_the_controller():
    import gymnasium

    import mjteleop.gym  # noqa: F401 - registers the envs

    env = gymnasium.make("mjteleop/Lift-v0", controller="osc")
    try:
        env.reset(seed=0)
        for _ in range(3):
            env.step(np.array([1.0, 0, 0, 0, 0, 0, -1.0]))
        assert env.unwrapped.teleop.controller_name == "osc" and env.unwrapped.teleop.osc is not None
    finally:
        env.close()


def test_osc_mode_gives_the_bundled_panda_robosuite_s_dynamics_and_keeps_them_in_the_model_file():
    from mjteleop.osc.dynamics import has_robosuite_dynamics, with_robosuite_dynamics
    from mjteleop.sim.scene import Scene

    osc, ik = TeleopEnv("lift", controller="osc"), TeleopEnv("lift")
    arm = osc.arm.dof_adr
    print("armature osc", osc.model.dof_armature[arm], "ik", ik.model.dof_armature[arm])
    assert np.allclose(osc.model.dof_armature[arm], [5.0 / (i + 1) for i in range(7)], rtol=1e-5)
    assert list(osc.model.actuator_ctrlrange[osc.arm.actuator_ids, 1]) == [80.0] * 5 + [12.0] * 2
    assert osc.model.opt.impratio == 20.0 and osc.model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert not has_robosuite_dynamics(ik.model) and np.allclose(ik.model.dof_armature[arm], 0.1)
    osc.reset(0)
    recorded = Scene.from_xml(osc.episode_xml())  # what replay compiles from the model_file
    assert has_robosuite_dynamics(recorded.model) and with_robosuite_dynamics(recorded) is recorded


def test_a_file_in_robosuite_s_layout_replays_its_actions_with_the_osc_controller(osc_files, tmp_path, capsys):
    """Our OSC file stripped to what robosuite's collector writes (no mjteleop settings, task_params or
    physics_state): --mode actions --controller osc starts from states[0] as robosuite's playback does
    and reproduces every state; without --controller the error says how."""
    foreign = tmp_path / "robosuite_layout.hdf5"
    foreign.write_bytes(osc_files["lift"].read_bytes())
    with h5py.File(foreign, "r+") as f:
        del f["data"].attrs["mjteleop"]
        for name in f["data"]:
            group = f["data"][name]
            for key in [k for k in group.attrs if k != "model_file" and k != "num_samples"]:
                del group.attrs[key]
            if "physics_state" in group:
                del group["physics_state"]
    assert main(["replay", str(foreign), "--mode", "actions", "--render", "none", "--controller", "osc"]) == 0
    out = capsys.readouterr().out
    print(out)
    assert float(out.rsplit("max state divergence: ", 1)[1]) == 0.0
    assert main(["replay", str(foreign), "--mode", "actions", "--render", "none"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--mode actions --controller osc" in err


def _robosuite_opspace(mass, jac):
    """robosuite 1.5.2's control_utils.opspace_matrices and nullspace_torques as it writes them (pinv each, N formed)."""
    mass_inv = np.linalg.inv(mass)
    lam = [np.linalg.pinv(j @ mass_inv @ j.T, rcond=1e-15) for j in (jac, jac[:3], jac[3:])]
    nullspace = np.eye(jac.shape[1]) - (mass_inv @ jac.T @ lam[0]) @ jac
    return lam, nullspace


def test_task_inertias_and_null_space_equal_robosuite_s_pinv_formulas_on_arm_states():
    """The batched inverse on the states of a scripted Lift episode, robosuite's pinv where the matrix is singular."""
    from mjteleop.osc.opspace import nullspace_torques, pinv, task_inertias

    env = TeleopEnv("lift", controller="osc")
    obs = env.reset(2)
    expert = ScriptedExpert("lift", seed=2)
    expert.reset()
    action, worst, worst_null = np.zeros(7), 0.0, 0.0
    rng = np.random.default_rng(0)
    for _ in range(60):
        env.command_action(expert.read(obs), action)
        obs = env.step(action)
        mass, jac = env.osc.mass.copy(), env.osc.jac_full.copy()
        ours = task_inertias(jac @ np.linalg.inv(mass), jac)
        theirs, nullspace = _robosuite_opspace(mass, jac)
        worst = max(worst, max(np.abs(a - b).max() / np.abs(b).max() for a, b in zip(ours, theirs)))
        q0, q, qd = rng.normal(size=7), rng.normal(size=7), rng.normal(size=7)
        null = nullspace_torques(mass, jac @ np.linalg.inv(mass), jac, ours[0], q0, q, qd, 10.0)
        expected = nullspace.T @ (mass @ (10.0 * (q0 - q) - 2 * np.sqrt(10.0) * qd))
        worst_null = max(worst_null, np.abs(null - expected).max() / np.abs(expected).max())
    print(f"60 Lift states: task inertias within {worst:.2g}, null-space torques within {worst_null:.2g} (relative)")
    assert worst < 1e-12 and worst_null < 1e-12
    singular = jac.copy()
    singular[5] = singular[4]  # two equal rows: J M^-1 J^T is singular, its rotation block too
    got = task_inertias(singular @ np.linalg.inv(mass), singular)
    task = singular @ np.linalg.inv(mass) @ singular.T
    for a, b in zip(got, (pinv(task), pinv(task[:3, :3]), pinv(task[3:, 3:]))):
        assert np.array_equal(a, b)  # robosuite's pinv, as it is
    assert np.isfinite(got[0]).all()
