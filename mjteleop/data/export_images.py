"""Adds camera observations to an existing demonstration file by replaying its states offscreen.

Like an append, under the file's writer lock (a recording session on the same file and a second
export are refused in one line) and atomically: every demo is checked first (model compiles,
cameras exist, controller settings present), then rendered in worker processes (each sets the
recorded physics state of every step, renders it, and steps the recorded action to reach the
state after the last one, the final ``next_obs``) while the main process writes the images into a
scratch copy of the file. The copy is checked and renamed over the file only when every demo has
them: interrupted (Ctrl+C, SIGTERM, a killed process), failed (full disk, a render worker that
died) or refused, the file is the one it was, byte for byte; readers keep the version they opened.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import mujoco
import numpy as np
from tqdm import tqdm

from mjteleop.data.atomic import AtomicFile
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
from mjteleop.data.recorder import EPISODE_OVERHEAD, _check_writable, camera_kwargs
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


def _worker_start(parent: int) -> None:
    """In each render worker: Ctrl+C is the main process's (``parent``) to handle, and a worker
    whose main process died (SIGKILL) exits instead of rendering for nobody."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="mjteleop-parent-watch", daemon=True).start()


@contextlib.contextmanager
def _ctrl_c_blocked() -> Iterator[None]:
    """SIGINT blocked in this thread meanwhile: processes started inside inherit the mask from their first
    instruction (a handler set later would miss a Ctrl+C that reaches the whole process group during their
    start-up); one arriving here is delivered once it is unblocked."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "pthread_sigmask"):
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def rendered(jobs: Sequence[RenderJob], workers: int) -> Iterator[dict[str, np.ndarray]]:
    """The frames of each job, in the jobs' order, rendered by ``workers`` (>= 1) fresh processes.

    Stopped early (an error, Ctrl+C, closing the iterator), the workers are ended at once rather
    than left to finish their demos; one that died is a :class:`DataError` naming its demo.
    """
    if not jobs:
        return
    context = multiprocessing.get_context("spawn")  # fresh workers: no inherited OpenGL or HDF5 state
    pool = ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=context, initializer=_worker_start,
                               initargs=(os.getpid(),))
    finished = False
    try:
        with _ctrl_c_blocked():  # workers start with it blocked: a Ctrl+C while one still imports is the main process's
            futures = [pool.submit(render_frames, job) for job in jobs]
        for job, future in zip(jobs, futures, strict=True):
            try:
                frames = future.result()
            except BrokenProcessPool as exc:
                raise DataError(f"{job.where}: a render worker process died while rendering it") from exc
            yield frames
        finished = True
    finally:
        if finished:
            pool.shutdown(wait=True)
        else:
            processes = list((getattr(pool, "_processes", None) or {}).values())  # no public way before Python 3.14
            pool.shutdown(wait=False, cancel_futures=True)
            for process in processes:
                process.terminate()
            for process in processes:
                process.join(timeout=10)


def _prepare(path: Path, cameras: tuple[str, ...], size: int, convention: str | None, look: str | None,
             assets: Path | None) -> tuple[list[RenderJob], list[str], dict[str, Any], str]:
    """Check the whole file and prepare one job per demo; returns (jobs, names, new env_args, image convention)."""
    with open_file(path) as f:
        names = demo_names(f)
        if not names:
            raise DataError(f"{path}: no demonstrations to add images to")
        env_args = read_json_attr(f, "env_args")
        kwargs = env_args.setdefault("env_kwargs", {}) if isinstance(env_args, dict) else None
        if not isinstance(kwargs, dict):
            raise DataError(f"{path}: {DATA} attribute env_args is not robomimic's (a JSON object with env_kwargs)")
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


def _write_images(f: h5py.File, names: Sequence[str], frames: Iterator[dict[str, np.ndarray]], env_args: dict[str, Any],
                  convention: str, look: str | None, bar: tqdm) -> None:
    """Replace every demo's image observations and the file's camera settings (in the scratch copy)."""
    for name, images_of in zip(names, frames, strict=True):
        group = f[DATA][name]
        for camera, images in images_of.items():
            key = image_key(camera)
            for prefix, values in (("obs", images[:-1]), ("next_obs", images[1:])):
                sub = group.require_group(prefix)
                if key in sub:
                    del sub[key]
                sub.create_dataset(key, data=values)
        bar.update()
    f[DATA].attrs["env_args"] = json.dumps(env_args)
    f[DATA].attrs[IMAGE_CONVENTION_ATTR] = convention
    if look is not None and SETTINGS_ATTR in f[DATA].attrs:  # say which look made the images
        settings = json.loads(attr_text(f[DATA].attrs[SETTINGS_ATTR]))
        f[DATA].attrs[SETTINGS_ATTR] = json.dumps({**settings, "look": look})


def _check_written(scratch: Path, path: Path, names: Sequence[str], cameras: tuple[str, ...], size: int) -> None:
    """The new version, before it replaces the file: every demo has every camera's images, and env_args names them."""
    with h5py.File(scratch, "r", locking=False) as f:
        demo_names(f)  # the whole structure, as any reader checks it
        wanted = read_json_attr(f, "env_args").get("env_kwargs", {}).get("camera_names", [])
        for name in names:
            group = f[DATA][name]
            steps = group["actions"].shape[0]
            for camera in wanted:
                for prefix in ("obs", "next_obs"):
                    dataset = group.get(f"{prefix}/{image_key(camera)}")
                    if not isinstance(dataset, h5py.Dataset) or dataset.shape[0] != steps or dataset.dtype != np.uint8:
                        raise DataError(f"{path}: {DATA}/{name}/{prefix}/{image_key(camera)} came out incomplete")
            for camera in cameras:
                if group[f"obs/{image_key(camera)}"].shape != (steps, size, size, 3):
                    raise DataError(f"{path}: {DATA}/{name} images of {camera} came out the wrong size")


@contextlib.contextmanager
def _terminate_interrupts() -> Iterator[None]:
    """SIGTERM ends an export like Ctrl+C (the scratch copy removed, the lock released, the file as
    it was); after the first, both are ignored until that cleanup is done."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: object) -> None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        raise KeyboardInterrupt

    previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def export_images(path: str | Path, cameras: Sequence[str], size: int, workers: int = 1, progress: bool = True,
                  convention: str | None = None, look: str | None = None, assets: Path | None = None) -> int:
    """Add ``obs/<camera>_image`` and ``next_obs/<camera>_image`` to every demo; returns demos done.

    ``convention`` is "upright" or robosuite's flipped "opengl"; None keeps the file's own. ``look``
    (:mod:`mjteleop.sim.looks`) renders the states in that look; None in the file's own (its model_file).
    The whole file changes at once or not at all.
    """
    path = Path(path)
    cameras = tuple(cameras)
    if workers < 1:
        raise DataError(f"--workers must be at least 1, not {workers}")
    with _terminate_interrupts():
        if path.is_dir() or not path.exists():
            open_file(path).close()  # its one line: no such file, a folder
        writer = AtomicFile(path)
        try:
            _check_writable(path)
            jobs, names, env_args, convention = _prepare(path, cameras, size, convention, look, assets)
            needed = sum(2 * len(job.actions) * size * size * 3 * len(cameras) for job in jobs) + EPISODE_OVERHEAD * len(jobs)
            with tqdm(total=len(jobs), desc="export-images", unit="demo", file=sys.stderr, disable=not progress) as bar, \
                    contextlib.closing(rendered(jobs, workers)) as frames:
                try:
                    writer.rewrite(lambda f: _write_images(f, names, frames, env_args, convention, look, bar), needed,
                                   check=lambda scratch: _check_written(scratch, path, names, cameras, size))
                except DataError as exc:  # a full disk, a render worker that died, a bad result: nothing landed
                    raise type(exc)(f"{exc}; the file is unchanged") from exc
        finally:
            for sig in (signal.SIGINT, signal.SIGTERM):  # the cleanup itself is not cut short
                if threading.current_thread() is threading.main_thread():
                    signal.signal(sig, signal.SIG_IGN)
            writer.close()
    return len(jobs)
