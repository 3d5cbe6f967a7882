"""Appending to a growing demonstration file: session start, per-episode append time, peak disk.

Run: MUJOCO_GL=egl python benchmarks/bench_append.py [--sizes 0.1,1,5] [--folder DIR]. For each size
it grows a file of real camera episodes (84 px agentview + eye-in-hand, copied inside HDF5 until
the size is reached), then times a real session appending scripted episodes to it:

- start: HDF5Recorder construction (lock, checks, free space; the scratch copy then runs in the
  background during the first episode), on the file as grown (every demo checked: the file was
  changed outside mjteleop) and on the file a session of mjteleop last wrote (only what changed);
- first append (waits for that copy if the episode was shorter), later appends (median);
- peak disk: the most the folder held while appending, over the final file size (sampled every 5 ms).
The files are deleted afterwards. Prints one table.
"""

from __future__ import annotations

import argparse
import io
import os
import statistics
import tempfile
import threading
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import h5py

from mjteleop.data.layout import DATA, demo_name, demo_names, update_index
from mjteleop.data.recorder import HDF5Recorder
from mjteleop.devices.scripted import ScriptedExpert
from mjteleop.env import TeleopEnv
from mjteleop.session import Session

CAMERAS = ("agentview", "robot0_eye_in_hand")
GB = 1e9


def folder_bytes(folder: Path) -> int:
    """Bytes the folder's files occupy on disk."""
    total = 0
    for entry in os.scandir(folder):
        try:
            total += entry.stat().st_blocks * 512
        except FileNotFoundError:
            pass
    return total


class PeakSampler(threading.Thread):
    """The largest folder_bytes seen while running."""

    def __init__(self, folder: Path) -> None:
        super().__init__(daemon=True)
        self.folder, self.peak, self.running = folder, 0, True

    def run(self) -> None:
        while self.running:
            self.peak = max(self.peak, folder_bytes(self.folder))
            time.sleep(0.005)

    def stop(self) -> int:
        self.running = False
        self.join()
        return self.peak


def record(path: Path, episodes: int, seed: int, overwrite: bool = False) -> tuple[float, list[float]]:
    """A real session appending ``episodes`` scripted camera episodes; returns (start s, append times s)."""
    env = TeleopEnv("lift")
    start = time.perf_counter()
    recorder = HDF5Recorder(path, env, device="scripted", overwrite=overwrite, cameras=CAMERAS, image_size=84)
    started = time.perf_counter() - start
    appends: list[float] = []
    end = recorder.end

    def timed_end(result):
        t = time.perf_counter()
        kept = end(result)
        appends.append(time.perf_counter() - t)
        return kept

    recorder.end = timed_end
    try:
        Session(env, ScriptedExpert("lift", seed=seed), max_fr=0, recorder=recorder, log=io.StringIO()).run(episodes, seed)
    finally:
        recorder.close()
    return started, appends


def grow(path: Path, size: float) -> None:
    """Copy the file's demos inside HDF5 (renumbered) until it holds ``size`` bytes."""
    with h5py.File(path, "a") as f:
        data = f[DATA]
        originals = demo_names(f)
        index, added = len(originals), 0
        while path.stat().st_size < size:
            for name in originals:
                index += 1
                f.copy(data[name], data, name=demo_name(index))
                added += data[name]["actions"].shape[0]
            f.flush()
        update_index(f, added=added)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="0.1,1,5", help="file sizes in GB")
    parser.add_argument("--episodes", type=int, default=4, help="episodes appended per size")
    parser.add_argument("--folder", default=None, help="where the big files go (default: a temporary folder)")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(dir=args.folder) as tmp:
        folder = Path(tmp)
        for size in (float(s) for s in args.sizes.split(",")):
            path = folder / "big.hdf5"
            record(path, 4, seed=0, overwrite=True)
            grow(path, size * GB)
            before = path.stat().st_size
            os.sync()
            checked, _ = record(path, 1, seed=999)  # grown outside mjteleop: checked in full
            os.sync()
            sampler = PeakSampler(folder)
            sampler.start()
            started, appends = record(path, args.episodes, seed=1000)  # last written by mjteleop
            peak = sampler.stop()
            final = path.stat().st_size
            rows.append((before, checked, started, appends[0], statistics.median(appends[1:]), peak / final))
            path.unlink()
    print(f"{'file':>7}  {'start, full check s':>19}  {'start, own file s':>17}  {'1st append s':>12}  "
          f"{'later appends s':>15}  {'peak disk / final':>17}")
    for before, checked, started, first, later, ratio in rows:
        print(f"{before / GB:>5.2f}GB  {checked:>19.2f}  {started:>17.2f}  {first:>12.2f}  {later:>15.3f}  {ratio:>17.2f}")


if __name__ == "__main__":
    main()
