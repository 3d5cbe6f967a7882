"""Bad demonstration files: one line on stderr naming the file and the problem, exit code 2, no
traceback, and the file never changes (content hash and modification time)."""

from __future__ import annotations

import shutil

import h5py
import pytest
from data_files import cli, fingerprint, record

from mjteleop.cli import main


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    path = tmp_path_factory.mktemp("good") / "good.hdf5"
    assert record(path, episodes=2) == 0
    return path


def _not_hdf5(path, good):
    path.write_text("time,x,y\n0,1,2\n")


def _empty(path, good):
    path.write_bytes(b"")


def _truncated(path, good):
    path.write_bytes(good.read_bytes()[: good.stat().st_size // 2])


def _no_data_group(path, good):
    with h5py.File(path, "w") as f:
        f.create_dataset("images", data=[1, 2, 3])


def _no_states(path, good):
    shutil.copy(good, path)
    with h5py.File(path, "a") as f:
        del f["data/demo_2/states"]


def _stray_group(path, good):
    shutil.copy(good, path)
    with h5py.File(path, "a") as f:
        f["data"].create_group("episode_a")


def _short_actions(path, good):
    shutil.copy(good, path)
    with h5py.File(path, "a") as f:
        actions = f["data/demo_1/actions"][()]
        del f["data/demo_1/actions"]
        f["data/demo_1"].create_dataset("actions", data=actions[:-3])


def _wrong_state_width(path, good):
    shutil.copy(good, path)
    with h5py.File(path, "a") as f:
        states = f["data/demo_1/states"][()]
        del f["data/demo_1/states"]
        f["data/demo_1"].create_dataset("states", data=states[:, :-2])


def _model_does_not_compile(path, good):
    shutil.copy(good, path)
    with h5py.File(path, "a") as f:
        xml = f["data/demo_1"].attrs["model_file"]
        f["data/demo_1"].attrs["model_file"] = xml.replace("<worldbody>", "<worldbody><geom type='box' size='oops'/>", 1)


# (damage, expected words, commands that must notice it)
CASES = [
    (_not_hdf5, "not an HDF5 file", ("info", "replay", "export", "lerobot", "append")),
    (_empty, "not an HDF5 file", ("info", "replay", "export", "lerobot", "append")),
    (_truncated, "truncated HDF5 file", ("info", "replay", "export", "lerobot", "append")),
    (_no_data_group, "no 'data' group", ("info", "replay", "export", "lerobot", "append")),
    (_no_states, "data/demo_2 has no 'states' dataset", ("info", "replay", "export", "lerobot", "append")),
    (_stray_group, "unexpected entry 'data/episode_a'", ("info", "replay", "export", "lerobot", "append")),
    (_short_actions, "data/demo_1/actions has shape (", ("info", "replay", "export", "lerobot", "append")),
    (_wrong_state_width, "states has width 30 but its model_file needs 1+nq+nv = 32", ("replay", "export", "lerobot")),
    (_model_does_not_compile, "data/demo_1 model_file does not compile", ("replay", "export", "lerobot")),
]

COMMANDS = {
    "info": lambda path: ["info", str(path)],
    "replay": lambda path: ["replay", str(path), "--render", "none"],
    "export": lambda path: ["export-images", str(path), "--cameras", "agentview"],
    "lerobot": lambda path: ["export-lerobot", str(path), str(path.parent / "lerobot"), "--cameras", "agentview"],
    "append": lambda path: ["lift", "--device", "scripted", "--render", "none", "--episodes", "1", "--max-fr", "0",
                            "--out", str(path)],
}


@pytest.mark.parametrize(("damage", "needle", "commands"), CASES, ids=[c[0].__name__.strip("_") for c in CASES])
def test_bad_file_gives_one_line_and_exit_2_and_stays_untouched(tmp_path, good, capsys, damage, needle, commands):
    path = tmp_path / "bad.hdf5"
    damage(path, good)
    before = fingerprint(path)
    for command in commands:
        capsys.readouterr()
        assert main(COMMANDS[command](path)) == 2, command
        captured = capsys.readouterr()
        assert captured.err.count("\n") == 1, (command, captured.err)
        assert captured.err.startswith(f"mjteleop: error: {path}"), (command, captured.err)
        assert needle in captured.err, (command, captured.err)
        assert "episode 0" not in captured.out
        assert fingerprint(path) == before, command


def test_unknown_demo_names_the_file_and_the_demos_there(good, capsys):
    before = fingerprint(good)
    assert main(["replay", str(good), "--demo", "demo_9", "--render", "none"]) == 2
    err = capsys.readouterr().err
    assert err == f"mjteleop: error: {good}: no demonstration 'demo_9' (demos: demo_1 .. demo_2)\n"
    assert fingerprint(good) == before


def test_missing_file(tmp_path, capsys):
    for argv in (["info", str(tmp_path / "nope.hdf5")], ["replay", str(tmp_path / "nope.hdf5"), "--render", "none"]):
        assert main(argv) == 2
        assert capsys.readouterr().err == f"mjteleop: error: {tmp_path / 'nope.hdf5'}: no such file\n"


@pytest.mark.parametrize("damage", [_truncated, _wrong_state_width, _model_does_not_compile])
def test_bad_file_in_a_real_process_prints_no_traceback(tmp_path, good, damage):
    path = tmp_path / "bad.hdf5"
    damage(path, good)
    before = fingerprint(path)
    proc = cli("replay", str(path), "--render", "none")
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and str(path) in proc.stderr and "Traceback" not in proc.stderr
    assert fingerprint(path) == before
