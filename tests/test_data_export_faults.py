"""export-images under faults (issue 21, item 1): interrupted by SIGKILL, SIGTERM or SIGINT at random
moments, a render worker killed, a full disk, a reader holding the file, a read-only mount, a recording
session on the same file. The file is then byte-identical to before or completely exported, and no
scratch copy, lock or worker process is left behind. Real processes, real signals, a real tmpfs."""

from __future__ import annotations

import json
import errno
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from data_files import cli, fingerprint, record, tmpfs

from mjteleop.cli import main

EXPORT = ["--cameras", "agentview", "--image-size", "32"]
RECORD = ["lift", "--device", "scripted", "--render", "none", "--max-fr", "0"]


@pytest.fixture(scope="module")
def low_dim(tmp_path_factory):
    path = tmp_path_factory.mktemp("export_faults") / "low_dim.hdf5"
    assert record(path, episodes=2, seed=2) == 0
    return path


@pytest.fixture
def copy(low_dim, tmp_path):
    path = tmp_path / "demos.hdf5"
    shutil.copy(low_dim, path)
    return path


def _start(*args: str) -> subprocess.Popen[str]:
    """``mjteleop ARGS`` in its own process group (its render workers join it)."""
    env = {**os.environ, "MUJOCO_GL": "egl"}
    return subprocess.Popen([sys.executable, "-m", "mjteleop", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env, start_new_session=True)


def _export(path: Path, *extra: str) -> subprocess.Popen[str]:
    return _start("export-images", str(path), *EXPORT, *extra)


def _living(group: int) -> list[int]:
    """Processes of the process group ``group`` that still run (zombies do not count)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == group and fields[0] != "Z":
            pids.append(int(entry.name))
    return pids


def _no_processes_left(group: int, wait: float = 30.0) -> bool:
    deadline = time.monotonic() + wait
    while _living(group) and time.monotonic() < deadline:
        time.sleep(0.2)
    return not _living(group)


def _exported(path: Path) -> bool:
    """Every demo holds the 32 px agentview images and env_args names the camera (and the check passes)."""
    with h5py.File(path, "r") as f:
        cameras = json.loads(f["data"].attrs["env_args"])["env_kwargs"].get("camera_names")
        for name in f["data"]:
            steps = f["data"][name]["actions"].shape[0]
            for group in ("obs", "next_obs"):
                if f["data"][name][group]["agentview_image"].shape != (steps, 32, 32, 3):
                    return False
    return cameras == ["agentview"] and main(["info", str(path), "--check"]) == 0


def _left_behind(path: Path) -> list[str]:
    return sorted(p.name for p in path.parent.iterdir() if p.name != path.name)


def _sha(path: Path) -> str:
    return fingerprint(path)[0]


def _wait_for(path: Path, proc: subprocess.Popen[str]) -> None:
    deadline = time.monotonic() + 120
    while not path.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)


def _interrupt_at(low_dim: Path, path: Path, sig: int, moment: float,
                  from_lock: bool = False) -> tuple[subprocess.Popen[str], str, str, bool]:
    """Export a fresh copy of ``low_dim`` and send ``sig`` ``moment`` s after the start (or after the
    export took the writer lock); returns (process, stdout, stderr, whether the file is byte-identical
    to the copy) once every process of the export is gone."""
    shutil.copyfile(low_dim, path)
    before = fingerprint(path)
    proc = _export(path)
    if from_lock:
        _wait_for(path.parent / f".{path.name}.lock", proc)
    time.sleep(moment)
    try:
        os.kill(proc.pid, sig)
    except ProcessLookupError:
        pass
    proc.wait(timeout=300)
    left = _no_processes_left(proc.pid)
    if not left:
        for pid in _living(proc.pid):
            os.kill(pid, signal.SIGKILL)
    assert left, "render workers outlived the export"
    out, err = proc.communicate(timeout=60)
    return proc, out, err, fingerprint(path) == before


def _moments(low_dim: Path, path: Path, count: int, seed: int, from_lock: bool = False) -> list[float]:
    """``count`` random moments within a whole export of ``low_dim`` (timed once, here), from its
    start or from when it took the writer lock."""
    shutil.copyfile(low_dim, path)
    proc = _export(path)
    start = time.monotonic()
    if from_lock:
        _wait_for(path.parent / f".{path.name}.lock", proc)
        start = time.monotonic()
    out, err = proc.communicate(timeout=300)
    full = time.monotonic() - start
    assert proc.returncode == 0 and _exported(path), err
    assert _left_behind(path) == []
    print(f"a whole export takes {full:.1f} s here (loaded machine)")
    return sorted(np.random.default_rng(seed).uniform(0.0, full, count).tolist())


def test_sigkill_at_10_random_moments_leaves_the_file_as_it_was_or_complete(low_dim, tmp_path):
    """SIGKILL cannot be cleaned up after: the file is byte-identical or whole, the render workers
    exit with their parent, and the next writer removes the scratch copy and lock file it left."""
    path = tmp_path / "demos.hdf5"
    outcomes = []
    for moment in _moments(low_dim, path, 10, seed=21):
        proc, _, _, unchanged = _interrupt_at(low_dim, path, signal.SIGKILL, moment)
        complete = not unchanged and _exported(path)
        outcomes.append((round(moment, 1), proc.returncode, "unchanged" if unchanged else "complete" if complete else "DAMAGED"))
        assert unchanged or complete, outcomes
        assert set(_left_behind(path)) <= {".demos.hdf5.scratch", ".demos.hdf5.lock"}
        if not unchanged:
            break  # later moments would hit an export that had already finished
    print(outcomes)
    # the next writer cleans up after a killed one
    proc = _export(path)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert _exported(path) and _left_behind(path) == []


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_sigterm_and_sigint_at_random_moments_leave_the_file_as_it_was_and_nothing_behind(low_dim, tmp_path, sig):
    """Interrupted once it runs (from the moment it takes the writer lock), the export removes its
    scratch copy and lock and says so in one line (exit 130); finished first, the file is whole."""
    path = tmp_path / "demos.hdf5"
    outcomes = []
    for moment in _moments(low_dim, path, 3, seed=int(sig), from_lock=True):
        proc, out, err, unchanged = _interrupt_at(low_dim, path, sig, moment, from_lock=True)
        outcomes.append((round(moment, 1), proc.returncode, "unchanged" if unchanged else "exported"))
        assert _left_behind(path) == [], outcomes
        if proc.returncode == 0:
            assert _exported(path)
        else:  # interrupted; in the instant after the new version landed, the file is whole
            assert proc.returncode == 130 and err.endswith("mjteleop: interrupted\n"), (outcomes, err)
            assert unchanged or _exported(path), outcomes
            assert "Traceback" not in err and "KeyboardInterrupt" not in err
    print(outcomes)
    assert any(o[2] == "unchanged" for o in outcomes)


def test_ctrl_c_in_a_terminal_reaches_the_workers_too_and_stays_one_line(copy):
    """A terminal sends SIGINT to the whole process group: with --workers 2 the workers leave it to
    the main process (no traceback of theirs), which ends them and removes its scratch copy."""
    before = fingerprint(copy)
    proc = _export(copy, "--workers", "2")
    deadline = time.monotonic() + 120
    while len(_render_workers(proc.pid)) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(1.0)  # the workers import MuJoCo and start rendering
    os.killpg(proc.pid, signal.SIGINT)
    proc.wait(timeout=120)
    assert _no_processes_left(proc.pid)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and err.endswith("mjteleop: interrupted\n") and "Traceback" not in err, err
    assert fingerprint(copy) == before and _left_behind(copy) == []


def _render_workers(group: int) -> list[int]:
    workers = []
    for pid in _living(group):
        try:
            command = Path(f"/proc/{pid}/cmdline").read_bytes()
        except OSError:
            continue
        if b"spawn_main" in command and b"resource_tracker" not in command:
            workers.append(pid)
    return workers


def test_a_killed_render_worker_is_one_line_and_the_file_is_unchanged(copy):
    """--workers 2 and one worker SIGKILLed: BrokenProcessPool becomes one line naming the demo, exit 2."""
    before = fingerprint(copy)
    proc = _export(copy, "--workers", "2")
    deadline = time.monotonic() + 120
    while not _render_workers(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    workers = _render_workers(proc.pid)
    assert workers, "no render worker started"
    os.kill(workers[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=300)
    print(err.splitlines()[-1])
    assert proc.returncode == 2 and "Traceback" not in err
    last = err.splitlines()[-1]
    assert last.startswith(f"mjteleop: error: {copy}: data/demo_") and "a render worker process died while rendering it" in last
    assert last.endswith("; the file is unchanged")
    assert err.count("mjteleop: error") == 1 and err.replace("\r", "\n").count("\n") <= 10  # the line, and the progress bar
    assert fingerprint(copy) == before and _left_behind(copy) == []
    assert _no_processes_left(proc.pid)


@pytest.fixture
def small_disk(tmp_path):
    """A real 24 MB tmpfs (CI runs as root; failing to mount fails the test)."""
    with tmpfs(tmp_path / "disk", 24) as mount:
        yield mount


def _fill(folder: Path, leave: int) -> None:
    """Take all but ``leave`` bytes of the disk, as another program would; the export may reserve space meanwhile,
    so a request for what was free a moment ago is retried with what is free now."""
    with open(folder / "ballast", "ab") as f:
        for _ in range(100):
            free = shutil.disk_usage(folder).free
            if free <= leave:
                return
            try:
                os.posix_fallocate(f.fileno(), os.fstat(f.fileno()).st_size, free - leave)
                return
            except OSError as exc:
                if exc.errno != errno.ENOSPC:
                    raise


@pytest.mark.parametrize("room", ["none", "the copy only"])
def test_a_full_disk_is_one_line_and_the_file_is_unchanged(low_dim, small_disk, room):
    path = small_disk / "demos.hdf5"
    shutil.copyfile(low_dim, path)
    size = path.stat().st_size
    _fill(small_disk, leave=size // 2 if room == "none" else size + 2 * 2**20)
    before = fingerprint(path)
    done = cli("export-images", str(path), "--cameras", "agentview,robot0_eye_in_hand", "--image-size", "84")
    print(done.stderr.splitlines()[-1:])
    assert done.returncode == 2 and "Traceback" not in done.stderr
    last = done.stderr.splitlines()[-1]
    assert last.startswith(f"mjteleop: error: {path}: disk full") and last.endswith("; the file is unchanged")
    assert fingerprint(path) == before
    assert _left_behind(path) == ["ballast"]


def test_a_disk_filled_by_another_program_during_the_export_ends_whole_or_unchanged(low_dim, small_disk, tmp_path):
    """Another program fills the disk once the export has checked the file and starts rendering
    (its progress bar shows): the export completes (its space was reserved before libhdf5 writes)
    or is refused in one line with the file unchanged, never a crash or a half-exported file."""
    path = small_disk / "demos.hdf5"
    shutil.copyfile(low_dim, path)
    before = fingerprint(path)
    log = tmp_path / "stderr.txt"
    with open(log, "w") as stderr:
        proc = subprocess.Popen([sys.executable, "-m", "mjteleop", "export-images", str(path), *EXPORT],
                                stdout=subprocess.DEVNULL, stderr=stderr, env={**os.environ, "MUJOCO_GL": "egl"})
        deadline = time.monotonic() + 120
        while "0/2" not in log.read_text() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        _fill(small_disk, leave=0)
        proc.wait(timeout=300)
    err = log.read_text()
    print(proc.returncode, err.splitlines()[-1:])
    assert proc.returncode in (0, 2) and "Traceback" not in err, err
    if proc.returncode == 0:
        (small_disk / "ballast").unlink()
        assert _exported(path) and _left_behind(path) == []
    else:
        assert "disk full" in err.splitlines()[-1] and fingerprint(path) == before
        assert _left_behind(path) == ["ballast"]


def test_a_reader_holding_the_file_keeps_its_version_while_the_export_lands(copy):
    """On POSIX the new version is renamed over the file: no BlockingIOError, and a reader that has
    the file open reads the old version, whole, until it closes it."""
    with h5py.File(copy, "r") as reader:
        done = cli("export-images", str(copy), *EXPORT)
        assert done.returncode == 0, done.stderr
        assert "agentview_image" not in reader["data/demo_1/obs"]
        assert reader["data/demo_2/actions"][()].shape[0] == reader["data/demo_2"].attrs["num_samples"]
    assert _exported(copy) and _left_behind(copy) == []


def test_a_read_only_file_or_mount_is_refused_in_one_line(copy, tmp_path):
    copy.chmod(0o444)
    before = fingerprint(copy)
    done = cli("export-images", str(copy), *EXPORT)
    assert done.returncode == 2 and done.stderr == f"mjteleop: error: {copy}: is read-only (mode 444); make it writable or choose another file\n"
    assert fingerprint(copy) == before and _left_behind(copy) == []
    mount = tmp_path / "ro"
    mount.mkdir()
    assert subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8m", "tmpfs", str(mount)]).returncode == 0, "cannot mount"
    try:
        shutil.copyfile(copy, mount / "demos.hdf5")
        assert subprocess.run(["mount", "-o", "remount,ro", str(mount)]).returncode == 0
        before = fingerprint(mount / "demos.hdf5")
        done = cli("export-images", str(mount / "demos.hdf5"), *EXPORT)
        assert done.returncode == 2 and done.stderr.count("\n") == 1 and "Read-only file system" in done.stderr, done.stderr
        assert fingerprint(mount / "demos.hdf5") == before
    finally:
        subprocess.run(["umount", str(mount)], check=True)


def test_export_during_a_recording_session_loses_nothing(copy):
    """The session holds the writer lock: export-images is refused in one line, and every episode the
    session appends lands; then export-images adds images to all of them."""
    session = _start(*RECORD[:-1], "20", "--episodes", "10", "--seed", "7", "--out", str(copy))  # real time: 16 s or more
    lock = copy.parent / ".demos.hdf5.lock"
    deadline = time.monotonic() + 120
    while not lock.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    done = cli("export-images", str(copy), *EXPORT)
    running = session.poll() is None
    out, err = session.communicate(timeout=600)
    assert session.returncode == 0, err
    assert running, "the session ended before the export was tried (make it longer)"
    assert done.returncode == 2 and done.stderr == f"mjteleop: error: {copy}: another process is writing this file\n"
    assert "10 episodes written" in out
    with h5py.File(copy, "r") as f:
        assert len(f["data"]) == 12
    done = cli("export-images", str(copy), *EXPORT, timeout=600)
    assert done.returncode == 0, done.stderr
    assert _exported(copy) and _left_behind(copy) == []


def test_a_session_started_during_an_export_is_refused_and_the_export_lands(copy):
    """The export holds the writer lock from before it reads the file until its version landed
    (two 84 px cameras and the 32 px agentview check below: a longer export, still whole)."""
    export = _start("export-images", str(copy), "--cameras", "robot0_eye_in_hand,agentview", "--image-size", "84")
    lock = copy.parent / ".demos.hdf5.lock"
    deadline = time.monotonic() + 120
    while not lock.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    done = cli(*RECORD, "--episodes", "1", "--out", str(copy))
    running = export.poll() is None
    _, err = export.communicate(timeout=300)
    assert export.returncode == 0, err
    assert running, "the export ended before the session was tried"
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "another process is writing this file" in done.stderr
    assert main(["info", str(copy), "--check"]) == 0 and _left_behind(copy) == []
    with h5py.File(copy, "r") as f:
        assert json.loads(f["data"].attrs["env_args"])["env_kwargs"]["camera_names"] == ["robot0_eye_in_hand", "agentview"]
        for name in f["data"]:
            assert f["data"][name]["next_obs/agentview_image"].shape[1:] == (84, 84, 3)


def test_on_windows_a_reader_holding_the_file_refuses_the_export_in_one_line(copy, monkeypatch, capsys):
    """Windows refuses to replace a file another program has open (emulated at os.replace, with a
    real reader process, as tests/test_data_windows.py does): one line, the file unchanged, no scratch copy."""
    from test_data_windows import Holder

    from mjteleop.data import atomic

    real = os.replace

    def replace(source, target):
        if atomic.FileSystem().held(Path(target)):
            raise PermissionError(13, "Access is denied", str(target))
        real(source, target)

    monkeypatch.setattr(os, "replace", replace)
    monkeypatch.setattr(atomic, "native_file_system", atomic.WindowsFileSystem)
    before = fingerprint(copy)
    holder = Holder(copy, copy.parent / "stop")
    try:
        assert main(["export-images", str(copy), *EXPORT]) == 2
    finally:
        assert holder.release() == holder.opened == "data,mask"
    err = capsys.readouterr().err.splitlines()[-1]
    assert err == f"mjteleop: error: {copy}: another program has it open; close it and export again; the file is unchanged"
    assert fingerprint(copy) == before and _left_behind(copy) == ["stop"]
