"""Exports a demonstration file as a LeRobotDataset v3.0, written by LeRobot's own dataset writer.

Each demo becomes one episode with one frame per control step: ``observation.state`` (the recorded
low-dim observations concatenated in :data:`STATE_KEYS` order), ``action`` (the 7-vector as
recorded), ``next.reward``, ``next.done``, the task's instruction and one video (or image) stream
per camera. States and actions keep their float64 values, so they round-trip bit for bit. Camera
frames come from the file when it holds them at the requested size and are otherwise rendered
from the recorded physics states exactly as ``export-images`` does.
"""

from __future__ import annotations

import os
import sys
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from mjteleop.data.export_images import render_jobs, rendered
from mjteleop.data.images import OPENGL, UPRIGHT, image_key
from mjteleop.data.layout import DATA, IMAGE_SUFFIX, DataError, demo_names, image_convention, open_file, read_demo
from mjteleop.data.replay import controller_settings
from mjteleop.errors import MjteleopError
from mjteleop.tasks import TASKS

# observation.state, in this order; "object" is the task's object keys (cube_pos, ...) as robosuite concatenates them
STATE_KEYS = (
    "robot0_joint_pos",
    "robot0_joint_pos_cos",
    "robot0_joint_pos_sin",
    "robot0_joint_vel",
    "robot0_eef_pos",
    "robot0_eef_quat",
    "robot0_gripper_qpos",
    "robot0_gripper_qvel",
    "object",
)
COMPONENTS = {3: ("x", "y", "z"), 4: ("x", "y", "z", "w")}  # eef_pos, eef_quat (xyzw) and the object parts
ACTION_NAMES = ("dx", "dy", "dz", "drx", "dry", "drz", "gripper")
INSTRUCTIONS = {"lift": "lift the cube", "stack": "stack the red cube on the green cube"}
DEFAULT_IMAGE_SIZE = 84


class LeRobotMissingError(MjteleopError):
    """LeRobot is not installed."""


def _lerobot_dataset() -> Any:
    """LeRobot's LeRobotDataset class (imported only for this export: it brings torch)."""
    os.environ.setdefault("SVT_LOG", "1")  # the AV1 encoder's configuration banner: errors only
    try:
        with warnings.catch_warnings():  # torchvision without its compiled image extension: LeRobot never needs it
            warnings.filterwarnings("ignore", message="Failed to load image Python extension")
            from lerobot.datasets.lerobot_dataset import LeRobotDataset

            import av  # LeRobot's video encoder
            import datasets  # LeRobot's table writer
    except ImportError as exc:
        raise LeRobotMissingError(
            f"export-lerobot needs LeRobot ({exc.msg}): pip install 'mjteleop[lerobot]' (CPU-only setup: see README)"
        ) from None
    datasets.disable_progress_bars()  # one bar, over episodes
    av.logging.set_level(av.logging.ERROR)  # FFmpeg's notes on each mp4 it finishes
    return LeRobotDataset


@dataclass
class _Episode:
    """One demo's frames as LeRobot features."""

    state: np.ndarray  # (T, D) float64
    actions: np.ndarray  # (T, 7) float64
    rewards: np.ndarray  # (T,)
    dones: np.ndarray  # (T,)
    images: dict[str, np.ndarray]  # camera -> (T, H, W, 3) uint8


def _names(key: str, size: int, object_parts: Sequence[tuple[str, int]]) -> list[str]:
    """Per-element names of one observation key, e.g. robot0_eef_pos.x or object.cube_quat.w."""
    if key == "object" and sum(n for _, n in object_parts) == size:
        return [f"object.{part}.{c}" for part, n in object_parts for c in COMPONENTS.get(n, [str(i) for i in range(n)])]
    components = COMPONENTS.get(size) if key in ("robot0_eef_pos", "robot0_eef_quat") else None
    return [f"{key}.{c}" for c in (components or [str(i) for i in range(size)])]


def _state_layout(group: Any, where: str) -> list[tuple[str, int]]:
    """The STATE_KEYS the demo has, with their widths."""
    obs = group.get("obs")
    layout = [(key, int(np.prod(obs[key].shape[1:]))) for key in STATE_KEYS if obs is not None and key in obs]
    if not layout:
        raise DataError(f"{where} has no low-dim observations (obs/{STATE_KEYS[0]}, ...) to export")
    return layout


def _object_parts(group: Any, task: str) -> list[tuple[str, int]]:
    """The object keys "object" concatenates, in the task's order, with their widths."""
    obs = group["obs"]
    keys = TASKS[task].object_keys if task in TASKS else ()
    return [(key, int(np.prod(obs[key].shape[1:]))) for key in keys if key in obs]


def _has_images(group: Any, cameras: Sequence[str], size: int) -> bool:
    """Whether the demo holds images of every camera at ``size`` (else they are rendered)."""
    obs = group["obs"]
    return all(image_key(c) in obs and obs[image_key(c)].shape[1:] == (size, size, 3) for c in cameras)


def _read_episode(group: Any, layout: list[tuple[str, int]], cameras: Sequence[str], flipped: bool = False) -> _Episode:
    """The demo's arrays in LeRobot's shapes, with its recorded images of ``cameras`` when asked for
    (upright, as LeRobot's datasets are: ``flipped`` recorded images are turned back)."""
    obs = group["obs"]
    steps = group["actions"].shape[0]
    state = np.concatenate([obs[key][()].reshape(steps, -1) for key, _ in layout], axis=1)
    rewards = group["rewards"][()] if "rewards" in group else np.zeros(steps)
    if "dones" in group:
        dones = group["dones"][()].astype(bool)
    else:
        dones = np.zeros(steps, bool)
        dones[-1] = True
    images = {camera: obs[image_key(camera)][()] for camera in cameras}
    if flipped:
        images = {camera: frames[:, ::-1] for camera, frames in images.items()}
    return _Episode(state, group["actions"][()], rewards, dones, images)


def _recorded_cameras(path: Path) -> tuple[tuple[str, ...], int | None]:
    """Cameras whose images the file's first demo holds, and their size."""
    with open_file(path) as f:
        names = demo_names(f)
        obs = f[DATA][names[0]].get("obs") if names else None
        keys = [k for k in obs if k.endswith(IMAGE_SUFFIX) and obs[k].ndim == 4] if obs is not None else []
        return tuple(k[: -len(IMAGE_SUFFIX)] for k in keys), (int(obs[keys[0]].shape[1]) if keys else None)


def _episodes(path: Path, cameras: tuple[str, ...], size: int, workers: int, look: str | None = None,
              assets: Path | None = None) -> tuple[dict[str, Any], int, Iterator[_Episode]]:
    """Check the whole file first; returns (dataset description, episode count, the episodes in order, read lazily)."""
    with open_file(path) as f:
        names = demo_names(f)
        if not names:
            raise DataError(f"{path}: no demonstrations to export")
        first = f[DATA][names[0]]
        settings = controller_settings(f, read_demo(f, names[0]))
        layout = _state_layout(first, f"{path}: {DATA}/{names[0]}")
        task = str(settings.get("task"))
        parts = _object_parts(first, task)
        description = {
            "task": INSTRUCTIONS.get(task, task),
            "robot_type": str(settings["robot"]["name"]).lower(),
            "fps": int(round(float(settings["control_freq"]))),
            "state_names": [n for key, width in layout for n in _names(key, width, parts)],
            "image_shape": (size, size, 3),
        }
        for name in names[1:]:
            if _state_layout(f[DATA][name], f"{path}: {DATA}/{name}") != layout:
                raise DataError(f"{path}: {DATA}/{name} has other observation keys than {names[0]}")
        # a --look re-renders every demo; otherwise the file's own images are used where it has them
        to_render = [name for name in names if look is not None or not _has_images(f[DATA][name], cameras, size)]
        jobs = render_jobs(f, to_render, cameras, size, UPRIGHT, look, assets)
        flipped = image_convention(f) == OPENGL

    def ordered() -> Iterator[_Episode]:
        frames = rendered(jobs, workers)
        with open_file(path) as f:
            for name in names:
                if name in to_render:
                    episode = _read_episode(f[DATA][name], layout, ())
                    episode.images = {camera: images[:-1] for camera, images in next(frames).items()}  # before actions[i]
                else:
                    episode = _read_episode(f[DATA][name], layout, cameras, flipped)
                yield episode

    return description, len(names), ordered()


def features(description: dict[str, Any], cameras: Sequence[str], video: bool) -> dict[str, dict[str, Any]]:
    """LeRobot's feature specification of an export."""
    spec: dict[str, dict[str, Any]] = {
        "observation.state": {"dtype": "float64", "shape": (len(description["state_names"]),), "names": description["state_names"]},
        "action": {"dtype": "float64", "shape": (len(ACTION_NAMES),), "names": list(ACTION_NAMES)},
        "next.reward": {"dtype": "float32", "shape": (1,), "names": None},
        "next.done": {"dtype": "bool", "shape": (1,), "names": None},
    }
    for camera in cameras:
        spec[f"observation.images.{camera}"] = {
            "dtype": "video" if video else "image",
            "shape": description["image_shape"],
            "names": ["height", "width", "channels"],
        }
    return spec


def export_lerobot(
    path: str | Path,
    out_dir: str | Path,
    repo_id: str | None = None,
    cameras: Sequence[str] | None = None,
    size: int | None = None,
    video: bool = True,
    workers: int = 1,
    progress: bool = True,
    look: str | None = None,
    assets: Path | None = None,
) -> tuple[int, int]:
    """Write every demo of ``path`` as an episode of a new LeRobotDataset in ``out_dir``; returns (episodes, frames).

    ``look`` (:mod:`mjteleop.sim.looks`) renders every camera stream anew in that look; None keeps the file's."""
    path, out_dir = Path(path), Path(out_dir)
    if out_dir.exists():
        raise DataError(f"{out_dir} already exists; LeRobot writes a dataset into a new folder")
    if workers < 1:
        raise DataError(f"--workers must be at least 1, not {workers}")
    recorded, recorded_size = _recorded_cameras(path)
    cameras = tuple(recorded if cameras is None else cameras)
    size = size or recorded_size or DEFAULT_IMAGE_SIZE
    description, count, episodes = _episodes(path, cameras, size, workers, look, assets)
    LeRobotDataset = _lerobot_dataset()
    dataset = LeRobotDataset.create(
        repo_id or f"mjteleop/{path.stem}",
        fps=description["fps"],
        features=features(description, cameras, video),
        root=out_dir,
        robot_type=description["robot_type"],
        use_videos=video,
        image_writer_threads=0 if video else 2 * workers,
        video_backend="pyav",  # decoding is the reader's choice; this only avoids probing for torchcodec
        streaming_encoding=video and bool(cameras),  # frames go straight into the encoder, no PNG files
    )
    frames = 0
    try:
        with warnings.catch_warnings(), tqdm(total=count, desc="export-lerobot", unit="episode", file=sys.stderr,
                                             disable=not progress) as bar:
            # LeRobot's statistics histogram next.done as uint8, and numpy says so for every episode
            warnings.filterwarnings("ignore", message="Converting input from bool", category=RuntimeWarning)
            for episode in episodes:
                for i in range(len(episode.actions)):
                    frame = {
                        "observation.state": episode.state[i],
                        "action": episode.actions[i],
                        "next.reward": np.array([episode.rewards[i]], np.float32),
                        "next.done": np.array([episode.dones[i]], bool),
                        "task": description["task"],
                    }
                    for camera in cameras:
                        frame[f"observation.images.{camera}"] = episode.images[camera][i]
                    dataset.add_frame(frame)
                dataset.save_episode()
                frames += len(episode.actions)
                bar.update()
    finally:
        dataset.finalize()
    return count, frames
