"""A policy drives and a virtual SDL game controller takes over; policy evaluation from the command line."""

from __future__ import annotations

import h5py
import imageio.v3 as iio
import numpy as np
import pytest
from data_files import fingerprint, record
from policies import DriftingExpert
from virtual_gamepad import VirtualGamepad

from mjteleop.cli import main
from mjteleop.data.recorder import HDF5Recorder
from mjteleop.devices.gamepad import Gamepad
from mjteleop.devices.policy import PolicyDevice
from mjteleop.devices.takeover import GRACE_STEPS, Takeover
from mjteleop.display.overlay import status_columns
from mjteleop.env import TeleopEnv
from mjteleop.session import LoopStatus, Session

TAKE_OVER_AT, HUMAN_STEPS = 20, 40


def _stick(fraction: float) -> int:
    return round(float(np.clip(fraction, -1.0, 1.0)) * 32767)


class RescuingPerson:
    """Watches the policy drift; from step 20 holds the left stick toward the cube for 40 steps, then lets go.

    It is the session's display, so it acts between the session's reads of the real pad: the stick
    it sets after step s is read for action s.
    """

    def __init__(self, env: TeleopEnv, pad: VirtualGamepad, device: Takeover) -> None:
        self.env, self.pad, self.device = env, pad, device
        self.pushed: list[int] = []  # action indices the stick was deflected for
        self.statuses: dict[int, str] = {}
        self.farthest = 0.0

    def render(self, status: LoopStatus) -> bool:
        obs = self.env.obs
        error = obs["cube_pos"][:2] - obs["robot0_eef_pos"][:2]
        self.farthest = max(self.farthest, float(np.linalg.norm(error)))
        labels, values = status_columns(status, self.device, "Lift", 1000)  # the viewer's overlay text
        self.statuses[status.step] = dict(zip(labels.splitlines(), values.splitlines()))["device"]
        if TAKE_OVER_AT <= status.step < TAKE_OVER_AT + HUMAN_STEPS:
            push = error / max(np.linalg.norm(error), 1e-9) * float(np.clip(np.linalg.norm(error) * 8, 0.4, 1.0))
            self.pad.set_axis("lefty", _stick(-push[0]))  # stick up (negative) = +x
            self.pad.set_axis("leftx", _stick(-push[1]))  # stick left (negative) = +y
            self.pushed.append(status.step)
        else:
            self.pad.set_axis("lefty", 0)
            self.pad.set_axis("leftx", 0)
        return True


@pytest.fixture
def pad():
    pad = VirtualGamepad(name="Xbox 360 Controller").attach()
    yield pad
    pad.detach()


def test_a_virtual_pad_takes_over_a_drifting_policy_for_40_steps_and_the_episode_succeeds(pad, tmp_path):
    env = TeleopEnv("lift")
    policy = DriftingExpert(seed=0)
    device = Takeover(PolicyDevice(policy, "policies:drifting"), Gamepad())
    person = RescuingPerson(env, pad, device)
    recorder = HDF5Recorder(tmp_path / "takeover.hdf5", env, device="xbox", policy="policies:drifting", takeover=device)
    try:
        results = Session(env, device, max_fr=0, recorder=recorder, display=person).run(1, seed=0)
    finally:
        recorder.close()
        device.close()
    (result,) = results
    with h5py.File(tmp_path / "takeover.hdf5") as f:
        demo = f["data/demo_1"]
        interventions = demo["interventions"][()]
        assert demo.attrs["policy"] == "policies:drifting" and demo.attrs["device"] == "xbox"
        assert interventions.dtype == bool and interventions.shape == (demo.attrs["num_samples"],)
        assert sorted(f["data/demo_1"].keys()) == ["actions", "dones", "interventions", "next_obs", "obs", "physics_state", "rewards", "states"]
    human = np.flatnonzero(interventions).tolist()
    print(f"takeover: drifted {person.farthest * 100:.1f} cm from the cube, person drove steps {human[0]}..{human[-1]}, "
          f"episode {result.steps} steps, {result.ended_by}")
    assert person.pushed == list(range(TAKE_OVER_AT, TAKE_OVER_AT + HUMAN_STEPS))
    assert human == list(range(TAKE_OVER_AT, TAKE_OVER_AT + HUMAN_STEPS + GRACE_STEPS))  # the 40 steps and the grace period
    assert person.farthest > 0.15  # the policy really drifted away (it went 1 cm a step to the left)
    assert result.success and result.ended_by == "success"
    assert policy.expert_steps > 0  # the policy finished the task after the person brought the gripper back
    assert person.statuses[5] == "policy policies:drifting drives (xbox: Xbox 360 Controller standing by) (connected)"
    assert person.statuses[30] == "xbox: Xbox 360 Controller drives (took over from policies:drifting) (connected)"
    last_human = TAKE_OVER_AT + HUMAN_STEPS + GRACE_STEPS - 1  # the overlay after step s shows who drove action s - 1
    assert person.statuses[last_human + 1].startswith("xbox: Xbox 360 Controller drives")
    assert person.statuses[last_human + 2].startswith("policy policies:drifting drives")


def test_a_held_takeover_button_is_the_only_way_to_take_over_when_the_mapping_binds_one(pad, tmp_path):
    mapping = tmp_path / "m.toml"
    mapping.write_text('[buttons]\ntakeover = "leftshoulder"\n[axes]\nroll = { source = "rightshoulder" }\n')
    human = Gamepad(mapping_file=mapping)
    device = Takeover(PolicyDevice(lambda obs: np.r_[0.0, 0.2, 0, 0, 0, 0, -1], "drift"), human, grace_steps=2,
                      button=human.has_takeover_button)
    env = TeleopEnv("lift")
    obs = env.reset(0)
    device.reset()
    drivers = []
    try:
        for step in range(12):
            pad.set_axis("lefty", _stick(-1.0) if step < 6 else 0)  # stick held throughout the first 6 steps
            (pad.press if 3 <= step < 6 else pad.release)("leftshoulder")  # button held on steps 3-5 only
            command = device.read(obs)
            drivers.append("human" if device.intervening else "policy")
            if step == 4:
                assert command.twist[0] > 0.5 and command.twist[1] == 0.0
            obs = env.step(np.r_[command.twist, command.gripper])
    finally:
        device.close()
    assert drivers == ["policy"] * 3 + ["human"] * 3 + ["human"] * 2 + ["policy"] * 4


def test_policy_evaluation_prints_success_rate_and_mean_length_and_writes_a_video(tmp_path, capsys):
    video = tmp_path / "eval.mp4"
    assert main(["lift", "--device", "none", "--policy", "policies:expert", "--episodes", "1", "--video", str(video)]) == 0
    out = capsys.readouterr().out
    lengths = [int(line.split(" in ")[1].split()[0]) for line in out.splitlines() if line.startswith("episode ")]
    assert len(lengths) == 1
    assert out.strip().splitlines()[-1] == f"1 episodes, success rate 100%, mean length {lengths[0]:.1f} steps"
    frames = iio.imread(video)
    assert len(frames) == sum(lengths) and frames.std() > 10


def test_a_policy_run_records_its_name_and_no_interventions(tmp_path, capsys):
    path = tmp_path / "eval.hdf5"
    assert main(["lift", "--device", "none", "--policy", "scripted", "--episodes", "2", "--out", str(path)]) == 0
    with h5py.File(path) as f:
        for name in ("demo_1", "demo_2"):
            demo = f["data"][name]
            assert demo.attrs["policy"] == "scripted"
            assert demo["interventions"].shape == (demo.attrs["num_samples"],) and not demo["interventions"][()].any()
    assert main(["replay", str(path), "--render", "none"]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == "max state divergence: 0"


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--device", "none"], "--device none runs a policy on its own"),
        (["--device", "none", "--policy", "nosuchmodule:act"], "no module named 'nosuchmodule'"),
        (["--device", "none", "--policy", "policies:nothing"], "policies has no attribute 'nothing'"),
        (["--device", "none", "--policy", "policies"], "expected MODULE:CALLABLE"),
        (["--device", "none", "--policy", "policies:COMFORT_XY"], "COMFORT_XY is not callable"),
        (["--device", "mouse", "--policy", "scripted"], "not mouse"),
        (["--device", "scripted", "--policy", "scripted"], "--device none runs the policy alone"),
        (["--device", "none", "--policy", "scripted", "--takeover-grace", "-1"], "--takeover-grace must be 0 or more"),
    ],
)
def test_bad_policy_arguments_are_one_line_exit_2(argv, message, capsys):
    assert main(["lift", "--render", "none", "--episodes", "1", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err


def test_a_policy_returning_six_values_stops_with_one_line_and_keeps_the_recorded_file(tmp_path, capsys):
    path = tmp_path / "kept.hdf5"
    assert record(path, episodes=1) == 0
    before = fingerprint(path)
    capsys.readouterr()
    assert main(["lift", "--device", "none", "--policy", "policies:six_values", "--episodes", "1", "--out", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "returned 6 values" in err and "expected 7 finite numbers" in err
    assert fingerprint(path) == before


def test_a_gripper_toggle_alone_takes_over_and_flips_what_the_policy_had_the_gripper_do(pad):
    closing = PolicyDevice(lambda obs: np.r_[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], "closer")  # holds the gripper closed
    device = Takeover(closing, Gamepad(), grace_steps=3)
    env = TeleopEnv("lift")
    obs = env.reset(0)
    device.reset()
    grippers, drivers, stamped = [], [], []
    try:
        for step in range(10):
            if step == 4:
                pad.tap("x")  # toggle: the person opens the gripper the policy keeps closed
            command = device.read(obs)
            grippers.append(command.gripper)
            drivers.append(device.intervening)
            stamped.append(command.stamp > 0.0)
            obs = env.step(np.r_[command.twist, command.gripper])
    finally:
        device.close()
    assert drivers == [False] * 4 + [True] * 4 + [False] * 2  # the toggle step, then 3 quiet grace steps
    assert grippers == [1.0] * 4 + [-1.0] * 4 + [1.0] * 2
    assert stamped == [False] * 4 + [True] + [False] * 5  # the person's input carries its time (the latency's start)
