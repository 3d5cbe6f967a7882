"""Mouse-drag target, headless: marker poses go in through the viewer's own path (the mocap pose the
perturbation writes into the viewer's copy of the data, then DragTarget.feed), the arm follows in
absolute mode, and what is recorded is the clipped delta the IK target moved, which replays the
run bit for bit (the simulation's own mocap never moves)."""

from __future__ import annotations

import io

import mujoco
import numpy as np
import pytest

from mjteleop.devices import make_device
from mjteleop.devices.mouse import MouseTarget
from mjteleop.display.drag_target import BODY, DragTarget, drag_target_scene
from mjteleop.env import TeleopEnv
from mjteleop.command import MAX_STEP_ROTATION, MAX_STEP_TRANSLATION
from mjteleop.session import LoopStatus, Session
from mjteleop.sim.scene import Scene

STATE = mujoco.mjtState.mjSTATE_INTEGRATION


def state(env: TeleopEnv) -> np.ndarray:
    out = np.zeros(mujoco.mj_stateSize(env.model, STATE))
    mujoco.mj_getState(env.model, env.data, out, STATE)
    return out


def yaw_quat(quat: np.ndarray, angle: float) -> np.ndarray:
    """``quat`` (wxyz) turned by ``angle`` about world z."""
    turn = np.array([np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)])
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, turn, quat)
    return out


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    return 2.0 * np.arccos(min(1.0, abs(float(a @ b))))


class DraggingHand:
    """Stands in for the person at the viewer: after each frame it moves the marker like the
    viewer's perturbation does (writing the mocap pose of the viewer's data), then hands it on."""

    def __init__(self, env: TeleopEnv, device: MouseTarget, path: list[tuple[np.ndarray, np.ndarray]],
                 keys: dict[int, str] | None = None) -> None:
        self.env, self.device, self.path, self.keys = env, device, path, keys or {}
        self.drag = DragTarget(env.model, device)
        self.view = mujoco.MjData(env.model)
        self.targets: list[tuple[np.ndarray, np.ndarray]] = []  # IK target after each step

    def render(self, status: LoopStatus) -> bool:
        target = self.env.ik.target
        self.targets.append((target.position.copy(), target.quat.copy()))
        position, quat = self.path[min(status.step, len(self.path) - 1)]
        self.view.mocap_pos[self.drag.mocap_id] = position
        self.view.mocap_quat[self.drag.mocap_id] = quat
        self.drag.feed(self.view)
        if status.step in self.keys:
            self.device.key_pressed(self.keys[status.step])
        return True


class Tape:
    """A recorder that keeps each action, and the state before it, as the HDF5 recorder does."""

    def __init__(self) -> None:
        self.actions: list[np.ndarray] = []
        self.states: list[np.ndarray] = []
        self.env: TeleopEnv | None = None

    def begin(self, env: TeleopEnv, seed: int | None) -> None:
        self.env = env

    def record(self, action: np.ndarray) -> None:
        self.states.append(state(self.env))
        self.actions.append(action.copy())

    def observe(self) -> None:
        pass

    def end(self, result) -> bool:
        return True


@pytest.fixture(scope="module")
def scene_xml() -> str:
    return drag_target_scene("lift").to_xml()


def run(scene_xml: str, path, steps: int, keys=None):
    env = TeleopEnv("lift", scene=Scene.from_xml(scene_xml))
    env.task.horizon = steps
    device = make_device("mouse")
    hand, tape = DraggingHand(env, device, path, keys), Tape()
    result = Session(env, device, max_fr=0, recorder=tape, display=hand, log=io.StringIO()).run_episode(0, seed=4)
    return env, hand, tape, result


def test_the_marker_starts_every_episode_on_the_home_target_and_does_not_collide(scene_xml):
    env = TeleopEnv("lift", scene=Scene.from_xml(scene_xml))
    body = env.model.body(BODY)
    assert body.mocapid[0] >= 0
    geoms = [g for g in range(env.model.ngeom) if env.model.geom_bodyid[g] == body.id]
    assert geoms and all(env.model.geom_contype[g] == 0 and env.model.geom_conaffinity[g] == 0 for g in geoms)
    for seed in (0, 1):
        env.reset(seed)
        env.data.mocap_pos[body.mocapid[0]] += 0.3  # dragged away in the last episode
        env.reset(seed + 1)
        mocap = body.mocapid[0]
        # within the 6 significant digits the scene's XML keeps of the body's pose (1.01104 m of 1.0110446)
        assert np.linalg.norm(env.data.mocap_pos[mocap] - env.ik.target.position) < 1e-5
        assert angle_between(env.data.mocap_quat[mocap], env.ik.target.quat) < 1e-6


def test_the_arm_follows_the_dragged_marker_in_absolute_mode(scene_xml):
    env = TeleopEnv("lift", scene=Scene.from_xml(scene_xml))
    home = env.reset(4)["robot0_eef_pos"].copy()
    home_quat = env.ik.target.quat.copy()
    goal = home + np.array([0.10, -0.08, -0.06])
    goal_quat = yaw_quat(home_quat, np.radians(30))
    # the person drags over 2 s (40 steps), turning as they go, then lets go
    path = [(home + (goal - home) * min(1.0, k / 40), yaw_quat(home_quat, np.radians(30) * min(1.0, k / 40)))
            for k in range(100)]
    env, hand, tape, result = run(scene_xml, path, 100)

    tcp = env.obs["robot0_eef_pos"]
    tcp_quat = np.zeros(4)  # the end-effector site's frame (robot0_eef_quat is the flange body's, as in robosuite)
    mujoco.mju_mat2Quat(tcp_quat, env.data.site_xmat[env.arm.tcp_site_id])
    error_mm = np.linalg.norm(tcp - goal) * 1e3
    error_deg = np.degrees(angle_between(tcp_quat, goal_quat))
    print(f"\nmouse target: TCP {error_mm:.2f} mm and {error_deg:.2f} deg from the released marker")
    assert result.ended_by == "horizon" and result.steps == 100
    assert error_mm < 2.0 and error_deg < 1.0
    actions = np.array(tape.actions)
    assert np.abs(actions).max() <= 1.0
    assert np.abs(actions[-10:, :6]).max() < 0.01  # at rest on the marker: no motion recorded


def test_recorded_action_is_the_delta_the_ik_target_moved(scene_xml):
    env = TeleopEnv("lift", scene=Scene.from_xml(scene_xml))
    home = env.reset(4)["robot0_eef_pos"].copy()
    home_quat = env.ik.target.quat.copy()
    base = env.data.xmat[env.arm.base_body_id].reshape(3, 3)
    # slow enough (5 mm and 1 degree per step) that the leash never pulls the target back
    path = [(home + np.array([0.005, 0.002, -0.003]) * k, yaw_quat(home_quat, np.radians(k))) for k in range(30)]
    env, hand, tape, _ = run(scene_xml, path, 30)

    actions = np.array(tape.actions)
    targets = hand.targets  # targets[k] is where step k + 1 left the IK target
    for k in range(1, len(targets)):
        (p0, q0), (p1, q1) = targets[k - 1], targets[k]
        moved = base.T @ (p1 - p0) / MAX_STEP_TRANSLATION
        turn = np.zeros(4)
        mujoco.mju_mulQuat(turn, q1, np.r_[q0[0], -q0[1:]])
        rotvec = np.zeros(3)
        mujoco.mju_quat2Vel(rotvec, turn, 1.0)
        np.testing.assert_allclose(actions[k, :3], moved, atol=1e-9)
        np.testing.assert_allclose(actions[k, 3:6], base.T @ rotvec / MAX_STEP_ROTATION, atol=1e-9)
    assert np.abs(actions[2:, 0]).min() == pytest.approx(0.1)  # 5 mm of 50 mm per step
    assert np.abs(actions[2:, 5]).min() == pytest.approx(np.radians(1) / MAX_STEP_ROTATION)


def test_a_far_marker_gives_the_largest_step_toward_it_and_the_recording_replays_exactly(scene_xml):
    env = TeleopEnv("lift", scene=Scene.from_xml(scene_xml))
    home = env.reset(4)["robot0_eef_pos"].copy()
    home_quat = env.ik.target.quat.copy()
    jump = np.array([0.3, 0.2, -0.1])  # one drag much longer than a step
    path = [(home + jump, home_quat)] * 60
    env, hand, tape, _ = run(scene_xml, path, 60, keys={30: "enter"})

    actions = np.array(tape.actions)
    first = actions[1]  # step 0 has no marker yet: the device holds still
    assert not actions[0, :6].any()
    assert np.abs(first[:3]).max() == pytest.approx(1.0)
    direction = first[:3] / np.linalg.norm(first[:3])
    base = env.data.xmat[env.arm.base_body_id].reshape(3, 3)
    expected = base.T @ jump / np.linalg.norm(jump)
    np.testing.assert_allclose(direction, expected, atol=1e-9)  # clipped, not bent
    assert np.all(actions[:30, 6] == -1.0) and np.all(actions[30:, 6] == 1.0)  # Enter after step 30 closed it

    replay = TeleopEnv("lift", scene=Scene.from_xml(env.episode_xml()))
    replay.reset_to(env.params)
    for recorded, action in zip(tape.states, actions):
        assert np.array_equal(state(replay), recorded)
        replay.step(action)
    assert np.array_equal(state(replay), state(env))


def test_viewer_keys_reset_pause_and_quit(scene_xml):
    env = TeleopEnv("lift", scene=Scene.from_xml(scene_xml))
    env.reset(4)
    still = [(env.ik.target.position.copy(), env.ik.target.quat.copy())]
    _, _, _, result = run(scene_xml, still, 50, keys={5: "9"})
    assert result.ended_by == "reset" and result.steps == 5
    _, _, _, result = run(scene_xml, still, 50, keys={5: "f12"})
    assert result.ended_by == "quit" and result.steps == 5
    device = MouseTarget()
    for key in ("8", "enter", "a", "f9", "space"):
        device.key_pressed(key)
    command = device.read({})
    assert command.events.name == "PAUSE" and command.gripper == 1.0 and command.target is None
