"""Rumble: a virtual SDL game controller with rumble motors feels the grasp when the scripted expert
takes the cube, and nothing while the gripper closes on air."""

from __future__ import annotations

import io
import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import numpy as np
import pytest
from virtual_gamepad import VirtualGamepad

from mjteleop.command import Command, Feedback
from mjteleop.devices.device import Device, Observation
from mjteleop.devices.gamepad import PULSES, Gamepad
from mjteleop.devices.scripted import ScriptedExpert
from mjteleop.env import TeleopEnv
from mjteleop.session import Session

FULL = 0xFFFF
GRASP = tuple(round(v * FULL) for v in dict(PULSES)["grasp"][:2])


class Motors:
    """What SDL tells the pad's rumble motors, with the control step it happened in."""

    def __init__(self) -> None:
        self.calls: list[tuple[int, int, int]] = []
        self.step = 0

    def __call__(self, low: int, high: int) -> None:
        self.calls.append((self.step, low, high))

    def pulses(self) -> list[tuple[int, int, int]]:
        return [c for c in self.calls if c[1] or c[2]]


class HandOnPad(Device):
    """The commands come from ``source`` (the scripted expert, or a hand that only works the
    gripper); the pad in the other hand only feels."""

    name = "hand on pad"

    def __init__(self, source: Device, pad: Gamepad, motors: Motors) -> None:
        super().__init__()
        self.source, self.pad, self.motors = source, pad, motors

    def read(self, observation: Observation) -> Command:
        self.pad.read(observation)  # SDL's update: ends pulses whose time is up
        self.motors.step += 1
        return self.source.read(observation)

    def reset(self) -> None:
        self.source.reset()

    def feedback(self, feedback: Feedback) -> None:
        self.pad.feedback(feedback)


class AirGrip(Device):
    """Holds the arm still and closes and opens the gripper on nothing, every 15 steps."""

    name = "air grip"

    def __init__(self) -> None:
        super().__init__()
        self.reads = 0
        self.narrowest = np.inf  # the smallest finger opening seen, m

    def read(self, observation: Observation) -> Command:
        self.reads += 1
        self.narrowest = min(self.narrowest, float(observation["robot0_gripper_qpos"][0]))
        self.command.gripper = 1.0 if (self.reads // 15) % 2 else -1.0
        return self.command


@pytest.fixture
def rumble_pad():
    motors = Motors()
    pad = VirtualGamepad(rumble=motors).attach()
    device = Gamepad()
    yield device, motors
    device.close()
    pad.detach()


def _session(env: TeleopEnv, device: Device, horizon: int) -> Session:
    env.task.horizon = horizon
    return Session(env, device, max_fr=0, log=io.StringIO())


def test_a_pulse_when_the_expert_grasps_the_cube(rumble_pad):
    gamepad, motors = rumble_pad
    env = TeleopEnv("lift")
    grasp_steps: list[int] = []

    class Watch(HandOnPad):  # where robosuite's grasp test first holds, to compare with the pulse
        def read(self, observation):
            if env.task.gripper.grasping(env.data, env.task.cube.geom_id):
                grasp_steps.append(env.steps)
            return super().read(observation)

    result = _session(env, Watch(ScriptedExpert("lift", seed=3), gamepad, motors), 300).run_episode(0, seed=3)
    assert result.success
    pulses = motors.pulses()
    grasps = [p for p in pulses if (p[1], p[2]) == GRASP]
    assert len(grasps) == 1, pulses
    # the pulse went out right after the step on which both pads first touched the cube
    assert grasps[0][0] == grasp_steps[0]
    assert gamepad.pulses == len(pulses)
    assert any(p[1] == p[2] == FULL for p in pulses)  # and the success pulse, full on both motors


def test_no_pulse_while_the_gripper_closes_on_air(rumble_pad):
    gamepad, motors = rumble_pad
    env = TeleopEnv("lift")
    hand = AirGrip()
    result = _session(env, HandOnPad(hand, gamepad, motors), 90).run_episode(0, seed=3)
    assert result.steps == 90 and hand.narrowest < 0.002  # the fingers closed (fully) three times
    assert motors.pulses() == []


def test_rumble_strength_from_the_mapping_file_and_no_rumble(tmp_path, rumble_pad):
    _, motors = rumble_pad
    mapping = tmp_path / "m.toml"
    mapping.write_text("rumble = 0.5\n")
    soft = Gamepad(mapping_file=mapping)
    try:
        soft.feedback(Feedback(grasp=True))
        low, high = motors.pulses()[-1][1:]
        assert high == 0 and abs(low - 0.5 * GRASP[0]) <= 1
        env = TeleopEnv("lift")
        assert Session(env, soft).sensor is not None
        assert Session(env, soft, rumble=False).sensor is None  # --no-rumble
        assert Session(env, ScriptedExpert("lift")).sensor is None  # no haptics, no events computed
    finally:
        soft.close()


def test_a_pad_without_rumble_motors_feels_nothing_and_says_nothing(capsys):
    pad = VirtualGamepad().attach()
    try:
        device = Gamepad()
        device.feedback(Feedback(grasp=True, success=True))
        device.read({})
        device.close()
    finally:
        pad.detach()
    assert capsys.readouterr() == ("", "")


def _pulses(action: list[float], steps: int = 80) -> tuple[dict[str, list[int]], int | None]:
    """Steps at which each feedback event fired while ``action`` is held, and the first step a joint
    came within the margin of its limit."""
    from mjteleop.feedback import JOINT_MARGIN, FeedbackSensor

    env = TeleopEnv("lift")
    env.reset(0)
    sensor = FeedbackSensor(env)
    sensor.begin()
    events: dict[str, list[int]] = {"grasp": [], "leash": [], "joint_limit": [], "success": []}
    low, high = env.arm.joint_range.T
    first_near = None
    for step in range(steps):
        env.step(np.array(action, dtype=float))
        feedback = sensor.sense(False)
        for name in events:
            if getattr(feedback, name):
                events[name].append(step)
        q = env.obs["robot0_joint_pos"]
        if first_near is None and np.min(np.minimum(q - low, high - q)) < JOINT_MARGIN:
            first_near = step
    return events, first_near


def test_joint_limit_fires_once_when_the_wrist_turns_into_its_stops():
    events, first_near = _pulses([0, 0, 0, 0, 0, 1.0, -1])  # yaw at full rate: joints run into their limits and stay
    assert first_near is not None and events["joint_limit"] == [first_near]  # once, when a joint came within 0.05 rad
    assert events["grasp"] == events["success"] == []


def test_leash_end_fires_once_when_the_target_runs_past_the_arms_reach():
    events, _ = _pulses([1.0, 0, 0, 0, 0, 0, -1])  # forward at full rate: the box lets the target go beyond reach
    assert len(events["leash"]) == 1  # the target ran ahead of an arm that could not follow: one pulse
    assert events["grasp"] == events["success"] == []
