"""Robot flags and files under bad input, through real `mjteleop` processes: one line on stderr, exit code 2.

The automatic home's IK failing (mink's QP infeasible), non-finite or absurd placement, home and
offset numbers, a mapping file with an integer Python refuses to read, and a robot with two
possible gripper actuators (with the flag that names one).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from data_files import cli

MODELS = Path(__file__).parent / "models"
RUN = ("--device", "scripted", "--render", "none", "--episodes", "1", "--max-fr", "0")


def one_line(proc) -> str:
    print(proc.stderr)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    return proc.stderr


def torque_arm(tmp_path: Path, name: str, *, degrees: bool = False, extra_actuator: str = "") -> str:
    """tests/models/torque_arm.xml without its home keyframe (and with its ranges read as degrees, or one more actuator)."""
    text = re.sub(r"<keyframe>.*?</keyframe>", "", (MODELS / "torque_arm.xml").read_text(), flags=re.S)
    if degrees:
        text = text.replace('angle="radian"', 'angle="degree"')
    text = text.replace("<actuator>", f"<actuator>{extra_actuator}")
    path = tmp_path / name
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("degrees", [False, True], ids=["6-joint arm", "ranges in degrees"])
def test_no_home_found_is_one_line(tmp_path, degrees):
    arm = torque_arm(tmp_path, "arm.xml", degrees=degrees)
    err = one_line(cli("lift", "--robot-xml", arm, "--ee-site", "tcp", *RUN))
    assert "no home found: use --home-qpos" in err


@pytest.mark.parametrize("args, message", [
    (["--robot-yaw", "inf"], "--robot-yaw inf: every value must be a finite number"),
    (["--robot-yaw", "nan"], "--robot-yaw nan: every value must be a finite number"),
    (["--robot-pos", "inf,0,0"], "--robot-pos inf,0,0: every value must be a finite number"),
    (["--robot-pos", "nan,0,0"], "--robot-pos nan,0,0: every value must be a finite number"),
    (["--robot-pos", "1e300,0,0"], "--robot-pos 1e+300,0,0: each value must be within +-10 m"),
    (["--home-qpos", "nan,0,0,-2.4,0,2.7,0.8"], "--home-qpos nan,0,0,-2.4,0,2.7,0.8: every value must be a finite number"),
    (["--robot-xml", str(MODELS / "torque_arm.xml"), "--ee-body", "hand", "--ee-offset", "nan,0,0"],
     "--ee-offset nan,0,0: every value must be a finite number"),
    (["--robot-xml", str(MODELS / "torque_arm.xml"), "--ee-body", "hand", "--ee-offset", "0,0,1e9"],
     "--ee-offset 0,0,1e+09: each value must be within +-1 m"),
], ids=lambda v: " ".join(v) if isinstance(v, list) else None)
def test_non_finite_or_absurd_numbers_are_refused(args, message):
    assert message in one_line(cli("lift", *args, *RUN))


@pytest.mark.parametrize("suffix, text", [
    (".json", '{"buttons": {"gripper": ' + "9" * 5000 + "}}"),
    (".toml", "[buttons]\ngripper = " + "9" * 5000 + "\n"),
])
def test_a_mapping_with_a_5000_digit_integer_is_one_line(tmp_path, suffix, text):
    mapping = tmp_path / f"pad{suffix}"
    mapping.write_text(text)
    err = one_line(cli("lift", "--device", "keyboard", "--render", "none", "--mapping", str(mapping)))
    assert f"pad{suffix}: not valid {suffix[1:].upper()}: Exceeds the limit (4300 digits)" in err
    assert "set_int_max_str_digits" not in err


def test_several_gripper_candidates_name_the_flag_and_the_flag_picks_one(tmp_path):
    arm = torque_arm(tmp_path, "two.xml", extra_actuator='<motor name="left_only" joint="left_finger_joint" class="finger"/>')
    with_home = ["--home-qpos", "0,0.6,1.6,0,0.94,0"]
    err = one_line(cli("lift", "--robot-xml", arm, "--ee-site", "tcp", *with_home, *RUN))
    assert "several actuators could be the gripper (robot0_left_only, robot0_gripper_motor): name one with --gripper-actuator NAME" in err
    proc = cli("lift", "--robot-xml", arm, "--ee-site", "tcp", *with_home, "--gripper-actuator", "gripper_motor", *RUN)
    print(proc.stdout[-300:])
    assert proc.returncode == 0, proc.stderr
    assert "1 episodes, success rate" in proc.stdout
    err = one_line(cli("lift", "--robot-xml", arm, "--ee-site", "tcp", *with_home, "--gripper-actuator", "thumb", *RUN))
    assert "--gripper-actuator 'thumb': the robot has no actuator of that name; its actuators: robot0_left_only" in err
