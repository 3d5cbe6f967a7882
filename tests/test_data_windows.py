"""The recorder's Windows path (issue 16), run on Linux: the filelock writer lock, WindowsFileSystem's
replace, and the deferral of an edit while a reader holds the file. Windows refuses to replace a
file another program has open; that one OS rule is emulated at os.replace with a real reader
process and the real HDF5 lock it holds. Also the no-hard-link (FAT) path."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest

from mjteleop.data.atomic import AtomicFile, FileSystem, WindowsFileSystem

HOLDER = textwrap.dedent("""
    import os, sys, time, h5py
    with h5py.File(sys.argv[1], "r") as f:
        print(",".join(sorted(f)), flush=True)
        while not os.path.exists(sys.argv[2]):
            time.sleep(0.02)
        print(",".join(sorted(f)), flush=True)  # the version it opened, unchanged
""")


class Holder:
    """A real process holding the file open with h5py (as a training script would)."""

    def __init__(self, path: Path, stop: Path) -> None:
        self.stop = stop
        stop.unlink(missing_ok=True)
        self.proc = subprocess.Popen([sys.executable, "-c", HOLDER, str(path), str(stop)], stdout=subprocess.PIPE, text=True)
        self.opened = self.proc.stdout.readline().strip()

    def release(self) -> str:
        self.stop.touch()
        out = self.proc.communicate(timeout=30)[0].strip()
        assert self.proc.returncode == 0
        return out


@pytest.fixture
def windows_replace(monkeypatch):
    """os.replace as Windows does it: PermissionError (WinError 5) while the target is open elsewhere."""
    real = os.replace

    def replace(source, target):
        if FileSystem().held(Path(target)):
            raise PermissionError(errno.EACCES, "Access is denied", str(target))
        real(source, target)

    monkeypatch.setattr(os, "replace", replace)


def _add(key: str):
    return lambda f: f.create_dataset(key, data=np.arange(1000.0))


def _keys(path: Path) -> list[str]:
    with h5py.File(path, "r") as f:
        return sorted(f)


def test_windows_path_defers_an_edit_while_a_reader_holds_the_file_and_lands_it_after(tmp_path, windows_replace):
    path, stop = tmp_path / "demos.hdf5", tmp_path / "stop"
    writer = AtomicFile(path, fs=WindowsFileSystem())
    writer.create(_add("d0"))
    writer.mirror()
    holder = Holder(path, stop)
    writer.apply(_add("d1"), size=8000)
    writer.apply(_add("d2"), size=8000)
    assert writer.ahead == 2 and _keys(path) == ["d0"]  # refused: the reader still sees its version
    assert holder.release() == "d0"
    writer.apply(_add("d3"), size=8000)
    assert writer.ahead == 0 and _keys(path) == ["d0", "d1", "d2", "d3"]
    # held at close: close retries until the reader lets go
    holder = Holder(path, stop)
    writer.apply(_add("d4"), size=8000)
    assert writer.ahead == 1
    releaser = subprocess.Popen([sys.executable, "-c", f"import time, pathlib; time.sleep(1); pathlib.Path({str(stop)!r}).touch()"])
    writer.close(wait=20)
    releaser.wait(timeout=30)
    assert holder.release() == "d0,d1,d2,d3"
    assert _keys(path) == ["d0", "d1", "d2", "d3", "d4"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demos.hdf5", "stop"]


def test_windows_path_edits_waiting_when_the_writer_dies_land_in_the_next_session(tmp_path, windows_replace):
    path, stop = tmp_path / "demos.hdf5", tmp_path / "stop"
    writer = AtomicFile(path, fs=WindowsFileSystem())
    writer.create(_add("d0"))
    holder = Holder(path, stop)
    writer.apply(_add("d1"), size=8000)
    assert writer.ahead == 1
    writer._lock.release()  # the process dies: the OS drops its lock, the scratch copy and marker stay
    assert holder.release() == "d0"
    second = AtomicFile(path, fs=WindowsFileSystem())
    assert _keys(path) == ["d0", "d1"]  # landed before anything else
    second.apply(_add("d2"), size=8000)
    second.close()
    assert _keys(path) == ["d0", "d1", "d2"]


def test_the_writer_lock_is_filelock_and_refuses_a_second_writer(tmp_path):
    import filelock

    first = AtomicFile(tmp_path / "x.hdf5", fs=WindowsFileSystem())
    assert isinstance(first._lock, filelock.BaseFileLock)
    script = f"from mjteleop.data.atomic import AtomicFile; AtomicFile({str(tmp_path / 'x.hdf5')!r})"
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1 and "another process is writing this file" in proc.stderr
    first.close()


def test_atomic_and_the_recorder_import_without_fcntl():
    """What Windows has: no fcntl module."""
    script = "import sys; sys.modules['fcntl'] = None; import mjteleop.data.atomic, mjteleop.data.recorder; print('ok')"
    proc = subprocess.run([sys.executable, "-W", "ignore", "-c", script], capture_output=True, text=True, timeout=120)
    assert proc.stdout.strip() == "ok", proc.stderr


class NoHardLinks(FileSystem):
    """A filesystem without hard links, as FAT on a USB stick (not mountable here: no vfat tools)."""

    def link(self, source: Path, target: Path) -> None:
        raise OSError(errno.EPERM, "Operation not permitted")


def test_without_hard_links_appends_reuse_the_previous_version_instead_of_copying(tmp_path):
    """The fallback moves the file aside for an instant; it copies the file once, not once per append."""
    path = tmp_path / "demos.hdf5"
    writer = AtomicFile(path, fs=NoHardLinks())
    writer.create(_add("d0"))
    for k in range(1, 6):
        writer.apply(_add(f"d{k}"), size=8000)
    assert writer.copies == 1
    writer.close()
    assert _keys(path) == [f"d{k}" for k in range(6)]
    # killed between moving the file aside and landing: the next writer moves it back
    os.replace(path, tmp_path / ".demos.hdf5.previous")
    AtomicFile(path, fs=NoHardLinks()).close()
    assert _keys(path) == [f"d{k}" for k in range(6)]


def test_a_held_previous_version_is_left_to_its_reader(tmp_path):
    """POSIX: the reader keeps its version; the writer copies afresh instead of reusing it."""
    path, stop = tmp_path / "demos.hdf5", tmp_path / "stop"
    writer = AtomicFile(path)
    writer.create(_add("d0"))
    writer.apply(_add("d1"), size=8000)
    assert writer.copies == 1
    holder = Holder(path, stop)
    writer.apply(_add("d2"), size=8000)
    writer.apply(_add("d3"), size=8000)
    assert writer.copies == 2  # one fresh copy, because the version the reader held was not reused
    assert holder.release() == "d0,d1"
    writer.close()
    assert _keys(path) == ["d0", "d1", "d2", "d3"]
