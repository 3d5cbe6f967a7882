"""Run in the LeRobot side environment: load an exported dataset with LeRobot and save what it holds.

``python lerobot_load.py REPO_ID ROOT OUT.npz CAMERA`` loads ``LeRobotDataset(REPO_ID, root=ROOT)`` and saves
its counts, its frame columns and, per episode, the first and last video frames of CAMERA. LeRobot's own
frame decoding needs torchcodec (its "pyav" backend calls torchvision.io.VideoReader, which torchvision 0.28
no longer has), so the frames are decoded with PyAV, the library LeRobot encoded them with, at the timestamps
LeRobot's episode metadata gives.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import av
import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset


def decoded(video: Path) -> tuple[np.ndarray, np.ndarray]:
    """Every frame of a video as (times in s, frames (N, H, W, 3) uint8)."""
    times, frames = [], []
    with av.open(str(video)) as container:
        stream = container.streams.video[0]
        for frame in container.decode(stream):
            times.append(float(frame.pts * stream.time_base))
            frames.append(frame.to_ndarray(format="rgb24"))
    return np.array(times), np.stack(frames)


COLUMNS = {"state": "observation.state", "action": "action", "reward": "next.reward", "done": "next.done",
           "episode_index": "episode_index", "frame_index": "frame_index", "timestamp": "timestamp"}


def column(table, key: str) -> np.ndarray:
    """One column of an arrow table as a numpy array of its stored dtype, (N,) or (N, D)."""
    values = table.column(key).combine_chunks()
    if hasattr(values, "flatten") and hasattr(values.type, "list_size"):
        return values.flatten().to_numpy(zero_copy_only=False).reshape(len(values), values.type.list_size)
    return values.to_numpy(zero_copy_only=False)


def main(repo_id: str, root: str, out: str, camera: str) -> None:
    dataset = LeRobotDataset(repo_id, root=root)
    meta = dataset.meta
    table = dataset.hf_dataset.with_format("arrow")[:]  # the stored values (item access gives float32 tensors)
    key = f"observation.images.{camera}"
    tolerance = dataset.tolerance_s
    first_last, videos = [], {}
    for episode in range(dataset.num_episodes):
        row = meta.episodes[episode]
        video = Path(root) / meta.get_video_file_path(episode, key)
        if video not in videos:
            videos[video] = decoded(video)
        times, frames = videos[video]
        start = row[f"videos/{key}/from_timestamp"]
        for index in (0, row["length"] - 1):
            wanted = start + index / dataset.fps
            nearest = int(np.argmin(np.abs(times - wanted)))
            if abs(times[nearest] - wanted) > tolerance:
                raise SystemExit(f"episode {episode}: no frame at {wanted} s (nearest {times[nearest]} s)")
            first_last.append(frames[nearest])
    np.savez(
        out,
        num_episodes=dataset.num_episodes,
        num_frames=dataset.num_frames,
        lengths=np.array([meta.episodes[e]["length"] for e in range(dataset.num_episodes)]),
        **{name: column(table, key) for name, key in COLUMNS.items()},
        tasks=np.array([meta.tasks.index[i] for i in range(len(meta.tasks))]),
        first_last=np.stack(first_last),
        info=json.dumps(meta.info),
    )


if __name__ == "__main__":
    main(*sys.argv[1:])
