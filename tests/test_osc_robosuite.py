"""mjteleop's OSC mode (``--controller osc``) against robosuite 1.5.2's own OSC_POSE, both directions.

robosuite runs unmodified in the ROBOSUITE side environment (mujoco 3.9.0) through tests/side_scripts/osc_*.py;
mjteleop runs here (mujoco 4.1). Files are recorded once per task through the CLI with the scripted expert:
- the same controller: our substep-0 arm torques equal robosuite's OperationalSpaceController output on robosuite's
  env set to the same recorded state and action (osc_torques.py), on at least 1,000 Lift and Stack pairs;
- robosuite's playback_demonstrations_from_hdf5.py --use-actions, run as it is under Xvfb (osc_playback.py), ends
  each demo where we recorded it ended, and robosuite's _check_success() holds there;
- the same motion per action: grip-site travel per step for held actions from the Lift home (osc_travel.py);
- reverse: Lift demos recorded by robosuite itself (DataCollectionWrapper + its gather-to-hdf5, osc_record.py)
  replay with ``mjteleop replay --mode actions --controller osc`` to robosuite's final grip site.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import h5py
import mujoco
import numpy as np
import pytest
from data_files import cli, record
from side_env import ROBOSUITE
from test_display_native import xserver  # noqa: F401  (the Xvfb fixture: robosuite's playback opens its viewer)

from mjteleop.data.layout import open_file, read_demo
from mjteleop.data.replay import Replayer
from mjteleop.env import TeleopEnv

SCRIPTS = Path(__file__).parent / "side_scripts"
SIDE_ENV = {"MUJOCO_GL": "egl", "PATH": "/usr/bin:/bin"}
EPISODES = {"lift": 7, "stack": 5}  # about 1,100 recorded (state, action) pairs in all
PAIRS = 1000
TORQUE_TOLERANCE = 1e-6  # N*m
GRIP_TOLERANCE_MM = 2.0
TRAVEL_TOLERANCE = 0.02  # relative, per step
ROBOSUITE_EPISODES = 3
GRIP_SITE = "gripper0_right_grip_site"


def _side(args: list[str], cwd: Path, env: dict[str, str] | None = None, timeout: float = 900) -> dict:
    """Run a side script in robosuite's environment; its last stdout line is a JSON report."""
    proc = ROBOSUITE.run([str(a) for a in args], cwd=cwd, env=env or SIDE_ENV, timeout=timeout)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stdout[-2000:] + proc.stderr[-4000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _grip(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """The grip site's position for ``qpos`` (mj_kinematics on a scratch MjData)."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    return data.site(GRIP_SITE).xpos.copy()


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> dict[str, Path]:
    """A folder per task holding demo.hdf5 (robosuite's playback wants that name): scripted expert, OSC mode."""
    folders = {}
    for task, episodes in EPISODES.items():
        folder = tmp_path_factory.mktemp(f"{task}_osc")
        assert record(folder / "demo.hdf5", "--controller", "osc", task=task, episodes=episodes) == 0
        folders[task] = folder
    return folders


# -- the same controller ------------------------------------------------------------------------------------------
def _our_torques(path: Path, task: str) -> dict[tuple[str, int], np.ndarray]:
    """Our substep-0 arm torques at every recorded (state, action), demo by demo in step order: unclipped, then
    clipped to the actuators' ctrl range (what is written to data.ctrl), 14 values."""
    out = {}
    with open_file(path) as f:
        for name in sorted(f["data"], key=lambda n: int(n.split("_")[-1])):
            demo = read_demo(f, name)
            env = TeleopEnv(task, scene=demo.scene, controller="osc")
            for step, (state, action) in enumerate(zip(demo.states, demo.actions)):
                env.set_robosuite_state(state, new_episode=step == 0)  # robosuite's start at step 0
                unclipped, clipped = env.osc.substep0_torques(env.data, action)
                out[(name, step)] = np.r_[unclipped, clipped].astype(float)
    return out


@pytest.fixture(scope="module")
def torques(recorded, tmp_path_factory) -> dict[str, list[tuple[str, int, np.ndarray, np.ndarray]]]:
    """Per task: (demo, step, ours, robosuite's) for every recorded pair, each [7 unclipped, 7 clipped] N*m."""
    compared = {}
    for task, folder in recorded.items():
        ours = _our_torques(folder / "demo.hdf5", task)
        pairs = folder / "pairs.json"
        pairs.write_text(json.dumps([[name, step] for name, step in ours]))
        theirs = _side([SCRIPTS / "osc_torques.py", folder / "demo.hdf5", pairs], folder)
        assert theirs["numba"], "robosuite's numba-compiled control_utils were off"
        compared[task] = [(p["demo"], p["step"], ours[(p["demo"], p["step"])], np.r_[p["torques"], p["ctrl"]])
                          for p in theirs["pairs"]]
        assert len(compared[task]) == len(ours)
    return compared


def test_our_osc_torques_equal_robosuites_on_1000_recorded_pairs(torques):
    total, worst = 0, 0.0
    for task, rows in torques.items():
        clipped = np.mean([np.any(theirs[:7] != theirs[7:]) for _, _, _, theirs in rows])
        print(f"{task}: robosuite clipped some joint's torque at {clipped:.0%} of the pairs")
        gaps = np.array([np.max(np.abs(ours - theirs)) for _, _, ours, theirs in rows])
        firsts = [gap for (_, step, _, _), gap in zip(rows, gaps) if step == 0]
        print(f"{task}: {len(rows)} pairs, max |our torque - robosuite's| (unclipped and clipped) {gaps.max():.3g} N*m "
              f"(at step 0 of each demo: {max(firsts):.3g}; later steps: {max(gaps[[r[1] > 0 for r in rows]]):.3g})")
        total += len(rows)
        worst = max(worst, float(gaps.max()))
    print(f"all: {total} pairs, max {worst:.3g} N*m")
    assert total >= PAIRS
    assert worst <= TORQUE_TOLERANCE


# -- robosuite's action playback reproduces ours -----------------------------------------------------------------
@pytest.fixture(scope="module")
def playback(recorded, xserver) -> dict[str, dict]:  # noqa: F811
    """robosuite's playback script, unmodified, with --use-actions on each task's file: where each demo ended."""
    env = {**xserver, "PATH": "/usr/bin:/bin"}
    reports = {}
    for task, folder in recorded.items():
        proc = ROBOSUITE.run([str(SCRIPTS / "osc_playback.py"), str(folder), "--use-actions"], cwd=folder, env=env,
                             timeout=900)
        assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stdout[-2000:] + proc.stderr[-4000:]
        report = json.loads(proc.stdout.strip().splitlines()[-1])
        report["divergence"] = [float(x) for x in re.findall(r"playback diverged by ([0-9.eE+-]+|nan|inf)", proc.stdout)]
        reports[task] = report
    return reports


@pytest.mark.parametrize("task", EPISODES)
def test_robosuite_playback_of_our_osc_actions_ends_where_we_ended(recorded, playback, task):
    report = playback[task]
    with h5py.File(recorded[task] / "demo.hdf5") as f:
        names = sorted(f["data"], key=lambda n: int(n.split("_")[-1]))
        assert sorted(report["demos"]) == sorted(names)
        for name in names:
            group = f[f"data/{name}"]
            ours = group["next_obs/robot0_eef_pos"][-1]
            theirs = report["demos"][name]
            gap = 1000.0 * float(np.linalg.norm(np.asarray(theirs["final_grip"]) - ours))
            successful = bool(group.attrs["success"])
            print(f"{task} {name}: {theirs['steps']} actions, robosuite's final grip site {gap:.4f} mm from ours, "
                  f"recorded success {successful}, robosuite's _check_success() {theirs['success']}")
            assert theirs["steps"] == group["actions"].shape[0]
            assert gap <= GRIP_TOLERANCE_MM
            assert theirs["success"] or not successful
    divergence = report["divergence"]
    print(f"{task}: robosuite's 'playback diverged by' warnings {len(divergence)}, max {max(divergence, default=0.0):.2f} "
          "(the script prints two decimals and warns on any inexact bit)")
    assert all(np.isfinite(divergence))


# -- the same motion per action ------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def travel(recorded) -> dict:
    """robosuite's travel table on its own Lift and on our Lift file's model_file, and ours from the same start."""
    folder = recorded["lift"]
    theirs = _side([SCRIPTS / "osc_travel.py", folder / "demo.hdf5"], folder)
    ours = {}
    for source, table in theirs.items():
        ours[source] = {}
        for name, row in table["actions"].items():
            env = TeleopEnv("lift", controller="osc")
            env.reset(0)
            env.set_robosuite_state(np.asarray(table["start_state"]))
            points = [_grip(env.model, env.data.qpos)]
            for _ in range(len(row["mm"])):
                env.step(np.asarray(row["action"]))
                points.append(_grip(env.model, env.data.qpos))
            ours[source][name] = np.linalg.norm(np.diff(np.asarray(points), axis=0), axis=1) * 1000.0
    return {"robosuite": theirs, "ours": ours}


def _travel_gaps(travel: dict, source: str) -> float:
    worst = 0.0
    for name, row in travel["robosuite"][source]["actions"].items():
        theirs, ours = np.asarray(row["mm"]), travel["ours"][source][name]
        relative = np.abs(ours - theirs) / theirs
        print(f"{name:6s} robosuite {' '.join(f'{x:5.2f}' for x in theirs)}  ({theirs.sum():.1f} mm)")
        print(f"{'':6s} ours      {' '.join(f'{x:5.2f}' for x in ours)}  ({ours.sum():.1f} mm), worst step {relative.max():.2%}")
        worst = max(worst, float(relative.max()))
    return worst


def test_travel_per_step_equals_robosuite_on_our_model_file(travel):
    print("grip-site mm per step, held action from the Lift home; robosuite on our file's model_file:")
    worst = _travel_gaps(travel, "model_file")
    assert worst <= TRAVEL_TOLERANCE


def test_travel_per_step_equals_robosuites_own_lift(travel):
    print("grip-site mm per step, held action from the Lift home; robosuite on robosuite.make('Lift', robots='Panda'):")
    worst = _travel_gaps(travel, "own")
    assert worst <= TRAVEL_TOLERANCE


# -- reverse: robosuite's own recordings replayed here -----------------------------------------------------------------
@pytest.fixture(scope="module")
def robosuite_recorded(tmp_path_factory) -> tuple[Path, dict]:
    """Lift demos recorded by robosuite itself (OSC_POSE actions) and its report of where each ended."""
    folder = tmp_path_factory.mktemp("robosuite_osc")
    report = _side([SCRIPTS / "osc_record.py", folder, ROBOSUITE_EPISODES, 0], folder)
    return folder / "demo.hdf5", report


def test_robosuite_recorded_osc_actions_replay_here_to_robosuites_end(robosuite_recorded):
    path, report = robosuite_recorded
    assert len(report["demos"]) == ROBOSUITE_EPISODES  # every episode succeeded, so gather kept it
    proc = cli("replay", str(path), "--mode", "actions", "--controller", "osc", "--render", "none", timeout=600)
    assert proc.returncode == 0, proc.stderr
    print(proc.stdout.strip())
    replayer = Replayer(path, mode="actions", controller="osc")
    try:
        for name, theirs in report["demos"].items():
            trajectory = replayer.trajectory(name)
            data = mujoco.MjData(trajectory.model)
            mujoco.mj_setState(trajectory.model, data, trajectory.states[-1], trajectory.flags)
            gap = 1000.0 * float(np.linalg.norm(_grip(trajectory.model, data.qpos) - np.asarray(theirs["final_grip"])))
            print(f"{name}: {theirs['steps']} robosuite actions replayed here, final grip site {gap:.3f} mm from "
                  f"robosuite's (state divergence over the recorded states {trajectory.result.divergence:.3g})")
            assert trajectory.result.steps == theirs["steps"]
            assert gap <= GRIP_TOLERANCE_MM
    finally:
        replayer.close()
