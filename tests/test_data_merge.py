"""``mjteleop merge``: files of several sessions (here two headless workers run in parallel) into one,
renumbered, with total and masks rebuilt, replaying exactly; one-line refusals that write nothing."""

from __future__ import annotations

import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest
from data_files import fingerprint, record

from mjteleop.cli import main


@pytest.fixture(scope="module")
def parts(tmp_path_factory):
    """Two parallel headless collection processes, as a user would run them."""
    folder = tmp_path_factory.mktemp("parts")
    procs = [subprocess.Popen([sys.executable, "-m", "mjteleop", "lift", "--device", "scripted", "--render", "none",
                               "--max-fr", "0", "--episodes", str(n), "--seed", str(seed), "--out", str(folder / f"part{k}.hdf5")],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
             for k, (n, seed) in enumerate([(6, 0), (5, 100)])]
    for proc in procs:
        assert proc.wait(timeout=300) == 0, proc.stderr.read()
    return folder / "part0.hdf5", folder / "part1.hdf5"


def test_merge_renumbers_rebuilds_the_index_and_replays_exactly(tmp_path, parts, capsys):
    out = tmp_path / "all.hdf5"
    before = [fingerprint(p) for p in parts]
    assert main(["merge", *map(str, parts), "--out", str(out)]) == 0
    assert capsys.readouterr().out == f"merged 11 demos from 2 files into {out}\n"
    assert [fingerprint(p) for p in parts] == before
    with h5py.File(out, "r") as f, h5py.File(parts[1], "r") as second:
        names = sorted(f["data"], key=lambda n: int(n[5:]))
        assert names == [f"demo_{k}" for k in range(1, 12)]
        assert [int(f["data"][n].attrs["seed"]) for n in names] == [0, 1, 2, 3, 4, 5, 100, 101, 102, 103, 104]
        np.testing.assert_array_equal(f["data/demo_7/states"][()], second["data/demo_1/states"][()])
        assert f["data"].attrs["total"] == sum(f["data"][n]["actions"].shape[0] for n in names)
        assert [n.decode() for n in f["mask/valid"][()]] == ["demo_10"]
        assert len(f["mask/train"][()]) == 10
    assert main(["info", str(out), "--check"]) == 0
    capsys.readouterr()
    assert main(["replay", str(out), "--render", "none", "--demo", "demo_7"]) == 0
    assert "max state divergence: 0\n" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["all.hdf5"]


def _stack_file(tmp_path, parts):
    path = tmp_path / "stack.hdf5"
    assert record(path, task="stack", episodes=1) == 0
    return path


def _damaged(tmp_path, parts):
    path = tmp_path / "damaged.hdf5"
    shutil.copy(parts[1], path)
    with h5py.File(path, "a") as f:
        f["data/demo_2/actions"][4, 1] = np.nan
    return path


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (_stack_file, "holds Stack demonstrations, not Lift, unlike"),
        (_damaged, "data/demo_2/actions has 1 values that are NaN or infinite; nothing was merged"),
    ],
)
def test_merge_refuses_mismatched_or_damaged_inputs_and_writes_nothing(tmp_path, parts, capsys, make, needle):
    other = make(tmp_path, parts)
    out = tmp_path / "all.hdf5"
    before = fingerprint(other)
    assert main(["merge", str(parts[0]), str(other), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err, err
    assert not out.exists() and fingerprint(other) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [other.name]


def test_merge_refuses_an_existing_output_or_an_input_as_output(tmp_path, parts, capsys):
    existing = tmp_path / "existing.hdf5"
    existing.write_text("keep me")
    assert main(["merge", *map(str, parts), "--out", str(existing)]) == 2
    assert capsys.readouterr().err == f"mjteleop: error: {existing}: already exists (merge writes a new file)\n"
    assert existing.read_text() == "keep me"
    assert main(["merge", str(parts[0]), "--out", str(parts[0])]) == 2
    assert "already exists" in capsys.readouterr().err
