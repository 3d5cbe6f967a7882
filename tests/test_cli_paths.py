"""Every path argument, through real `mjteleop` processes: a FIFO, a device or an include of one never blocks or
grows memory, "no such file" is said only when nothing is there, and MuJoCo's own WARNING lines are folded into ours.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from data_files import cli

MODELS = Path(__file__).parent / "models"
RUN = ("--episodes", "1", "--max-fr", "0", "--render", "none")
SCRIPTED = ("--device", "scripted", *RUN)


@pytest.fixture
def fifo(tmp_path) -> Path:
    path = tmp_path / "named.pipe"
    os.mkfifo(path)
    return path


def one_line(proc) -> str:
    print(proc.stderr)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    return proc.stderr


# (command line with {path} for the path under test, what the message calls it)
PATH_ARGUMENTS = {
    "--mapping": (["lift", "--device", "keyboard", "--mapping", "{path}", *RUN], "mapping file {path}"),
    "--marker-calibration": (["lift", "--device", "marker", "--marker-calibration", "{path}", *RUN], "calibration file {path}"),
    "--marker-video": (["lift", "--device", "marker", "--marker-video", "{path}", "--marker-calibration", "{calibration}", *RUN],
                       "marker video {path}"),
    "--policy robomimic:": (["lift", "--device", "none", "--policy", "robomimic:{path}", *RUN], "--policy robomimic:{path}"),
    "--robot-xml": (["lift", "--robot-xml", "{path}", "--ee-site", "tcp", *SCRIPTED], "{path}"),
    "--gripper-xml": (["lift", "--robot-xml", str(MODELS / "torque_arm.xml"), "--gripper-xml", "{path}", "--ee-site", "tcp",
                       *SCRIPTED], "{path}"),
    "info": (["info", "{path}"], "{path}"),
    "info --check": (["info", "--check", "{path}"], "{path}"),
    "replay": (["replay", "{path}", "--render", "none"], "{path}"),
    "merge": (["merge", "{path}", "--out", "{out}"], "{path}"),
    "export-images": (["export-images", "{path}", "--cameras", "agentview"], "{path}"),
    "--out": (["lift", *SCRIPTED, "--out", "{path}"], "{path}"),
    "--out --overwrite": (["lift", *SCRIPTED, "--out", "{path}", "--overwrite"], "{path}"),
    "--video": (["lift", "--device", "scripted", "--episodes", "1", "--max-fr", "0", "--video", "{path}"], "{path}"),
}
# /dev/zero only where the path is read: an --out --overwrite or --video of it on a build without the check would replace it
READ_ONLY = [name for name in PATH_ARGUMENTS if not name.startswith(("--out", "--video"))]


def run_with(name: str, path: Path, tmp_path: Path):
    argv, label = PATH_ARGUMENTS[name]
    out, calibration = tmp_path / "merged.hdf5", tmp_path / "defaults.toml"
    calibration.write_text("")  # every key has a default
    args = [a.replace("{path}", str(path)).replace("{out}", str(out)).replace("{calibration}", str(calibration)) for a in argv]
    return cli(*args, timeout=120), label.replace("{path}", str(path))


@pytest.mark.parametrize("name", list(PATH_ARGUMENTS))
def test_a_fifo_is_refused_without_blocking(name, fifo, tmp_path):
    proc, label = run_with(name, fifo, tmp_path)
    assert f"{label}: not a regular file (a FIFO)" in one_line(proc)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)  # still the FIFO: nothing replaced it


@pytest.mark.parametrize("name", READ_ONLY)
def test_dev_zero_is_refused_without_reading_it(name, tmp_path):
    proc, label = run_with(name, Path("/dev/zero"), tmp_path)
    assert f"{label}: not a regular file (a character device)" in one_line(proc)


@pytest.mark.parametrize("name", ["--mapping", "--marker-calibration", "--robot-xml", "info"])
def test_no_such_file_only_when_nothing_is_there(name, tmp_path):
    proc, label = run_with(name, tmp_path / "missing.toml", tmp_path)
    err = one_line(proc)
    assert "no such file" in err.lower() or "not found" in err
    assert "not a regular file" not in err


def test_robot_xml_not_mjcf_folds_mujocos_warning_into_our_line():
    proc = cli("lift", "--robot-xml", "/etc/passwd", "--ee-site", "tcp", *SCRIPTED)
    err = one_line(proc)
    assert proc.stdout == "" and "WARNING" not in err
    assert "/etc/passwd: could not find decoder" in err and "(MuJoCo: Must provide extension" in err


def test_a_nan_in_the_robot_file_is_refused_in_one_line(tmp_path):
    arm = tmp_path / "nan_arm.xml"
    arm.write_text((MODELS / "torque_arm.xml").read_text().replace('<body name="link2" pos="0 0 0.2">',
                                                                    '<body name="link2" pos="nan 0 0.2">'))
    proc = cli("lift", "--robot-xml", str(arm), "--ee-site", "tcp", *SCRIPTED)
    err = one_line(proc)
    assert proc.stdout == "" and f"{arm}: XML contains a 'NaN'" in err and "episode" not in proc.stdout


@pytest.mark.parametrize("include", ["/dev/stdin", "/dev/zero", "{fifo}"])
def test_an_include_of_a_device_or_fifo_is_refused_before_mujoco_reads_it(include, fifo, tmp_path):
    include = include.replace("{fifo}", str(fifo))
    arm = tmp_path / "includer.xml"
    arm.write_text(f'<mujoco>\n  <include file="{include}"/>\n</mujoco>\n')
    proc = cli("lift", "--robot-xml", str(arm), "--ee-site", "tcp", *SCRIPTED)
    err = one_line(proc)
    assert f"{arm}: <include> {include}: not a regular file" in err and "WARNING" not in err
