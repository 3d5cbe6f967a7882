"""Recording: which episodes are kept, appending and overwriting, path errors, and crash safety
(real subprocesses killed with SIGKILL at several moments, and interrupted with Ctrl+C)."""

from __future__ import annotations

import io
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from data_files import cli, fingerprint, record

from mjteleop.command import Command, Event
from mjteleop.data.layout import DataError
from mjteleop.data.recorder import HDF5Recorder, _signals_held
from mjteleop.devices.device import Device
from mjteleop.devices.scripted import ScriptedExpert
from mjteleop.env import TeleopEnv
from mjteleop.session import Session

REFERENCE_EPISODES = 10


class ResetSomeEpisodes(Device):
    """The scripted Lift expert, except that chosen episodes are ended with RESET after 5 steps."""

    name = "scripted"

    def __init__(self, failing: set[int]) -> None:
        super().__init__()
        self.expert = ScriptedExpert("lift", seed=0)
        self.failing = failing
        self.episode = -1
        self.steps = 0

    def reset(self) -> None:
        self.expert.reset()
        self.episode += 1
        self.steps = 0

    def read(self, observation) -> Command:
        command = self.expert.read(observation)
        self.steps += 1
        command.events = Event.RESET if self.episode in self.failing and self.steps > 5 else Event.NONE
        return command


def _session(path: Path, keep_failed: bool) -> list[bool]:
    env = TeleopEnv("lift")
    recorder = HDF5Recorder(path, env, device="scripted", keep_failed=keep_failed)
    try:
        results = Session(env, ResetSomeEpisodes({0, 2}), max_fr=0, recorder=recorder, log=io.StringIO()).run(4, seed=0)
    finally:
        recorder.close()
    return [r.success for r in results]


def _demos(path: Path) -> dict[str, dict]:
    with h5py.File(path, "r") as f:
        return {name: dict(f["data"][name].attrs) | {"steps": f["data"][name]["actions"].shape[0]} for name in f["data"]}


def test_only_successful_episodes_are_kept_by_default(tmp_path):
    path = tmp_path / "default.hdf5"
    assert _session(path, keep_failed=False) == [False, True, False, True]
    demos = _demos(path)
    assert list(demos) == ["demo_1", "demo_2"]
    assert [d["seed"] for d in demos.values()] == [1, 3]
    assert all(d["success"] and d["ended_by"] == "success" for d in demos.values())


def test_keep_failed_keeps_every_episode_with_its_success_flag(tmp_path):
    path = tmp_path / "all.hdf5"
    _session(path, keep_failed=True)
    demos = _demos(path)
    assert [d["seed"] for d in demos.values()] == [0, 1, 2, 3]
    assert [bool(d["success"]) for d in demos.values()] == [False, True, False, True]
    assert [d["ended_by"] for d in demos.values()] == ["reset", "success", "reset", "success"]
    assert demos["demo_1"]["steps"] == demos["demo_3"]["steps"] == 5
    with h5py.File(path, "r") as f:
        assert f["data"].attrs["total"] == sum(d["steps"] for d in demos.values())
        assert f["data/demo_1/dones"][()].tolist() == [0, 0, 0, 0, 1]  # ended by the trajectory's end only


def test_appending_continues_numbering_and_keeps_the_index_consistent(tmp_path, capsys):
    path = tmp_path / "demos.hdf5"
    assert record(path, episodes=2, seed=0) == 0
    with h5py.File(path, "r") as f:
        first = {n: f["data"][n]["states"][()] for n in f["data"]}
    assert record(path, episodes=2, seed=10) == 0
    demos = _demos(path)
    assert list(demos) == ["demo_1", "demo_2", "demo_3", "demo_4"]
    assert [d["seed"] for d in demos.values()] == [0, 1, 10, 11]
    with h5py.File(path, "r") as f:
        for name, states in first.items():
            np.testing.assert_array_equal(f["data"][name]["states"][()], states)  # earlier demos untouched
        assert f["data"].attrs["total"] == sum(d["steps"] for d in demos.values())
        assert sorted(n.decode() for n in f["mask/train"][()]) == sorted(demos)
    assert "2 episodes written to" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demos.hdf5"]  # no scratch copy or lock left behind


def test_overwrite_replaces_the_file(tmp_path):
    path = tmp_path / "demos.hdf5"
    assert record(path, episodes=3) == 0
    assert record(path, "--overwrite", episodes=1, seed=7) == 0
    demos = _demos(path)
    assert list(demos) == ["demo_1"] and demos["demo_1"]["seed"] == 7


def test_overwrite_replaces_a_file_that_is_not_hdf5(tmp_path, capsys):
    path = tmp_path / "notes.hdf5"
    path.write_text("not a demonstration file")
    before = fingerprint(path)
    assert record(path, episodes=1) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err and "not an HDF5 file" in err and "--overwrite" in err
    assert fingerprint(path) == before
    assert record(path, "--overwrite", episodes=1) == 0
    assert list(_demos(path)) == ["demo_1"]


@pytest.mark.parametrize(
    ("task", "extra", "needle"),
    [
        ("stack", [], "holds Lift demonstrations, not Stack"),
        ("lift", ["--cameras", "agentview"], "camera_names, camera_widths, has_offscreen_renderer, use_camera_obs differ"),
        ("lift", ["--image-size", "64"], None),  # no cameras: the image size does not matter
    ],
)
def test_appending_incompatible_episodes_is_refused_and_leaves_the_file(tmp_path, capsys, task, extra, needle):
    path = tmp_path / "demos.hdf5"
    assert record(path, episodes=1) == 0
    before = fingerprint(path)
    capsys.readouterr()
    code = record(path, *extra, task=task, episodes=1)
    captured = capsys.readouterr()
    if needle is None:
        assert code == 0 and len(_demos(path)) == 2
        return
    assert code == 2
    assert captured.err.count("\n") == 1 and needle in captured.err and str(path) in captured.err
    assert "episode 0" not in captured.out
    assert fingerprint(path) == before


@pytest.mark.parametrize("where", ["missing/folder/out.hdf5", "a_file/out.hdf5", "."])
def test_unwritable_path_fails_before_the_first_episode(tmp_path, where):
    (tmp_path / "a_file").write_text("x")
    proc = cli("lift", "--device", "scripted", "--render", "none", "--episodes", "1", "--max-fr", "0",
               "--out", str(tmp_path / where))
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("mjteleop: error: ") and "Traceback" not in proc.stderr
    assert "episode" not in proc.stdout


def test_two_recorders_cannot_write_the_same_file(tmp_path):
    env = TeleopEnv("lift")
    first = HDF5Recorder(tmp_path / "demos.hdf5", env, device="scripted")
    try:
        with pytest.raises(DataError, match="another process is writing this file"):
            HDF5Recorder(tmp_path / "demos.hdf5", env, device="scripted")
    finally:
        first.close()


@pytest.fixture
def ctrl_c_raises():
    """Python's Ctrl+C handler, whatever this process inherited (a shell's background job starts with SIGINT ignored)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def test_ctrl_c_during_an_append_is_delivered_after_it(ctrl_c_raises):
    seen = []
    with pytest.raises(KeyboardInterrupt), _signals_held():
        signal.raise_signal(signal.SIGINT)
        seen.append("append finished")
    assert seen == ["append finished"]


# -- real processes, killed ------------------------------------------------------------------
@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted recording of the same seeded expert episodes, to compare killed files with."""
    path = tmp_path_factory.mktemp("reference") / "reference.hdf5"
    assert record(path, episodes=REFERENCE_EPISODES, seed=0) == 0
    with h5py.File(path, "r") as f:
        return {name: {key: f["data"][name][key][()] for key in ("states", "actions", "physics_state", "obs/object")}
                for name in f["data"]}


def _recording(path: Path, max_fr: str = "0") -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "mjteleop", "lift", "--device", "scripted", "--render", "none", "--episodes", "1000",
         "--max-fr", max_fr, "--out", str(path)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, "MUJOCO_GL": "egl"},
        preexec_fn=_ctrl_c_by_default,
    )


def _ctrl_c_by_default() -> None:
    """In the child: SIGINT at its default, as from a terminal, even where the test run's own is ignored (nohup, &)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_for_kept(proc: subprocess.Popen[str], kept: int) -> int:
    """Read stdout until ``kept`` episodes were reported kept (0: until the device bindings)."""
    seen = 0
    while True:
        line = proc.stdout.readline()
        assert line, proc.stderr.read()
        if kept == 0 and "scripted" in line:
            return 0
        seen += "kept" in line
        if kept and seen >= kept:
            return seen


def _check_intact(path: Path, reference: dict, at_least: int) -> int:
    with h5py.File(path, "r") as f:  # plain h5py, as robomimic opens it
        names = sorted(f["data"], key=lambda n: int(n[5:]))
        assert len(names) >= at_least
        assert names == [f"demo_{k}" for k in range(1, len(names) + 1)]
        for name in names:
            for key, expected in reference[name].items():
                np.testing.assert_array_equal(f["data"][name][key][()], expected)
        assert f["data"].attrs["total"] == sum(f["data"][n]["actions"].shape[0] for n in names)
        masks = [n.decode() for key in ("train", "valid") for n in f["mask"][key][()]]
        assert sorted(masks) == sorted(names)
        return len(names)


@pytest.mark.parametrize(("kept", "delay"), [(0, 0.0), (1, 0.0), (2, 0.012), (3, 0.031), (5, 0.047), (6, -1.0)])
def test_sigkill_while_recording_leaves_every_finished_episode_intact(tmp_path, reference, kept, delay):
    """Killed at startup, right after an episode was kept, mid-episode and (by chance) mid-append."""
    path = tmp_path / "killed.hdf5"
    proc = _recording(path)
    try:
        seen = _wait_for_kept(proc, kept)
        if delay != 0.0:
            time.sleep(delay if delay > 0 else random.uniform(0.0, 0.08))
    finally:
        proc.kill()
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    found = _check_intact(path, reference, at_least=seen)
    assert found <= REFERENCE_EPISODES
    # the next session appends to the killed file despite the scratch copy and lock left behind
    assert record(path, episodes=1, seed=100) == 0
    demos = _demos(path)
    assert len(demos) == found + 1 and demos[f"demo_{found + 1}"]["seed"] == 100
    assert sorted(p.name for p in tmp_path.iterdir()) == ["killed.hdf5"]


def test_ctrl_c_ends_cleanly_keeping_finished_episodes(tmp_path, reference):
    path = tmp_path / "interrupted.hdf5"
    proc = _recording(path, max_fr="20")  # real time: about 2 s per episode
    try:
        _wait_for_kept(proc, 1)
        time.sleep(0.5)  # in the middle of the second episode
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130
    assert err.strip().splitlines()[-1] == "mjteleop: interrupted" and "Traceback" not in err
    assert "1 episodes written to" in out
    assert _check_intact(path, reference, at_least=1) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["interrupted.hdf5"]
