"""Run in the LeRobot side environment: load an exported dataset with LeRobot and save what it holds.

``python lerobot_load.py REPO_ID ROOT OUT.npz CAMERA`` loads ``LeRobotDataset(REPO_ID, root=ROOT)`` and saves its
counts, its stored frame columns and, through LeRobot's own item access (its "pyav" video decoder), the first and
last frame of every episode: CAMERA's decoded image and the action as LeRobot hands it to a policy.
"""

from __future__ import annotations

import json
import sys

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset

COLUMNS = {"state": "observation.state", "action": "action", "reward": "next.reward", "done": "next.done",
           "episode_index": "episode_index", "frame_index": "frame_index", "timestamp": "timestamp"}


def column(table, key: str) -> np.ndarray:
    """One column of an arrow table as a numpy array of its stored dtype, (N,) or (N, D)."""
    values = table.column(key).combine_chunks()
    if hasattr(values.type, "list_size"):
        return values.flatten().to_numpy(zero_copy_only=False).reshape(len(values), values.type.list_size)
    return values.to_numpy(zero_copy_only=False)


def main(repo_id: str, root: str, out: str, camera: str) -> None:
    dataset = LeRobotDataset(repo_id, root=root, video_backend="pyav")
    meta = dataset.meta
    table = dataset.hf_dataset.with_format("arrow")[:]  # the stored values (item access gives float32 tensors)
    ends = [(meta.episodes[e]["dataset_from_index"], meta.episodes[e]["dataset_to_index"] - 1)
            for e in range(dataset.num_episodes)]
    items = [dataset[i] for pair in ends for i in pair]
    images = [(item[f"observation.images.{camera}"].permute(1, 2, 0).numpy() * 255).round() for item in items]
    np.savez(
        out,
        num_episodes=dataset.num_episodes,
        num_frames=dataset.num_frames,
        lengths=np.array([meta.episodes[e]["length"] for e in range(dataset.num_episodes)]),
        **{name: column(table, key) for name, key in COLUMNS.items()},
        tasks=np.array([meta.tasks.index[i] for i in range(len(meta.tasks))]),
        first_last=np.stack(images).astype(np.uint8),
        first_last_index=np.array([i for pair in ends for i in pair]),
        first_last_action=np.stack([item["action"].numpy() for item in items]),
        first_last_task=np.array([item["task"] for item in items]),
        info=json.dumps(meta.info),
    )


if __name__ == "__main__":
    main(*sys.argv[1:])
