"""Rewind and retake: episodes rewound at random moments replay bit-exactly from their actions, the
rewound steps are not in the file, and rewinding past the start stops at step 0."""

from __future__ import annotations

import io
import re
from pathlib import Path

import h5py
import imageio.v3 as iio
import numpy as np
import pytest

from mjteleop.cli import main
from mjteleop.command import Command, Event
from mjteleop.data.recorder import HDF5Recorder
from mjteleop.devices.device import Device, Observation
from mjteleop.devices.scripted import ScriptedExpert
from mjteleop.env import TeleopEnv
from mjteleop.session import Session
from mjteleop.sim.assets import model_path
from mjteleop.sim.compose import compose, load_robot_spec
from mjteleop.sim.robot import Robot

TORQUE_ARM = Path(__file__).parent / "models" / "torque_arm.xml"
MISTAKE = 0.9  # the y twist of a slip: no retaken step ever sends it
MISTAKE_STEPS = 12


class ClumsyOperator(Device):
    """The scripted expert, except that at chosen steps it slips sideways for a while and then
    presses rewind; after a rewind it carries on as the expert would have."""

    name = "clumsy"

    def __init__(self, expert: ScriptedExpert, slips: list[int], rewind_at: list[int] | None = None) -> None:
        super().__init__()
        self.expert = expert
        self.slips = list(slips)  # read counts at which a slip starts
        self.rewind_at = set(rewind_at or [])  # extra read counts that press rewind
        self.reads = 0
        self.slipping = 0
        self.rewinds = 0
        self.mistaken: list[np.ndarray] = []  # the actions of the steps that were rewound

    def read(self, observation: Observation) -> Command:
        self.reads += 1
        command = self.expert.read(observation)
        self.command.twist[:] = command.twist
        self.command.gripper = command.gripper
        self.command.events = Event.NONE
        if self.slips and self.reads == self.slips[0]:
            self.slips.pop(0)
            self.slipping = MISTAKE_STEPS
        if self.slipping:
            self.slipping -= 1
            self.command.twist[1] = MISTAKE
            if self.slipping == 0:
                self.command.events = Event.REWIND
        if self.reads in self.rewind_at:
            self.command.events = Event.REWIND
        if self.command.events & Event.REWIND:
            self.rewinds += 1
        return self.command

    def reset(self) -> None:
        super().reset()
        self.expert.reset()

    def snapshot(self) -> object:
        return self.expert.snapshot()

    def restore(self, state: object) -> None:
        self.expert.restore(state)


def _torque_env(task: str) -> TeleopEnv:
    scene, _ = compose(model_path(task), load_robot_spec(TORQUE_ARM), "tcp")
    return TeleopEnv(task, robot=Robot("torque_arm", "robot0_tcp"), scene=scene)


def _record(env: TeleopEnv, device: Device, path: Path, seed: int) -> tuple[Session, list]:
    recorder = HDF5Recorder(path, env, device="scripted", keep_failed=True)
    try:
        session = Session(env, device, max_fr=0, recorder=recorder, log=io.StringIO())
        results = session.run(1, seed=seed)
    finally:
        recorder.close()
    return session, results


@pytest.mark.parametrize("task,robot", [("lift", "panda"), ("stack", "panda"), ("lift", "torque_arm"), ("stack", "torque_arm")])
def test_three_rewinds_at_random_moments_replay_with_divergence_zero(task, robot, tmp_path, capsys):
    seed = {"lift": 5, "stack": 2}[task]
    env = TeleopEnv(task) if robot == "panda" else _torque_env(task)
    rng = np.random.default_rng([len(task), len(robot)])
    # three slips at random moments, each starting 3..15 reads after the last one was rewound
    slips = np.cumsum(rng.integers(3, 16, size=3) + [0, MISTAKE_STEPS + 1, MISTAKE_STEPS + 1])
    operator = ClumsyOperator(ScriptedExpert(task, seed=seed), [int(s) for s in slips])
    env.task.horizon = 400
    path = tmp_path / "rewound.hdf5"
    _, results = _record(env, operator, path, seed)
    assert operator.rewinds == 3 and operator.slips == []
    with h5py.File(path, "r") as f:
        demo = f["data/demo_1"]
        actions = demo["actions"][()]
        assert demo.attrs["rewinds"] == 3
        assert demo.attrs["num_samples"] == len(actions) == results[0].steps
        # every slip step went back out: no kept action carries the slip's sideways twist
        assert not np.any(actions[:, 1] == MISTAKE)
        # the file's physics states are one continuous timeline: strictly increasing time, 0.05 s apart
        times = demo["states"][:, 0]
        assert np.allclose(np.diff(times), env.control_dt, atol=1e-9) and times[0] == 0.0
    capsys.readouterr()
    assert main(["replay", str(path), "--mode", "actions", "--render", "none"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^max state divergence: 0$", out, re.MULTILINE), out
    if robot == "panda":
        assert results[0].success  # the expert, restored with the scene, still finishes the task


def test_rewinding_past_the_start_stops_at_step_zero(tmp_path, capsys):
    env = TeleopEnv("lift")
    # presses rewind at reads 6, 7 and 8 (only 5 steps done): each lands on step 0
    operator = ClumsyOperator(ScriptedExpert("lift", seed=1), [], rewind_at=[6, 7, 8])
    path = tmp_path / "start.hdf5"
    session, results = _record(env, operator, path, seed=1)
    assert session.status.note == "rewound to 0.0 s"
    reference = TeleopEnv("lift")
    reference.reset(1)
    with h5py.File(path, "r") as f:
        demo = f["data/demo_1"]
        assert demo.attrs["rewinds"] == 3
        assert np.array_equal(demo["states"][0, 1:], np.r_[reference.data.qpos, reference.data.qvel])
        assert demo["states"][0, 0] == 0.0 and results[0].success
    capsys.readouterr()
    assert main(["replay", str(path), "--render", "none"]) == 0
    assert capsys.readouterr().out.strip().endswith("max state divergence: 0")


def test_rewind_restores_the_ik_target_driver_gripper_and_success_counter():
    env = TeleopEnv("lift")
    expert = ScriptedExpert("lift", seed=0)
    session = Session(env, expert, max_fr=0, log=io.StringIO())
    rewinder = session.rewinder
    obs = env.reset(0)
    expert.reset()
    rewinder.begin()
    saved = {}
    for step in range(60):
        rewinder.capture(held=step)
        if step == 15:
            saved = {"target": env.ik.target.snapshot(), "q": env.ik.solver.configuration.q.copy(),
                     "ctrl": env.data.ctrl.copy(), "gripper": expert.command.gripper, "phase": expert.phase}
        command = expert.read(obs)
        obs = env.step(np.r_[command.twist, command.gripper])
    assert (expert.phase, expert.command.gripper) != (saved["phase"], saved["gripper"])
    rewinder.capture(held=60)  # as the session does before each read
    moment = rewinder.rewind(presses=2)
    assert env.steps == 20 and moment.held == 20 and len(rewinder.moments) == 21
    assert rewinder.rewind().held == 0 and env.steps == 0
    for step in range(15):
        rewinder.capture(held=step)
        command = expert.read(env.obs)
        env.step(np.r_[command.twist, command.gripper])
    assert np.array_equal(env.ik.target.snapshot(), saved["target"])
    assert np.array_equal(env.ik.solver.configuration.q, saved["q"])
    assert np.array_equal(env.data.ctrl, saved["ctrl"])
    assert (expert.command.gripper, expert.phase) == (saved["gripper"], saved["phase"])


def test_the_video_shows_the_kept_timeline_only(tmp_path):
    from mjteleop.display.offscreen import OffscreenVideo

    videos = []
    for slips in ([], [4, 18]):
        env = TeleopEnv("lift")
        env.task.horizon = 25  # short: the software renderer takes ~0.2 s a frame
        operator = ClumsyOperator(ScriptedExpert("lift", seed=6), slips)
        path = tmp_path / f"slips{len(slips)}.mp4"
        display = OffscreenVideo(env, path, width=320, height=240)
        try:
            result = Session(env, operator, max_fr=0, display=display, log=io.StringIO()).run_episode(0, seed=6)
        finally:
            display.close()
        assert operator.rewinds == len(slips) and operator.reads >= result.steps + len(slips) * MISTAKE_STEPS
        videos.append((result.steps, iio.imread(path)))
    (steps, clean), (rewound_steps, rewound) = videos
    assert steps == rewound_steps == len(clean) == len(rewound)
    # the operator who slipped twice and rewound made the very video of the one who never slipped
    assert np.array_equal(clean, rewound)


def test_the_xbox_rewind_button_fires_on_press_and_repeats_while_held():
    import time

    from virtual_gamepad import VirtualGamepad

    from mjteleop.devices.device import REPEAT_DELAY, REPEAT_PERIOD
    from mjteleop.devices.gamepad import Gamepad

    with VirtualGamepad() as pad:
        device = Gamepad()
        try:
            assert ("D-pad left", "rewind 1 s (hold: keep rewinding)") in device.bindings()
            pad.press("dpleft")
            start = time.monotonic()
            fired = []
            while time.monotonic() - start < REPEAT_DELAY + 3.5 * REPEAT_PERIOD:
                if device.read({}).events & Event.REWIND:
                    fired.append(time.monotonic() - start)
                time.sleep(0.01)
            pad.release("dpleft")
            after = [device.read({}).events for _ in range(3)]
            time.sleep(REPEAT_DELAY)
            after += [device.read({}).events]
        finally:
            device.close()
    # the press itself, then one repeat per period after the delay: 1 + 4 in this window (a loaded
    # machine may read late and miss the last one, never fire early)
    assert fired[0] < 0.1 and len(fired) in (4, 5), fired
    assert REPEAT_DELAY - 0.03 <= fired[1] < REPEAT_DELAY + 0.15, fired  # the press may land just before start
    assert all(b - a >= REPEAT_PERIOD - 0.01 for a, b in zip(fired[1:], fired[2:])), fired
    assert after == [Event.NONE] * 4  # released: no more


def test_the_marker_device_restarts_its_filters_on_rewind_so_the_arm_does_not_jump():
    from marker_scene import HELD, Camera, render, tool

    from mjteleop.command import MAX_STEP_TRANSLATION
    from mjteleop.devices.marker.device import MarkerDevice
    from mjteleop.devices.marker.source import SequenceSource

    camera = Camera()
    start = np.array([0.0, 0.02, 0.45])
    out = start + [0.0, 0.0, -0.05]  # 5 cm toward the camera: forward
    path = [start] * 5 + [start + (out - start) * i / 10 for i in range(11)] + [out] * 16
    images = [render(camera, tool(p, HELD, 0.09), noise=2.0, seed=i, supersample=2) for i, p in enumerate(path)]
    marker = MarkerDevice(SequenceSource(images), camera.calibration())
    for _ in range(5):
        marker.read({})
    saved = marker.snapshot()
    assert marker.key_pressed("enter")  # the gripper closes after the snapshot
    moved = sum(marker.read({}).twist[0] for _ in range(19)) * MAX_STEP_TRANSLATION  # the move, and the filter settling
    assert marker.command.gripper == 1.0 and moved == pytest.approx(0.05, abs=0.002)
    marker.restore(saved)  # back to before the move; the hand stays 5 cm out
    after = [marker.read({}).twist.copy() for _ in range(8)]
    assert marker.command.gripper == -1.0
    # filters put back at the old pose would now send the 5 cm the hand is away; restarted, nothing moves
    assert np.abs(np.sum(after, axis=0)[:3]).max() * MAX_STEP_TRANSLATION < 0.0005


def test_a_virtual_xbox_pad_rewinds_with_d_pad_left_and_the_episode_replays_exactly(tmp_path, capsys):
    from virtual_gamepad import VirtualGamepad

    from mjteleop.devices.gamepad import Gamepad
    from mjteleop.session import LoopStatus

    class Person:
        """Plays the pad from the session's display slot: pushes forward, closes the gripper at
        frame 10, slips left, and rewinds with D-pad left at frames 25 and 45; ends with Y."""

        def __init__(self, pad: VirtualGamepad, device: Gamepad) -> None:
            self.pad, self.device, self.frames = pad, device, 0
            self.before: list[float] = []  # the gripper command when D-pad left was tapped
            self.after_rewind: list[tuple[int, float]] = []  # (step, gripper) right after each rewind

        def render(self, status: LoopStatus) -> bool:
            self.frames += 1
            pad, frame = self.pad, self.frames
            if status.note and len(self.after_rewind) < 2 and frame in (26, 46):
                self.after_rewind.append((status.step, self.device.command.gripper))
            pad.set_axis("lefty", -20000 if frame < 20 else 0)  # forward
            pad.set_axis("leftx", -26000 if 15 <= frame < 25 or 38 <= frame < 45 else 0)  # the slips, left
            if frame == 10:
                pad.tap("x")  # close the gripper
            if frame in (25, 45):
                self.before.append(self.device.command.gripper)
                pad.tap("dpleft")
            if frame == 70:
                pad.tap("y")
            return True

    with VirtualGamepad(name="Xbox 360 Controller") as pad:
        device = Gamepad()
        try:
            env = TeleopEnv("lift")
            person = Person(pad, device)
            path = tmp_path / "pad.hdf5"
            recorder = HDF5Recorder(path, env, device="xbox", keep_failed=True)
            try:
                session = Session(env, device, max_fr=0, recorder=recorder, display=person, log=io.StringIO())
                results = session.run(1, seed=2)
            finally:
                recorder.close()
        finally:
            device.close()
    # the tap after step 25 takes it back to step 5, before the gripper closed: open again; the
    # one after step 24 (of the retake) to step 4
    assert person.after_rewind == [(5, -1.0), (4, -1.0)] and person.before == [1.0, -1.0]
    assert results[0].ended_by == "reset" and results[0].steps == 70 - 2 - 20 - 20
    with h5py.File(path, "r") as f:
        demo = f["data/demo_1"]
        assert demo.attrs["rewinds"] == 2 and demo.attrs["num_samples"] == results[0].steps
    capsys.readouterr()
    assert main(["replay", str(path), "--render", "none"]) == 0
    assert capsys.readouterr().out.strip().endswith("max state divergence: 0")


def test_rewinding_from_the_review_takes_the_episode_up_again(tmp_path, capsys):
    class Desk:
        """A display that takes decisions: the first review is answered with the device's rewind
        button, the second with Enter (keep)."""

        def __init__(self, operator: ClumsyOperator) -> None:
            self.operator, self.reviews, self.reviewing = operator, 0, False

        def render(self, status) -> bool:
            if status.reviewing and not self.reviewing:
                self.reviews += 1
                if self.reviews == 1:
                    self.operator.rewind_at.add(self.operator.reads + 1)
            self.reviewing = status.reviewing
            return True

        def decision(self) -> bool | None:
            return True if self.reviews == 2 else None

    plain = TeleopEnv("lift")
    plain_steps = Session(plain, ScriptedExpert("lift", seed=3), max_fr=0, log=io.StringIO()).run_episode(0, seed=3).steps
    env = TeleopEnv("lift")
    operator = ClumsyOperator(ScriptedExpert("lift", seed=3), [])
    desk = Desk(operator)
    path = tmp_path / "review.hdf5"
    recorder = HDF5Recorder(path, env, device="scripted")
    log = io.StringIO()
    try:
        results = Session(env, operator, max_fr=0, recorder=recorder, display=desk, log=log, review=True).run(1, seed=3)
    finally:
        recorder.close()
    assert desk.reviews == 2 and operator.rewinds == 1
    assert results[0].review == "kept" and results[0].steps == plain_steps  # the retake ends where the take did
    assert "(success, kept in review)" in log.getvalue()
    with h5py.File(path, "r") as f:
        assert f["data/demo_1"].attrs["num_samples"] == plain_steps and f["data/demo_1"].attrs["rewinds"] == 1
    capsys.readouterr()
    assert main(["replay", str(path), "--render", "none"]) == 0
    assert capsys.readouterr().out.strip().endswith("max state divergence: 0")


def test_restore_continues_bit_exactly_even_with_rk4_whose_driver_reads_last_steps_forces():
    import mujoco

    scene, _ = compose(model_path("lift"), load_robot_spec(TORQUE_ARM), "tcp")
    scene.model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4  # the torque PD reads qfrc_bias left by the last step
    env = TeleopEnv("lift", robot=Robot("torque_arm", "robot0_tcp"), scene=scene)
    env.reset(1)
    actions = np.random.default_rng(0).uniform(-0.5, 0.5, (60, 7))
    snapshots, states = [], []
    for action in actions:
        snapshots.append(env.snapshot())
        env.step(action)
        states.append(env.snapshot().physics)
    env.restore(snapshots[25])
    for i in range(25, 60):
        env.step(actions[i])
        assert np.array_equal(env.snapshot().physics, states[i]), i
