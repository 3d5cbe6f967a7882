"""``mjteleop info``: one row per demo with its length, success, duration, task, device and versions."""

from __future__ import annotations

import h5py
import mujoco
from data_files import fingerprint, record

from mjteleop.cli import main


def test_info_lists_every_demo(tmp_path, capsys):
    path = tmp_path / "demos.hdf5"
    assert record(path, "--keep-failed", "--pos-sensitivity", "0", episodes=1, seed=3) == 0  # cannot move: fails
    assert record(path, episodes=2, seed=4) == 0
    before = fingerprint(path)
    capsys.readouterr()
    assert main(["info", str(path)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    with h5py.File(path, "r") as f:
        steps = [f["data"][f"demo_{k}"]["actions"].shape[0] for k in (1, 2, 3)]
    assert steps[0] == 1000  # the horizon
    total = sum(steps)
    assert lines[0].startswith(f"{path}: 3 demos (2 successful), {total} steps, task Lift, created ")
    assert lines[1].split() == ["demo", "steps", "success", "duration", "task", "device", "seed", "mujoco", "mjteleop"]
    rows = [line.split() for line in lines[2:]]
    assert [r[0] for r in rows] == ["demo_1", "demo_2", "demo_3"]
    assert [int(r[1]) for r in rows] == steps
    assert [r[2] for r in rows] == ["no", "yes", "yes"]
    assert [float(r[3]) for r in rows] == [round(s * 0.05, 2) for s in steps] and all(r[4] == "s" for r in rows)
    assert all(r[5:] == ["Lift", "scripted", r[7], mujoco.__version__, "0.1.0"] for r in rows)
    assert [r[7] for r in rows] == ["3", "4", "5"]
    assert fingerprint(path) == before


def test_info_on_a_robosuite_style_file_shows_what_is_missing(tmp_path, capsys):
    path = tmp_path / "robosuite.hdf5"
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        data.attrs["env"] = "Lift"
        demo = data.create_group("demo_1")
        demo.attrs["model_file"] = "<mujoco/>"
        demo.create_dataset("states", data=[[0.0]] * 4)
        demo.create_dataset("actions", data=[[0.0] * 7] * 4)
    assert main(["info", str(path)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith(f"{path}: 1 demos (success not recorded), 4 steps, task Lift")
    assert lines[2].split() == ["demo_1", "4", "-", "-", "Lift", "-", "-", "-", "-"]


def test_info_names_no_look_without_images_and_ends_quietly_when_its_reader_goes(tmp_path, capsys):
    import subprocess
    import sys

    path = tmp_path / "demos.hdf5"
    assert record(path, episodes=2) == 0
    capsys.readouterr()
    assert main(["info", str(path)]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith(f"{path}: 2 demos") and first.endswith("actions by controller ik"), first  # no images: no look
    # `mjteleop info FILE | head -0`: the reader has gone before info writes (its writes fail with EPIPE)
    proc = subprocess.Popen([sys.executable, "-m", "mjteleop", "info", str(path)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    proc.stdout.close()
    err = proc.stderr.read()
    assert proc.wait(timeout=120) == 0 and "Traceback" not in err and err == "", err
