"""``info --check`` and the damage it must catch (issue 12 items 7 and 8): one line per problem,
exit 2, and replay and append refuse the same files in one line without changing them. Plus a
fuzz test: 50 byte-flip variants of a valid file."""

from __future__ import annotations

import random
import shutil

import h5py
import numpy as np
import pytest
from data_files import fingerprint, record

from mjteleop.cli import main

APPEND = ["lift", "--device", "scripted", "--render", "none", "--episodes", "1", "--max-fr", "0", "--out"]


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    path = tmp_path_factory.mktemp("good") / "good.hdf5"
    assert record(path, episodes=2) == 0
    return path


def _edit(good, path, change):
    shutil.copy(good, path)
    with h5py.File(path, "a") as f:
        change(f["data/demo_1"], f)


def _not_utf8(group, key):
    """What a flipped top bit in a UTF-8 string attribute gives."""
    raw = group.attrs[key].encode()[:200] + b"\xff\xfe"
    group.attrs.create(key, data=np.array(raw, dtype=h5py.string_dtype("utf-8", len(raw))))


def _replace(group, key, values):
    del group[key]
    group.create_dataset(key, data=values)


DAMAGE = {
    "nan_actions": (lambda g, f: g["actions"].__setitem__((3, 0), np.nan), "demo_1/actions has 1 values that are NaN"),
    "inf_states": (lambda g, f: g["states"].__setitem__((2, 5), np.inf), "demo_1/states has 1 values that are NaN"),
    "empty_demo": (lambda g, f: [_replace(g, k, g[k][:0]) for k in list(g) if isinstance(g[k], h5py.Dataset)]
                   + [_replace(g[o], k, g[o][k][:0]) for o in ("obs", "next_obs") for k in list(g[o])]
                   + [g.attrs.__setitem__("num_samples", 0)], "demo_1 has no steps"),
    "model_does_not_compile": (lambda g, f: g.attrs.__setitem__("model_file", g.attrs["model_file"].replace("<worldbody>", "<worldbody><geom size='x'/>", 1)),
                               "demo_1 model_file does not compile"),
    "model_not_utf8": (lambda g, f: _not_utf8(g, "model_file"), "demo_1 has a text attribute that is not valid UTF-8"),
    "states_width": (lambda g, f: _replace(g, "states", g["states"][:, :-1]), "states has width 31"),
    "unknown_flag": (lambda g, f: g["physics_state"].attrs.__setitem__("flags", ["mjSTATE_TIME", "mjSTATE_WARP"]),
                     "physics_state flag 'mjSTATE_WARP' is unknown"),
    "bad_task_params": (lambda g, f: g.attrs.__setitem__("task_params", '{"cube_xy": [0, 0]}'), "task_params"),
    "bad_task_params_unsigned": (lambda g, f: (g.attrs.__setitem__("task_params", '{"cube_xy": [0, 0]}'), g.attrs.__delitem__("model_sha256")),
                                 "task_params has cube_xy, the task needs cube_half_size, cube_xy, cube_yaw"),
    "string_actions": (lambda g, f: _replace(g, "actions", g["actions"][()].astype("S8")), "actions holds |S8 values, not numbers"),
    "wrong_total": (lambda g, f: f["data"].attrs.__setitem__("total", 5), "data total is 5"),
    "mask_unknown_demo": (lambda g, f: (f["mask"].__delitem__("train"), f["mask"].create_dataset("train", data=np.array([b"demo_1", b"demo_7"]))),
                          "mask names demos that do not exist (demo_7)"),
    "duplicate_number": (lambda g, f: f["data"].copy(g, "demo_01"), "data/demo_1 has the same number as data/demo_01"),
}


@pytest.mark.parametrize("case", DAMAGE)
def test_damage_is_reported_by_check_and_refused_by_replay_and_append(tmp_path, good, capsys, case):
    change, needle = DAMAGE[case]
    path = tmp_path / "bad.hdf5"
    _edit(good, path, change)
    before = fingerprint(path)
    capsys.readouterr()
    assert main(["info", str(path), "--check"]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err, err
    assert all(line.startswith(f"{path}") for line in err.splitlines())
    for argv in (["replay", str(path), "--render", "none"], [*APPEND, str(path)]):
        assert main(argv) == 2, argv
        captured = capsys.readouterr()
        assert captured.err.count("\n") == 1 and captured.err.startswith("mjteleop: error: "), captured.err
        assert "episode 0" not in captured.out
    assert main(["info", str(path)]) == 0  # the table still prints, with a one-line warning count
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and "problems (mjteleop info" in captured.err
    assert fingerprint(path) == before


def test_a_sound_file_passes_the_check(good, capsys):
    assert main(["info", str(good), "--check"]) == 0
    assert capsys.readouterr().out == f"{good}: no problems found\n"


def test_fuzz_50_byte_flips_through_check_replay_and_append(tmp_path, good, capsys):
    """No traceback; a file the check passes replays exactly; a file it fails is refused and untouched."""
    data = good.read_bytes()
    rng = random.Random(12)
    outcomes = {"refused": 0, "benign": 0}
    for k in range(50):
        variant = bytearray(data)
        offset = rng.randrange(len(variant))
        variant[offset] ^= 1 << rng.randrange(8)
        path = tmp_path / f"flip{k}.hdf5"
        path.write_bytes(bytes(variant))
        before = fingerprint(path)
        capsys.readouterr()
        checked = main(["info", str(path), "--check"])
        replayed = main(["replay", str(path), "--render", "none"])
        out = capsys.readouterr().out
        assert checked in (0, 2) and replayed in (0, 2), (offset, checked, replayed)
        if checked == 0:
            assert replayed == 0 and "max state divergence: 0\n" in out, (offset, out)
            outcomes["benign"] += 1
        else:
            assert replayed == 2, offset
            assert main([*APPEND, str(path)]) == 2, offset
            assert fingerprint(path) == before, offset
            outcomes["refused"] += 1
        err = capsys.readouterr().err
        assert "Traceback" not in err
        path.unlink()
    assert outcomes["refused"] >= 15, outcomes  # here 30 of 50: the rest land in unused bytes and replay exactly


@pytest.mark.parametrize("byte", [0, 7])  # lowest mantissa byte (a 1e-16 relative change), sign/exponent byte
def test_a_flipped_byte_in_raw_state_data_is_a_read_error_not_a_divergence(tmp_path, good, capsys, byte):
    """Item 7: fletcher32 turns a raw-data flip (which replayed as divergence 2e-7 or 2e187, exit 0) into exit 2."""
    with h5py.File(good, "r") as f:
        offset = f["data/demo_1/states"].id.get_chunk_info(0).byte_offset + 8 * 40 + byte  # row 1, a qpos value
    data = bytearray(good.read_bytes())
    data[offset] ^= 0x10
    path = tmp_path / "flipped.hdf5"
    path.write_bytes(bytes(data))
    for argv in (["info", str(path), "--check"], ["replay", str(path), "--render", "none"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "data/demo_1" in err and "unreadable" in err, err
