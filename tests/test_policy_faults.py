"""A user's --policy that edits its observation or raises (issue 21, items 2 and 3): what is recorded
stays what the simulation observed; any exception is one line naming the policy and the step, exit 2,
and the episodes finished before it stay in the file. Real ``mjteleop`` processes."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest
from data_files import fingerprint, record

from mjteleop.cli import main

TESTS = Path(__file__).parent
EVAL = ["lift", "--device", "none", "--render", "none", "--max-fr", "0"]


def _run(*args: str, cwd: Path = TESTS) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-m", "mjteleop", *args], capture_output=True, text=True, timeout=300, env=env, cwd=cwd)


def _arrays(path: Path) -> dict[str, np.ndarray]:
    with h5py.File(path, "r") as f:
        out = {}
        for name in f["data"]:
            demo = f["data"][name]
            out[f"{name}/actions"] = demo["actions"][()]
            for group in ("obs", "next_obs"):
                for key in demo[group]:
                    out[f"{name}/{group}/{key}"] = demo[group][key][()]
        return out


def test_a_policy_editing_its_observation_in_place_records_what_a_plain_policy_records(tmp_path):
    """Item 2: obs[t] == next_obs[t-1] and every recorded array equals the non-editing policy's
    (each in a fresh process: the expert's random state carries over between runs in one)."""
    plain, edited = tmp_path / "plain.hdf5", tmp_path / "edited.hdf5"
    for policy, path in (("policies:expert", plain), ("policies:normalising", edited)):
        proc = _run(*EVAL, "--policy", policy, "--episodes", "2", "--out", str(path))
        assert proc.returncode == 0, proc.stderr
    a, b = _arrays(plain), _arrays(edited)
    assert a.keys() == b.keys() and len(a) > 20
    worst = max(float(np.abs(a[k] - b[k]).max()) for k in a)
    print(f"largest difference between the two recordings: {worst:g}")
    assert worst == 0.0
    with h5py.File(edited, "r") as f:
        for name in f["data"]:
            demo = f["data"][name]
            for key in ("robot0_eef_pos", "cube_pos", "object"):
                np.testing.assert_array_equal(demo["obs"][key][1:], demo["next_obs"][key][:-1])


@pytest.mark.parametrize(
    ("policy", "needle"),
    [
        ("policies:runtime_error", "policy policies:runtime_error at step 5 of episode 1 raised RuntimeError: the network diverged"),
        ("policies:key_error", "policy policies:key_error at step 0 of episode 1 raised KeyError: 'agentview_image'"),
        ("policies:reset_error", "policy policies:reset_error: reset() before episode 1 raised ValueError: no checkpoint loaded"),
    ],
)
def test_a_policy_that_raises_is_one_line_exit_2_and_the_finished_episodes_stay(tmp_path, policy, needle):
    """Item 3: episode 0 succeeds and is kept; the exception in episode 1 is one line naming policy and step."""
    path = tmp_path / "demos.hdf5"
    proc = _run(*EVAL, "--policy", policy, "--episodes", "3", "--out", str(path))
    print(proc.stderr)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr == f"mjteleop: error: {needle}\n"
    assert "1 episodes written" in proc.stdout
    with h5py.File(path, "r") as f:
        assert list(f["data"]) == ["demo_1"]
    assert main(["info", str(path), "--check"]) == 0


@pytest.mark.parametrize(
    ("source", "needle"),
    [
        ("def act(obs):\n    return [0.0] * 7 +\n", "mypolicy.py, line 2: SyntaxError: invalid syntax"),
        ("raise RuntimeError('weights not found')\n", "importing mypolicy failed: RuntimeError: weights not found"),
        ("import json\njson.loads('{')\n", "importing mypolicy failed: JSONDecodeError: Expecting property name"),
    ],
)
def test_a_policy_module_that_fails_to_import_is_one_line_and_leaves_the_file(tmp_path, source, needle):
    """Item 3: a SyntaxError or an exception at import, before anything is recorded."""
    path = tmp_path / "demos.hdf5"
    assert record(path, episodes=1) == 0
    before = fingerprint(path)
    (tmp_path / "mypolicy.py").write_text(textwrap.dedent(source))
    proc = _run(*EVAL, "--policy", "mypolicy:act", "--episodes", "1", "--out", str(path), cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("mjteleop: error: --policy 'mypolicy:act': ")
    assert needle in proc.stderr, proc.stderr
    assert fingerprint(path) == before and "episode 0" not in proc.stdout


def test_a_policy_returning_what_numpy_cannot_read_is_one_line(tmp_path):
    """Item 3: a torch tensor that requires grad raises RuntimeError inside numpy, not in the policy."""
    proc = _run(*EVAL, "--policy", "policies:grad_tensor", "--episodes", "1", "--out", str(tmp_path / "x.hdf5"))
    assert proc.returncode == 2 and proc.stderr == (
        "mjteleop: error: policy policies:grad_tensor at step 0 of episode 0 did not return numbers "
        "(RuntimeError: Can't call numpy() on Tensor that requires grad)\n"), proc.stderr
