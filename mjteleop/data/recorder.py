"""Records a teleoperation session into a demonstration file, appending each kept episode safely."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import stat
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

import h5py
import mujoco
import numpy as np

from mjteleop.data.atomic import AtomicFile, DiskFullError
from mjteleop.data.check import file_problems, is_checked, mark_checked
from mjteleop.data.replay import gains_settings
from mjteleop.data.images import UPRIGHT, CameraRenderer, check_convention, image_key
from mjteleop.data.layout import (
    ACTION_DIM,
    DATA,
    STATE_FLAGS,
    DataError,
    Header,
    demo_index,
    demo_name,
    demo_names,
    open_file,
    package_version,
    stored_bytes,
    update_index,
    write_demo,
)
from mjteleop.env import TeleopEnv
from mjteleop.command import MAX_STEP_ROTATION, MAX_STEP_TRANSLATION
from mjteleop.robosuite import env_info as robosuite_env
from mjteleop.paths import refuse_special
from mjteleop.session import EpisodeResult
from mjteleop.sim.looks import look_of
from mjteleop.tasks import TASKS

if TYPE_CHECKING:
    from mjteleop.devices.takeover import Takeover

HELD_SIGNALS = (signal.SIGINT, signal.SIGTERM)  # delivered only after an append completes
EPISODE_OVERHEAD = 256 * 1024  # bytes of an appended episode beyond its arrays: attributes (model_file), HDF5 metadata


def _check_writable(path: Path) -> None:
    """Refuse a file nobody may write (its mode) before an episode is recorded into it."""
    mode = path.stat().st_mode
    if not mode & 0o222 or not os.access(path, os.W_OK):
        raise DataError(f"{path}: is read-only (mode {stat.S_IMODE(mode):o}); make it writable or choose another file")


def camera_kwargs(cameras: Sequence[str], size: int) -> dict[str, Any]:
    """robosuite's camera keyword arguments for ``env_args``."""
    kwargs: dict[str, Any] = {"has_renderer": False, "has_offscreen_renderer": bool(cameras), "use_camera_obs": bool(cameras)}
    if cameras:
        kwargs.update(camera_names=list(cameras), camera_heights=size, camera_widths=size, camera_depths=False)
    return kwargs


def make_header(env: TeleopEnv, cameras: Sequence[str] = (), image_size: int = 84,
                image_convention: str = UPRIGHT) -> Header:
    """What a file of ``env``'s demonstrations says about how they were made.

    ``env_info`` and ``env_args`` name robosuite's own environment and controller, so its playback
    and robomimic's rollouts rebuild them; mjteleop's own settings go to ``data.attrs["mjteleop"]``.
    """
    task = next(key for key, cls in TASKS.items() if type(env.task) is cls)
    control_freq = 1.0 / env.control_dt
    controller = _controller_settings(env)
    settings = {  # what replay needs to rebuild the same controller
        "task": task,
        "robot": asdict(env.robot),
        "control_freq": control_freq,
        "controller": controller,
        "ik_settings": asdict(env.ik.solver.settings),
        "leash": asdict(env.ik.target.leash),
        "gains": gains_settings(env.controller.gains),  # the torque PD (how it saturates, which driver runs it)
        "look": look_of(env.model),  # which look made the images (mjteleop.sim.looks)
    }
    env_args = robosuite_env.env_args(env.task.name, control_freq, env.task.horizon, camera_kwargs(cameras, image_size))
    return Header(env.task.name, robosuite_env.env_info(env.task.name), env_args, settings, package_version(),
                  check_convention(image_convention))


def _controller_settings(env: TeleopEnv) -> dict[str, Any]:
    """Which controller made the actions ("name": "ik" or "osc") and what its actions mean."""
    limits = {
        "input_max": 1,
        "input_min": -1,
        "output_max": [MAX_STEP_TRANSLATION] * 3 + [MAX_STEP_ROTATION] * 3,
        "output_min": [-MAX_STEP_TRANSLATION] * 3 + [-MAX_STEP_ROTATION] * 3,
    }
    if env.osc is None:  # mink differential IK toward a pose moved by OSC_POSE-style deltas
        return {"name": "ik", "type": "MJTELEOP_IK_DELTA", "control_delta": True, **limits}
    config = env.osc.config
    return {
        "name": "osc",
        "type": "OSC_POSE",  # robosuite 1.5.2's, re-implemented in mjteleop.osc
        "input_type": "delta",
        "input_ref_frame": "base",
        **limits,
        "kp": config.kp,
        "damping_ratio": config.damping_ratio,
        "impedance_mode": "fixed",
        "uncouple_pos_ori": config.uncouple_pos_ori,
        "nullspace_kp": config.nullspace_kp,
        "nullspace_qpos": env.osc.q0.tolist(),
        "gripper": {"type": "GRIP", "speed": config.gripper_speed},
    }


class _EpisodeBuffer:
    """Preallocated arrays for one episode of up to the task's horizon, filled in place each step."""

    def __init__(self, env: TeleopEnv, cameras: Sequence[str], image_size: int, convention: str = UPRIGHT) -> None:
        model, n = env.model, env.task.horizon
        self.nq = model.nq
        self.states = np.zeros((n, 1 + model.nq + model.nv))
        self.physics = np.zeros((n, mujoco.mj_stateSize(model, STATE_FLAGS)))
        self.actions = np.zeros((n, ACTION_DIM))
        self.rewards = np.zeros(n)
        self.success = np.zeros(n, dtype=bool)
        self.interventions = np.zeros(n, dtype=bool)  # the person drove this step instead of the policy
        self.obs = {key: np.zeros((n, *value.shape)) for key, value in env.obs.items()}
        self.next_obs = {key: np.zeros((n, *value.shape)) for key, value in env.obs.items()}
        self.camera = CameraRenderer(model, cameras, image_size, image_size, convention=convention) if cameras else None
        # frames[i] is the image before actions[i]; frames[i + 1] the one after it.
        self.frames = {image_key(c): np.zeros((n + 1, image_size, image_size, 3), np.uint8) for c in cameras}
        self.steps = 0

    @property
    def capacity_bytes(self) -> int:
        """What a full-horizon episode adds to the file, at most."""
        arrays = [self.states, self.physics, self.actions, self.rewards, self.success, *self.obs.values(), *self.next_obs.values()]
        frames = sum(stored_bytes(f[1:]) for f in self.frames.values())  # obs and next_obs: a horizon of frames each
        return sum(stored_bytes(a) for a in arrays) + 2 * frames + EPISODE_OVERHEAD

    @property
    def keys(self) -> list[str]:
        """Observation keys of every step, images included."""
        return [*self.obs, *self.frames]

    def begin(self, env: TeleopEnv) -> None:
        self.steps = 0
        self._capture(env, 0)
        self._render(env, 0)

    def restart(self, env: TeleopEnv, steps: int) -> None:
        """The episode went back to step ``steps`` (rewind): the observation there is the next row's."""
        self.steps = min(self.steps, steps)
        self._capture(env, self.steps)

    def _capture(self, env: TeleopEnv, row: int) -> None:
        """Copy the observation before ``actions[row]``, before any device or policy is handed it."""
        if row < len(self.actions):
            for key, buffer in self.obs.items():
                buffer[row] = env.obs[key]

    def record(self, env: TeleopEnv, action: np.ndarray, intervening: bool = False) -> None:
        i, data = self.steps, env.data
        self.interventions[i] = intervening
        state = self.states[i]
        state[0] = data.time
        state[1 : 1 + self.nq] = data.qpos
        state[1 + self.nq :] = data.qvel
        mujoco.mj_getState(env.model, data, self.physics[i], STATE_FLAGS)
        self.actions[i] = action

    def observe(self, env: TeleopEnv) -> None:
        i = self.steps
        for key, buffer in self.next_obs.items():
            buffer[i] = env.obs[key]
        self.rewards[i] = env.reward()
        self.success[i] = env.success()
        self.steps = i + 1
        self._capture(env, i + 1)
        self._render(env, i + 1)

    def _render(self, env: TeleopEnv, row: int) -> None:
        if self.camera is not None:
            # env.step ends with mj_kinematics: cameras and lights still sit where the last substep
            # began. mj_forward brings every derived quantity to the state (it changes no state, so
            # the simulation stays bit-exact) and the pixels match a replay of the recorded state.
            mujoco.mj_forward(env.model, env.data)
            self.camera.render(env.data, [frames[row] for frames in self.frames.values()])

    def arrays(self, interventions: bool = False) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], dict[str, np.ndarray]]:
        """The datasets, observations and next observations of the finished episode (with
        ``interventions`` for a policy's episode)."""
        t = self.steps
        dones = self.success[:t].astype(np.int64)
        dones[-1] = 1  # robomimic's done: the next state succeeds, or the trajectory ends
        arrays = {
            "states": self.states[:t],
            "actions": self.actions[:t],
            "physics_state": self.physics[:t],
            "rewards": self.rewards[:t],
            "dones": dones,
        }
        if interventions:
            arrays["interventions"] = self.interventions[:t]
        obs = {key: value[:t] for key, value in self.obs.items()}
        next_obs = {key: value[:t] for key, value in self.next_obs.items()}
        for key, frames in self.frames.items():
            obs[key], next_obs[key] = frames[:t], frames[1 : t + 1]
        return arrays, obs, next_obs

    def close(self) -> None:
        if self.camera is not None:
            self.camera.close()


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Defer Ctrl+C and SIGTERM until the block is done, so an append is never cut in half."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []
    previous = {sig: signal.signal(sig, lambda signum, frame: received.append(signum)) for sig in HELD_SIGNALS}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        for sig in dict.fromkeys(received):
            signal.raise_signal(sig)


class HDF5Recorder:
    """The session's :class:`~mjteleop.session.Recorder`, writing robosuite/robomimic-layout HDF5.

    Each episode is buffered in preallocated arrays; a kept one is appended through
    :class:`~mjteleop.data.atomic.AtomicFile`, so the file always holds whole episodes, readers
    keep the version they opened, and a crash at any moment leaves every earlier one intact. By
    default only successful episodes are kept, like robosuite's collector. An existing file is
    appended to after ``info --check``'s checks (skipped for the version a session of mjteleop
    verified and wrote itself) and a comparison of its settings; ``overwrite`` replaces it. Path,
    permission and free-space problems surface here, before the first episode.
    """

    def __init__(
        self,
        path: str | Path,
        env: TeleopEnv,
        *,
        device: str,
        keep_failed: bool = False,
        overwrite: bool = False,
        cameras: Sequence[str] = (),
        image_size: int = 84,
        policy: str | None = None,
        takeover: Takeover | None = None,
        image_convention: str = UPRIGHT,
    ) -> None:
        self.path = Path(path)
        self.device = device
        self.policy = policy  # a policy's episodes gain the attr "policy" and the dataset "interventions"
        self.takeover = takeover  # says whether the person drives this step
        self.keep_failed = keep_failed
        self.header = make_header(env, cameras, image_size, image_convention)
        self._buffer = _EpisodeBuffer(env, cameras, image_size, image_convention)
        try:
            self.next_index = self._prepare(overwrite)
        except BaseException:
            self._buffer.close()
            raise
        self.kept = 0
        self._env = env
        self._seed: int | None = None
        self._model_file = ""
        self._params = "{}"
        self._start = 0.0
        self._rewinds = 0

    def _prepare(self, overwrite: bool) -> int:
        """Lock the file, then create it or check the existing one; returns the next demo number.

        Everything is read under the writer's lock, so no other session can add a demo between
        choosing the number and writing it; a file that cannot be appended to is refused here,
        before any episode is recorded.
        """
        path = self.path
        if path.is_dir():
            raise DataError(f"{path}: is a folder")
        refuse_special(path, DataError)  # replacing /dev/zero or a FIFO with a new file is never meant
        self._file = AtomicFile(path)
        try:
            next_index = 1
            if path.exists() and not overwrite:
                next_index = self._check_existing()
                _check_writable(path)
            if next_index == 1 and (overwrite or not path.exists()):
                self._file.create(self._write_header)
            try:
                self._file.check_space(self._buffer.capacity_bytes)
            except DiskFullError as exc:
                raise DiskFullError(f"{exc}; the file holds {next_index - 1} episodes, all intact") from exc
            self._file.mirror(background=True)  # a large file is copied while the first episode runs
        except BaseException:
            self._file.close()
            raise
        return next_index

    def _check_existing(self) -> int:
        """Run ``info --check``'s checks and the header comparison; returns the next demo number."""
        path = self.path
        try:
            with open_file(path) as f:
                own = is_checked(path)  # the version a session of mjteleop verified and wrote: nothing to re-check
                problems = [] if own else file_problems(f)
                if problems:
                    more = f" (and {len(problems) - 1} more problems: mjteleop info {path} --check)" if len(problems) > 1 else ""
                    raise DataError(problems[0] + more)
                names = sorted(f[DATA], key=lambda n: demo_index(n) or 0) if own else demo_names(f)
                self.header.check(f)
                if names:
                    stored = sorted(f[DATA][names[0]].get("obs", {}).keys())
                    if stored != sorted(self._buffer.keys):
                        raise DataError(f"{path}: its demos observe {', '.join(stored) or 'nothing'}, "
                                        f"this session {', '.join(sorted(self._buffer.keys))}")
        except DataError as exc:
            raise DataError(f"{exc}; choose another file or use --overwrite to replace it") from exc
        return max((demo_index(n) or 0 for n in names), default=0) + 1

    def _write_header(self, f: h5py.File) -> None:
        now = time.localtime()
        self.header.write(f, f"{now.tm_mon}-{now.tm_mday}-{now.tm_year}", f"{now.tm_hour}:{now.tm_min}:{now.tm_sec}")
        update_index(f)

    # -- Recorder protocol -----------------------------------------------------------------
    def begin(self, env: TeleopEnv, seed: int | None) -> None:
        """A new episode has been reset."""
        self._env, self._seed = env, seed
        self._model_file = env.episode_xml()
        self._params = json.dumps(env.params)
        self._start = time.perf_counter()
        self._rewinds = 0
        self._buffer.begin(env)

    def record(self, action: np.ndarray) -> None:
        """The state before ``action`` and the action (its observation was copied as it was observed)."""
        self._buffer.record(self._env, action, self.takeover is not None and self.takeover.intervening)

    def observe(self) -> None:
        """The observation, reward and success after the step (copied before a device or policy sees it)."""
        self._buffer.observe(self._env)

    def rewind(self, steps: int) -> None:
        """The episode went back to step ``steps``: drop every step recorded from there on."""
        self._buffer.restart(self._env, steps)
        self._rewinds += 1

    def end(self, result: EpisodeResult) -> bool:
        """Append the episode if it is kept; returns whether it was."""
        buffer = self._buffer
        if buffer.steps == 0 or not (result.success or self.keep_failed):
            return False
        attrs: dict[str, Any] = {
            "model_file": self._model_file,
            "num_samples": buffer.steps,
            "success": bool(result.success),
            "task_params": self._params,
            "device": self.device,
            "ended_by": result.ended_by,
            "wall_time": time.perf_counter() - self._start,
            "rewinds": self._rewinds,  # times the operator went back; the rewound steps are not in the demo
            "mujoco_version": mujoco.__version__,
            "mjteleop_version": self.header.repository_version,
        }
        if self._seed is not None:
            attrs["seed"] = self._seed
        if self.policy is not None:
            attrs["policy"] = self.policy
        self._append(demo_name(self.next_index), attrs)
        self.next_index += 1
        self.kept += 1
        return True

    def _append(self, name: str, attrs: dict[str, Any]) -> None:
        arrays, obs, next_obs = self._buffer.arrays(interventions=self.policy is not None)

        def edit(f: h5py.File) -> None:
            write_demo(f, name, arrays, obs, next_obs, attrs)
            update_index(f, added=len(arrays["actions"]))

        needed = sum(stored_bytes(a) for a in (*arrays.values(), *obs.values(), *next_obs.values())) + EPISODE_OVERHEAD
        with _signals_held():
            try:
                self._file.apply(edit, needed)
            except DiskFullError as exc:
                raise DiskFullError(f"{exc}; the file holds {self.next_index - 1} episodes, all intact") from exc
            if self._file.ahead == 0:
                mark_checked(self.path)  # so a session killed later still leaves a file the next one need not re-check

    def close(self) -> None:
        """Release the renderer and the scratch copy; the file is already complete."""
        self._buffer.close()
        if self._file.ahead == 0 and self.path.exists():
            mark_checked(self.path)  # still under the lock: every demo of this version was verified or written here
        self._file.close()
