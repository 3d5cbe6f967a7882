"""robosuite's own recorded files (DataCollectionWrapper + its gather-to-hdf5, in the side environment) read by
mjteleop's info and states replay, also when their absolute mesh paths come from another machine."""

from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import pytest
from data_files import cli, fingerprint
from side_env import ROBOSUITE

SCRIPTS = Path(__file__).parent / "side_scripts"
ELSEWHERE = "/home/someone-else/venv/lib/python3.11/site-packages"  # where another machine's robosuite was


@pytest.fixture(scope="module")
def robosuite_file(tmp_path_factory) -> Path:
    """Two Lift demos recorded by robosuite 1.5.2 itself with a scripted action sequence."""
    out = tmp_path_factory.mktemp("robosuite")
    proc = ROBOSUITE.run([str(SCRIPTS / "robosuite_record.py"), str(out), "2"], timeout=600,
                         env={"MUJOCO_GL": "egl", "PATH": "/usr/bin:/bin"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out / "demo.hdf5"


def _assets_folder(path: Path) -> Path:
    """The side environment's robosuite/models/assets, read from the paths robosuite wrote."""
    with h5py.File(path) as f:
        model = f["data/demo_1"].attrs["model_file"]
    start = model.index('file="/') + len('file="')
    mesh = model[start:model.index('"', start)]
    return Path(mesh[: mesh.index("/robosuite/models/assets/") + len("/robosuite/models/assets")])


@pytest.fixture(scope="module")
def foreign_file(robosuite_file, tmp_path_factory) -> Path:
    """The same file as if recorded on another machine: its asset paths point to a robosuite that is not here."""
    path = tmp_path_factory.mktemp("foreign") / "demo.hdf5"
    shutil.copy(robosuite_file, path)
    prefix = str(_assets_folder(robosuite_file).parent.parent.parent)
    with h5py.File(path, "a") as f:
        for name in f["data"]:
            f[f"data/{name}"].attrs["model_file"] = f[f"data/{name}"].attrs["model_file"].replace(prefix, ELSEWHERE)
    return path


def test_info_on_robosuite_file_says_success_is_not_recorded(robosuite_file):
    proc = cli("info", str(robosuite_file))
    assert proc.returncode == 0, proc.stderr
    summary, header, *rows = proc.stdout.strip().splitlines()
    assert "2 demos (success not recorded)" in summary and "by version 1.5.2" in summary
    assert [row.split()[0] for row in rows] == ["demo_1", "demo_2"] and header.split()[2] == "success"
    assert all(row.split()[2] == "-" and int(row.split()[1]) > 20 for row in rows)


def test_states_replay_of_robosuite_file_reproduces_its_states(robosuite_file):
    proc = cli("replay", str(robosuite_file), "--mode", "states", "--render", "none")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "max state divergence: 0"


def test_missing_meshes_of_a_foreign_file_are_named_in_one_line(foreign_file):
    before = fingerprint(foreign_file)
    proc = cli("replay", str(foreign_file), "--mode", "states", "--render", "none")
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert f"model_file asset {ELSEWHERE}/robosuite/models/assets/" in proc.stderr and "--assets DIR" in proc.stderr
    assert fingerprint(foreign_file) == before


def test_assets_folder_lets_a_foreign_file_replay_exactly(robosuite_file, foreign_file):
    before = fingerprint(foreign_file)
    proc = cli("replay", str(foreign_file), "--mode", "states", "--render", "none", "--assets", str(_assets_folder(robosuite_file)))
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert lines[-1] == "max state divergence: 0" and len(lines) == 3
    assert fingerprint(foreign_file) == before


def test_assets_folder_without_the_file_names_both(robosuite_file, foreign_file, tmp_path):
    proc = cli("replay", str(foreign_file), "--mode", "states", "--render", "none", "--assets", str(tmp_path))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert f"does not exist; not under {tmp_path} either" in proc.stderr
