"""File headers and values that ``info --check`` must catch (issue 21, items 4 and 5), and merge's
duplicates: each bad file is one line and exit 2 in ``info --check``, replay, append and merge, never
a traceback, and nothing is changed or written."""

from __future__ import annotations

import json
import os
import shutil

import h5py
import numpy as np
import pytest
from data_files import cli, fingerprint, record

from mjteleop.cli import main

APPEND = ["lift", "--device", "scripted", "--render", "none", "--episodes", "1", "--max-fr", "0", "--out"]


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    path = tmp_path_factory.mktemp("header") / "good.hdf5"
    assert record(path, episodes=2) == 0
    return path


@pytest.fixture(scope="module")
def other(tmp_path_factory):
    path = tmp_path_factory.mktemp("header_other") / "other.hdf5"
    assert record(path, episodes=1, seed=5) == 0
    return path


def _settings(f, **changes):
    settings = json.loads(f["data"].attrs["mjteleop"])
    settings.update(changes)
    f["data"].attrs["mjteleop"] = json.dumps(settings)


def _env_kwargs(f, **changes):
    args = json.loads(f["data"].attrs["env_args"])
    args["env_kwargs"].update(changes)
    f["data"].attrs["env_args"] = json.dumps(args)


def _replace(group, key, values):
    del group[key]
    group.create_dataset(key, data=values)


def _reverse_time(g):
    states = g["states"][()]
    states[:, 0] = states[::-1, 0]
    g["states"][...] = states


def _images_in_demo_1_only(f):
    del f["data"].attrs["env_args"]  # no camera list to check against: the demos must agree with each other
    for group in ("obs", "next_obs"):
        steps = f["data/demo_1/actions"].shape[0]
        f[f"data/demo_1/{group}"].create_dataset("agentview_image", data=np.zeros((steps, 8, 8, 3), np.uint8))


def _mask_lists_demo_1_twice(f):
    del f["mask/train"]
    f["mask"].create_dataset("train", data=np.array([b"demo_1", b"demo_1"]))


HEADER = {
    "env_info_not_json": (lambda f: f["data"].attrs.__setitem__("env_info", "{robots: panda"), "data attribute env_info is not JSON"),
    "env_args_not_json": (lambda f: f["data"].attrs.__setitem__("env_args", "not json"), "data attribute env_args is not JSON"),
    "env_info_a_list": (lambda f: f["data"].attrs.__setitem__("env_info", "[2]"), "data attribute env_info is not a JSON object"),
    "env_args_a_list": (lambda f: f["data"].attrs.__setitem__("env_args", "[1]"), "data attribute env_args is not a JSON object"),
    "env_missing": (lambda f: f["data"].attrs.__delitem__("env"), "data lacks the attribute env (the task: Lift, Stack)"),
    "env_door": (lambda f: f["data"].attrs.__setitem__("env", "Door"), 'data attribute env is "Door", not one of Lift, Stack'),
    "env_number": (lambda f: f["data"].attrs.__setitem__("env", 3), "data attribute env is 3, not one of Lift, Stack"),
    "control_freq_fast": (lambda f: _settings(f, control_freq="fast"),
                          'data attribute mjteleop has control_freq "fast", not a number of steps per second above 0'),
    "control_freq_zero": (lambda f: _settings(f, control_freq=0),
                          "data attribute mjteleop has control_freq 0, not a number of steps per second above 0"),
    "env_args_control_freq_zero": (lambda f: _env_kwargs(f, control_freq=0),
                                   "data attribute env_args has control_freq 0, not a number"),
    "num_samples_fraction": (lambda f: f["data/demo_1"].attrs.__setitem__("num_samples", f["data/demo_1/actions"].shape[0] + 0.5),
                             "demo_1 attribute num_samples is "),
    "num_samples_text": (lambda f: f["data/demo_2"].attrs.__setitem__("num_samples", "many"),
                         "demo_2 attribute num_samples is 'many', not a number of steps"),
    "success_maybe": (lambda f: f["data/demo_1"].attrs.__setitem__("success", "maybe"),
                      'demo_1 attribute success is "maybe", not true or false'),
    "seed_abc": (lambda f: f["data/demo_2"].attrs.__setitem__("seed", "abc"), 'demo_2 attribute seed is "abc", not an integer'),
    "actions_outside": (lambda f: f["data/demo_1/actions"].__setitem__((3, 0), 1.5),
                        "demo_1/actions has 1 values outside [-1, 1] (first: 1.5 at step 3)"),
    "integer_states": (lambda f: _replace(f["data/demo_1"], "states", np.round(f["data/demo_1/states"][()]).astype(np.int64)),
                       "demo_1/states holds int64 values, not floats"),
    "reversed_time": (lambda f: _reverse_time(f["data/demo_1"]), "demo_1/states time does not rise"),
    "images_env_args_does_not_name": (lambda f: _env_kwargs(f, camera_names=["agentview"], use_camera_obs=True),
                                      "demo_1/obs has no agentview_image (env_args names the cameras agentview)"),
    "images_in_one_demo_only": (_images_in_demo_1_only, "demo_2/obs lacks agentview_image, unlike data/demo_1"),
    "mask_names_the_differing_demos": (_mask_lists_demo_1_twice,
                                       "mask/train lists 2 demos, expected 2: lacks demo_2; lists demo_1 twice"),
}


@pytest.mark.parametrize("case", HEADER)
def test_header_and_value_problems_are_found_by_check_and_refused_everywhere(tmp_path, good, other, capsys, case):
    change, needle = HEADER[case]
    path = tmp_path / "bad.hdf5"
    shutil.copy(good, path)
    with h5py.File(path, "a") as f:
        change(f)
    before = fingerprint(path)
    capsys.readouterr()
    assert main(["info", str(path), "--check"]) == 2
    err = capsys.readouterr().err
    print(err)
    assert needle in err and "Traceback" not in err, err
    assert all(line.startswith(f"{path}") for line in err.splitlines())
    for argv in (["replay", str(path), "--render", "none"], [*APPEND, str(path)],
                 ["merge", str(path), str(other), "--out", str(tmp_path / "merged.hdf5")]):
        assert main(argv) == 2, argv
        captured = capsys.readouterr()
        assert captured.err.count("\n") == 1 and captured.err.startswith("mjteleop: error: "), (argv, captured.err)
        assert "episode 0" not in captured.out
    code = main(["info", str(path)])  # the table, with a one-line warning count; or, when no table can be read, one line
    assert code == 0 or code == 2 and case == "num_samples_text"
    assert capsys.readouterr().err.count("\n") == 1
    assert fingerprint(path) == before and sorted(p.name for p in tmp_path.iterdir()) == ["bad.hdf5"]


@pytest.mark.parametrize("value", [0, "fast"])
def test_control_freq_zero_or_text_is_one_line_in_real_processes(tmp_path, good, other, value):
    """Item 4: no ZeroDivisionError (or ValueError) from info, info --check, replay or merge."""
    path = tmp_path / "bad.hdf5"
    shutil.copy(good, path)
    with h5py.File(path, "a") as f:
        _settings(f, control_freq=value)
    for args, code in ((["info", str(path), "--check"], 2), (["replay", str(path), "--render", "none"], 2),
                       (["merge", str(path), str(other), "--out", str(tmp_path / "m.hdf5")], 2),
                       (["merge", str(other), str(path), "--out", str(tmp_path / "m.hdf5")], 2), (["info", str(path)], 0)):
        done = cli(*args)
        assert done.returncode == code and "Traceback" not in done.stderr, (args, done.stderr)
        assert done.stderr.count("\n") == 1 and "control_freq" in done.stderr, (args, done.stderr)
    assert not (tmp_path / "m.hdf5").exists()


def test_merge_whose_first_input_lacks_env_is_one_line(tmp_path, good, other, capsys):
    first = tmp_path / "first.hdf5"
    shutil.copy(good, first)
    with h5py.File(first, "a") as f:
        del f["data"].attrs["env"]
    assert main(["merge", str(first), str(other), "--out", str(tmp_path / "m.hdf5")]) == 2
    err = capsys.readouterr().err
    assert err == f"mjteleop: error: {first}: data lacks the attribute env (the task: Lift, Stack); nothing was merged\n"


def _same_path(good, tmp_path):
    return good


def _hard_link(good, tmp_path):
    os.link(good, tmp_path / "link.hdf5")
    return tmp_path / "link.hdf5"


def _symlink(good, tmp_path):
    (tmp_path / "symlink.hdf5").symlink_to(good)
    return tmp_path / "symlink.hdf5"


def _copy(good, tmp_path):
    shutil.copy(good, tmp_path / "copy.hdf5")
    return tmp_path / "copy.hdf5"


def _one_demo_again(good, tmp_path):
    """Another file holding one of good's demos (as a merge output that included it would)."""
    path = tmp_path / "again.hdf5"
    shutil.copy(good, path)
    with h5py.File(path, "a") as f:
        del f["data/demo_1"]
        f["data"].attrs["total"] = f["data/demo_2/actions"].shape[0]
        del f["mask/train"]
        f["mask"].create_dataset("train", data=np.array([b"demo_2"]))
    return path


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (_same_path, "good.hdf5: is given twice, so its demos would be merged twice"),
        (_hard_link, "link.hdf5: is the same file as "),
        (_symlink, "symlink.hdf5: is the same file as "),
        (_copy, "copy.hdf5: data/demo_1 is the same demonstration as "),
        (_one_demo_again, "again.hdf5: data/demo_2 is the same demonstration as "),
    ],
)
def test_merge_refuses_the_same_demos_twice_unless_allowed(tmp_path, good, capsys, make, needle):
    second = make(good, tmp_path)
    out = tmp_path / "merged.hdf5"
    assert main(["merge", str(good), str(second), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and "(--allow-duplicates merges" in err and err.endswith("nothing was merged\n"), err
    assert not out.exists()
    assert main(["merge", str(good), str(second), "--out", str(out), "--allow-duplicates"]) == 0
    with h5py.File(out, "r") as f, h5py.File(second, "r") as g:
        assert len(f["data"]) == 2 + len(g["data"])


def test_merge_messages_name_the_files_not_a_session(tmp_path, good, capsys):
    """Item 4: "this session" belongs to recording; merge names the first input."""
    flipped = tmp_path / "flipped.hdf5"
    assert record(flipped, "--image-convention", "opengl", episodes=1, seed=9) == 0
    capsys.readouterr()
    assert main(["merge", str(good), str(flipped), "--out", str(tmp_path / "m.hdf5")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "this session" not in err and "the episode" not in err
    assert f"stores opengl images, {good} upright ones" in err
