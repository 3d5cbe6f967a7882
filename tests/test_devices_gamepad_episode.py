"""A virtual Xbox controller, through the real SDL stack, drives whole Lift episodes."""

import numpy as np

from mjteleop.env import TeleopEnv
from mjteleop.session import LoopStatus, Session

from virtual_gamepad import VirtualGamepad


def _stick(fraction: float) -> int:
    return round(float(np.clip(fraction, -1.0, 1.0)) * 32767)


def _push(error: float) -> float:
    """How far a person deflects a stick for a remaining error (m): just past the deadzone when close.

    (A firmer minimum, 0.25, overshoots the 6 mm grasp tolerance back and forth on the torque-driven
    arm: the person never settles.)"""
    if abs(error) < 0.002:
        return 0.0
    return float(np.sign(error) * np.clip(abs(error) * 8, 0.2, 1.0))


class VirtualPerson:
    """Watches the scene like an operator and moves the virtual pad's sticks and buttons.

    It plugs into the session as its display, so it acts once per control step between the
    session's reads of the real device.
    """

    def __init__(self, env: TeleopEnv, pad: VirtualGamepad) -> None:
        self.env, self.pad = env, pad
        self.phase, self.wait = "approach", 0
        self.log: list[str] = []

    def render(self, status: LoopStatus) -> bool:
        obs, pad = self.env.obs, self.pad
        error = obs["cube_pos"] - obs["robot0_eef_pos"]
        if self.phase == "approach":
            error[2] += 0.06
        if self.phase in ("approach", "descend"):
            pad.set_axis("lefty", _stick(-_push(error[0])))  # stick up (negative) = +x
            pad.set_axis("leftx", _stick(-_push(error[1])))  # stick left (negative) = +y
            pad.set_trigger("righttrigger", max(_push(error[2]), 0.0))
            pad.set_trigger("lefttrigger", max(-_push(error[2]), 0.0))
            if np.linalg.norm(error) < (0.01 if self.phase == "approach" else 0.006):
                self.phase = "descend" if self.phase == "approach" else "grip"
                pad.set_axis("lefty", 0), pad.set_axis("leftx", 0)
                pad.set_trigger("righttrigger", 0), pad.set_trigger("lefttrigger", 0)
        elif self.phase == "grip":
            pad.tap("x")  # toggle the gripper closed
            self.phase, self.wait = "hold", 8
        elif self.phase == "hold":
            self.wait -= 1
            if self.wait == 0:
                self.phase = "lift"
                pad.set_trigger("righttrigger", 0.6)
        elif self.phase == "lift" and status.success:
            pad.set_trigger("righttrigger", 0)
            pad.tap("y")  # done: end the episode
            self.phase = "done"
        self.log.append(self.phase)
        return True


def test_virtual_controller_drives_a_lift_episode_ending_with_y(xbox):
    pad, device = xbox
    env = TeleopEnv("lift")
    person = VirtualPerson(env, pad)
    session = Session(env, device, max_fr=0, display=person)
    result = session.run_episode(0, seed=4)
    lifted = env.obs["cube_pos"][2] - 0.8
    print(f"virtual pad episode: {result.steps} steps, cube {lifted * 100:.1f} cm above the table, ended by {result.ended_by}")
    assert result.success and result.ended_by == "reset"
    assert person.phase == "done" and lifted > 0.04
    assert result.steps < 300


def test_axis_change_reaches_the_joint_targets_in_the_next_control_step(xbox):
    """Latency: an SDL axis change shows in the ctrl written during the very next control step."""
    pad, device = xbox
    env = TeleopEnv("lift")
    obs = env.reset(0)
    device.reset()
    arm = env.arm.actuator_ids
    for _ in range(3):
        command = device.read(obs)
        obs = env.step(np.r_[command.twist, command.gripper])
    held = env.data.ctrl[arm].copy()
    pad.set_axis("lefty", _stick(-1.0))
    latency = None
    for k in range(1, 6):
        command = device.read(obs)
        obs = env.step(np.r_[command.twist, command.gripper])
        if latency is None and np.abs(env.data.ctrl[arm] - held).max() > 1e-6:
            latency = k
    print(f"axis change -> new joint targets: {latency} control step(s)")
    assert latency == 1


def test_unplugging_mid_episode_holds_the_arm_and_replugging_resumes(xbox):
    pad, device = xbox
    env = TeleopEnv("lift")
    obs = env.reset(0)
    device.reset()
    pad.set_axis("lefty", _stick(-0.8))
    for _ in range(5):
        command = device.read(obs)
        obs = env.step(np.r_[command.twist, command.gripper])
    pad.detach()
    command = device.read(obs)
    assert not device.connected and np.all(command.twist == 0)
    for _ in range(10):  # let the arm settle on the last target
        obs = env.step(np.r_[device.read(obs).twist, -1.0])
    held = obs["robot0_eef_pos"].copy()
    for _ in range(20):
        command = device.read(obs)
        obs = env.step(np.r_[command.twist, command.gripper])
    assert np.linalg.norm(obs["robot0_eef_pos"] - held) < 1e-3  # still, while waiting
    assert "waiting" in device.status
    pad.attach()
    pad.set_axis("lefty", _stick(-0.8))
    for _ in range(5):
        command = device.read(obs)
        obs = env.step(np.r_[command.twist, command.gripper])
    assert device.connected and obs["robot0_eef_pos"][0] > held[0] + 0.02  # same episode goes on
    assert env.steps == 40
