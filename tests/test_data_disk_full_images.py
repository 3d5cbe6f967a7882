"""A disk that another program fills during a camera recording: one line, nothing left behind, no segfault.

Where it crashed: the episode's space was reserved from the arrays' bytes, but fletcher32 makes
every dataset chunked and a partial chunk takes a whole one (30 frames of an 84 px image store
42% more than their bytes), so HDF5 wrote past the reservation; when another program had taken
the rest of the disk that write failed inside libhdf5 (h5py's ObjectID dealloc, then H5Ldelete
in update_index) and the process died of SIGSEGV with .lock and .scratch left behind. The worst
moment is simulated exactly: a real `mjteleop` process on a real tmpfs whose free space another
file takes right after each of mjteleop's reservations.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import h5py
import numpy as np
import pytest

from data_files import record, tmpfs
from mjteleop.data.layout import DATA, stored_bytes, write_demo


@pytest.fixture
def disk(tmp_path):
    """A real 160 MB tmpfs (room for the free-space check of an 84 px camera episode; CI runs as root)."""
    with tmpfs(tmp_path / "disk", 160) as mount:
        yield mount

FILL_AFTER_RESERVE = textwrap.dedent("""
    import os, shutil, sys
    from mjteleop.data import atomic
    reserve = atomic.FileSystem.reserve
    def reserve_then_taken(self, path, size, name):
        reserve(self, path, size, name)
        with open(path.parent / "ballast", "ab") as other:  # another program takes what is left
            free = shutil.disk_usage(path.parent).free
            if free:
                try:
                    os.posix_fallocate(other.fileno(), os.fstat(other.fileno()).st_size, free)
                except OSError:
                    pass
    atomic.FileSystem.reserve = reserve_then_taken
    from mjteleop.cli import main
    sys.exit(main(sys.argv[1:]))
""")


@pytest.mark.parametrize("extra", [
    ["--cameras", "agentview"],
    ["--cameras", "agentview,robot0_eye_in_hand", "--image-size", "64"],
    ["--cameras", "agentview", "--image-size", "64", "--keep-failed", "--pos-sensitivity", "0"],  # 1000 steps
], ids=["84px", "2 cameras 64px", "1000 steps"])
def test_the_disk_taken_right_after_each_reservation_ends_in_one_line(extra, disk):
    path = disk / "demos.hdf5"
    proc = subprocess.run([sys.executable, "-X", "faulthandler", "-c", FILL_AFTER_RESERVE, "lift", "--device", "scripted",
                           "--render", "none", "--max-fr", "0", "--episodes", "5", "--out", str(path), *extra],
                          capture_output=True, text=True, timeout=600, env={**os.environ, "MUJOCO_GL": "egl"})
    print(f"exit {proc.returncode}: {proc.stderr.strip()[-400:]}")
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert proc.stderr.count("\n") == 1 and "disk full" in proc.stderr and "Traceback" not in proc.stderr
    assert "the file holds 1 episodes, all intact" in proc.stderr  # the first fits its reservation; the next is refused
    assert sorted(os.listdir(disk)) == ["ballast", "demos.hdf5"]  # no .lock, no .scratch
    (disk / "ballast").unlink()
    with h5py.File(path, "r") as f:
        assert sorted(f[DATA]) == ["demo_1"]


@pytest.mark.parametrize("steps", [1, 2, 30, 31, 257, 1000])
@pytest.mark.parametrize("size", [64, 84, 128])
def test_what_an_episode_adds_to_the_file_is_at_most_what_is_reserved(steps, size, tmp_path):
    """stored_bytes bounds HDF5's allocation for image and low-dim datasets of any length."""
    path = tmp_path / "growth.hdf5"
    assert record(path, episodes=1) == 0
    rng = np.random.default_rng(steps)
    arrays = {"states": rng.normal(size=(steps, 72)), "actions": rng.normal(size=(steps, 7)),
              "physics_state": rng.normal(size=(steps, 80)), "dones": np.zeros(steps, np.int64)}
    obs = {"agentview_image": rng.integers(0, 255, (steps, size, size, 3), np.uint8), "robot0_eef_pos": rng.normal(size=(steps, 3))}
    before = os.path.getsize(path)
    with h5py.File(path, "a") as f:
        write_demo(f, "demo_2", arrays, obs, obs, {"num_samples": steps})
    grown = os.path.getsize(path) - before
    reserved = sum(stored_bytes(a) for a in (*arrays.values(), *obs.values(), *obs.values()))
    raw = sum(a.nbytes for a in (*arrays.values(), *obs.values(), *obs.values()))
    print(f"{steps} steps at {size} px: the file grew {grown} bytes, the arrays hold {raw}, reserved {reserved}")
    assert grown <= reserved
