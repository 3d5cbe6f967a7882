"""A stored model_file from elsewhere compiles in a bounded child: hostile ones end in one line naming the demo and the bound.

Three few-hundred-byte model_files that MuJoCo expands without end (nested <replicate>, 100x100x100
replicates, a 12000 x 12000 height field) in demo_1 of a real recording, through real `mjteleop`
processes: info --check, replay, merge and append all end with one line (each of them hung or took
gigabytes before). Files mjteleop wrote itself, stamped, skip the child; a copy needs one child for all its demos.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import h5py
import pytest

from data_files import cli, fingerprint, record
from mjteleop.data import bounded_compile
from mjteleop.data.check import check_file, is_checked

BOUNDS = {"MJTELEOP_COMPILE_TIMEOUT": "5", "MJTELEOP_COMPILE_MEMORY_MB": "512"}


def nested(levels: int, count: int) -> str:
    inner = '<geom size=".01"/>'
    for _ in range(levels):
        inner = f'<replicate count="{count}" offset="0 0 .01">{inner}</replicate>'
    return f"<mujoco><worldbody>{inner}</worldbody></mujoco>"


HOSTILE = {
    "nested replicate": nested(6, 40),
    "100x100x100 replicates": nested(3, 100),
    "12000x12000 hfield": '<mujoco><asset><hfield name="h" nrow="12000" ncol="12000" size="1 1 1 1"/></asset>'
                          '<worldbody><geom type="hfield" hfield="h"/></worldbody></mujoco>',
}


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("bounded") / "lift.hdf5"
    assert record(path, episodes=2) == 0
    return path


def hostile_copy(recording: Path, folder: Path, xml: str) -> Path:
    path = folder / "received.hdf5"
    shutil.copyfile(recording, path)  # a copy: no writer stamp
    with h5py.File(path, "r+") as f:
        attrs = f["data/demo_1"].attrs
        attrs["model_file"] = xml
        del attrs["model_sha256"]  # whoever made it wrote no checksum
    return path


COMMANDS = {
    "info --check": lambda p, out: ["info", "--check", str(p)],
    "replay": lambda p, out: ["replay", str(p), "--render", "none"],
    "merge": lambda p, out: ["merge", str(p), "--out", str(out)],
    "append": lambda p, out: ["lift", "--device", "scripted", "--render", "none", "--max-fr", "0", "--episodes", "1",
                              "--out", str(p)],
}


@pytest.mark.parametrize("command", list(COMMANDS))
@pytest.mark.parametrize("kind", list(HOSTILE))
def test_a_hostile_model_file_ends_in_one_line_naming_the_demo_and_the_bound(kind, command, recording, tmp_path,
                                                                            monkeypatch):
    path = hostile_copy(recording, tmp_path, HOSTILE[kind])
    before = fingerprint(path)
    for variable, value in BOUNDS.items():
        monkeypatch.setenv(variable, value)
    proc = cli(*COMMANDS[command](path, tmp_path / "merged.hdf5"), timeout=180)
    lines = proc.stderr.strip().splitlines()
    print(f"{kind}, {command}: {lines}")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(lines) == 1 and f"{path}: data/demo_1 model_file" in lines[0]
    assert ("MJTELEOP_COMPILE_TIMEOUT" in lines[0] and "more than 5 s" in lines[0]) or \
           ("MJTELEOP_COMPILE_MEMORY_MB" in lines[0] and "more than 512 MB" in lines[0])
    assert fingerprint(path) == before and not (tmp_path / "merged.hdf5").exists()
    assert sorted(os.listdir(tmp_path)) == ["received.hdf5"]  # no lock or scratch copy left behind


def test_own_files_skip_the_child_and_a_copy_takes_one_child_for_all_demos(recording, tmp_path, monkeypatch):
    children = []
    real = bounded_compile._compile_in_child

    def counting(xmls, bounds):
        children.append(len(xmls))
        return real(xmls, bounds)

    monkeypatch.setattr(bounded_compile, "_compile_in_child", counting)
    monkeypatch.setattr(bounded_compile, "_compiled", set())
    monkeypatch.setattr(bounded_compile, "_outcomes", {})
    assert is_checked(recording) and check_file(recording) == []
    assert children == []
    copy = tmp_path / "copy.hdf5"
    shutil.copyfile(recording, copy)
    assert not is_checked(copy) and check_file(copy) == []
    print(f"children forked for a 2-demo copy: {len(children)} (model_files tried in them: {children})")
    assert children == [2]


def test_the_bounds_are_settable_and_checked(recording, tmp_path, monkeypatch):
    path = hostile_copy(recording, tmp_path, HOSTILE["12000x12000 hfield"])
    monkeypatch.setenv("MJTELEOP_COMPILE_MEMORY_MB", "lots")
    proc = cli("info", "--check", str(path))
    print(proc.stderr)
    assert proc.returncode == 2 and "MJTELEOP_COMPILE_MEMORY_MB='lots': expected a number of at least 0" in proc.stderr
