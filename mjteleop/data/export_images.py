"""Adds camera observations to an existing demonstration file by replaying its states offscreen.

Every demo is checked first (model compiles, cameras exist, controller settings present), so a
bad file is never touched. Demos are then rendered in worker processes: each sets the recorded
physics state of every step, renders it, and steps the recorded action to reach the state after
the last one (the final ``next_obs``). The main process alone writes, one demo at a time.
"""

from __future__ import annotations

import json
import multiprocessing
import sys
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import mujoco
import numpy as np
from tqdm import tqdm

from mjteleop.data.images import CameraError, CameraRenderer, check_cameras, check_convention, image_key
from mjteleop.data.layout import (
    DATA,
    IMAGE_CONVENTION_ATTR,
    SETTINGS_ATTR,
    DataError,
    attr_text,
    demo_names,
    image_convention,
    open_file,
    read_demo,
    read_json_attr,
    read_settings,
)
from mjteleop.data.recorder import camera_kwargs
from mjteleop.data.replay import controller_settings, rebuild_env
from mjteleop.errors import MjteleopError
from mjteleop.sim.looks import LookTwin, check_look, look_of
from mjteleop.sim.scene import Scene


@dataclass
class RenderJob:
    """Everything a worker needs to render one demo (workers never open the file)."""

    where: str
    model_file: str
    settings: dict[str, Any]
    task_params: dict[str, Any]
    physics_state: np.ndarray
    state_flags: int
    actions: np.ndarray
    cameras: tuple[str, ...]
    size: int
    convention: str
    twin: tuple[str, str, Path | None] | None = None  # (scene, look, assets): render in another look (LookTwin)


def render_frames(job: RenderJob) -> dict[str, np.ndarray]:
    """Frames (T + 1, H, W, 3) per camera: frame i before actions[i], frame T after the last."""
    env = rebuild_env(job.settings, Scene.from_xml(job.model_file), job.where)
    env.reset_to(job.task_params)
    model, data = env.model, env.data
    twin = LookTwin(model, *job.twin) if job.twin is not None else None
    shown = (lambda d: twin.pose(d)) if twin is not None else (lambda d: d)
    renderer = CameraRenderer(model if twin is None else twin.model, job.cameras, job.size, job.size,
                              convention=job.convention)
    steps = len(job.actions)
    frames = {camera: np.zeros((steps + 1, job.size, job.size, 3), np.uint8) for camera in job.cameras}
    try:
        for i in range(steps):
            mujoco.mj_setState(model, data, job.physics_state[i], job.state_flags)
            mujoco.mj_forward(model, data)
            renderer.render(shown(data), [frames[camera][i] for camera in job.cameras])
            env.step(job.actions[i])
        mujoco.mj_forward(model, data)  # as the recorder does before it renders
        renderer.render(shown(data), [frames[camera][steps] for camera in job.cameras])
    finally:
        renderer.close()
    return frames


def render_jobs(f: h5py.File, names: Sequence[str], cameras: tuple[str, ...], size: int,
                convention: str, look: str | None = None, assets: Path | None = None) -> list[RenderJob]:
    """Check that every demo of ``names`` can be re-rendered (in ``look``, None: the file's) and prepare one job per demo."""
    path = f.filename
    jobs = []
    if look is not None:
        check_look(look)
    for name in names:
        demo = read_demo(f, name)
        where = f"{path}: {DATA}/{name}"
        settings = controller_settings(f, demo)
        if demo.physics_state is None:
            raise DataError(f"{where} has no physics_state to replay")
        try:
            check_cameras(demo.scene.model, cameras, size, size)
        except CameraError as exc:
            raise DataError(f"{where}: {exc}") from exc
        env = rebuild_env(settings, demo.scene, where)  # fails here, not halfway through the export
        twin = None
        if look is not None and look != look_of(demo.scene.model):
            twin = (env.task.scene, look, assets)
            try:
                check_cameras(LookTwin(demo.scene.model, *twin).model, cameras, size, size)
            except MjteleopError as exc:
                raise DataError(f"{where}: {exc}") from exc
        jobs.append(RenderJob(where, demo.model_file, settings, demo.task_params or {}, demo.physics_state,
                              demo.state_flags, demo.actions, cameras, size, convention, twin))
    return jobs


def rendered(jobs: Sequence[RenderJob], workers: int) -> Iterator[dict[str, np.ndarray]]:
    """The frames of each job, in the jobs' order, rendered by ``workers`` (>= 1) fresh processes."""
    if not jobs:
        return
    context = multiprocessing.get_context("spawn")  # fresh workers: no inherited OpenGL or HDF5 state
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=context) as pool:
        futures = [pool.submit(render_frames, job) for job in jobs]
        try:
            for future in futures:
                yield future.result()
        finally:
            for future in futures:
                future.cancel()


def _prepare(path: Path, cameras: tuple[str, ...], size: int, convention: str | None, look: str | None,
             assets: Path | None) -> tuple[list[RenderJob], list[str], dict[str, Any], str]:
    """Check the whole file and prepare one job per demo; returns (jobs, names, new env_args, image convention)."""
    with open_file(path) as f:
        names = demo_names(f)
        if not names:
            raise DataError(f"{path}: no demonstrations to add images to")
        env_args = read_json_attr(f, "env_args")
        kwargs = env_args.setdefault("env_kwargs", {})
        before = kwargs.get("camera_names", [])
        kept = [c for c in before if c not in cameras]
        if kept and kwargs.get("camera_heights") != size:
            raise DataError(
                f"{path} already has {kwargs.get('camera_heights')} px images of {', '.join(kept)}; "
                f"export at --image-size {kwargs.get('camera_heights')} or include those cameras"
            )
        stored = image_convention(f)
        convention = check_convention(convention or stored)
        if kept and convention != stored:
            raise DataError(
                f"{path} already has {stored} images of {', '.join(kept)}; "
                f"export with --image-convention {stored} or include those cameras"
            )
        settings = read_settings(f) or {}
        if look is not None and kept and look != settings.get("look"):
            raise DataError(f"{path} has {settings.get('look', 'older')}-look images of {', '.join(kept)}; "
                            f"export --look {look} with those cameras too")
        kwargs.update(camera_kwargs([*kept, *cameras], size))
        jobs = render_jobs(f, names, cameras, size, convention, look, assets)
    return jobs, names, env_args, convention


def _write(path: Path, name: str, frames: dict[str, np.ndarray], env_args: dict[str, Any], convention: str,
           look: str | None) -> None:
    """Replace the demo's image observations (and the file's camera settings) in one short open."""
    with h5py.File(path, "a") as f:
        group = f[DATA][name]
        for camera, images in frames.items():
            key = image_key(camera)
            for prefix, values in (("obs", images[:-1]), ("next_obs", images[1:])):
                sub = group.require_group(prefix)
                if key in sub:
                    del sub[key]
                sub.create_dataset(key, data=values)
        f[DATA].attrs["env_args"] = json.dumps(env_args)
        f[DATA].attrs[IMAGE_CONVENTION_ATTR] = convention
        if look is not None and SETTINGS_ATTR in f[DATA].attrs:  # say which look made the images
            settings = json.loads(attr_text(f[DATA].attrs[SETTINGS_ATTR]))
            f[DATA].attrs[SETTINGS_ATTR] = json.dumps({**settings, "look": look})


def export_images(path: str | Path, cameras: Sequence[str], size: int, workers: int = 1, progress: bool = True,
                  convention: str | None = None, look: str | None = None, assets: Path | None = None) -> int:
    """Add ``obs/<camera>_image`` and ``next_obs/<camera>_image`` to every demo; returns demos done.

    ``convention`` is "upright" or robosuite's flipped "opengl"; None keeps the file's own. ``look``
    (:mod:`mjteleop.sim.looks`) renders the states in that look; None in the file's own (its model_file).
    """
    path = Path(path)
    if workers < 1:
        raise DataError(f"--workers must be at least 1, not {workers}")
    jobs, names, env_args, convention = _prepare(path, tuple(cameras), size, convention, look, assets)
    with tqdm(total=len(jobs), desc="export-images", unit="demo", file=sys.stderr, disable=not progress) as bar:
        for name, frames in zip(names, rendered(jobs, workers), strict=True):
            _write(path, name, frames, env_args, convention, look)
            bar.update()
    return len(jobs)
