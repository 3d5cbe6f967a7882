"""Replays recorded demonstrations from their states or their actions, in a window, a video or headless.

``actions`` rebuilds the environment from the demo's ``model_file`` and task parameters, resets it
to the recorded first state and re-runs the actions through the same IK and physics: on the same
MuJoCo version every recorded state is reproduced bit for bit. ``states`` sets each recorded
physics state in turn (robosuite's playback). Both report the largest state difference seen.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, TextIO

import h5py
import mujoco
import numpy as np

from mjteleop.data.images import CameraRenderer
from mjteleop.data.layout import (
    DATA,
    ROBOSUITE_STATE,
    DataError,
    Demo,
    demo_names,
    open_file,
    read_demo,
    read_json_attr,
    read_settings,
)
from mjteleop.display.video import VideoWriter
from mjteleop.env import TeleopEnv
from mjteleop.errors import MjteleopError
from mjteleop.ik.pose_target import Leash
from mjteleop.ik.solver import IKSettings
from mjteleop.sim.robot import Robot
from mjteleop.sim.scene import Scene

MODES = ("states", "actions")
VIDEO_CAMERA = "frontview"  # robosuite's default render camera
VIDEO_HEIGHT, VIDEO_WIDTH = 480, 640
DEFAULT_CONTROL_FREQ = 20.0


@dataclass
class ReplayResult:
    """How one demonstration replayed."""

    demo: str
    steps: int
    divergence: float  # max |replayed - recorded| over [time, qpos, qvel] of every step
    seconds: float


class Screen(Protocol):
    """Where replayed frames go; ``show`` returns False when the viewer was closed."""

    def show(self, data: mujoco.MjData) -> bool: ...
    def close(self) -> None: ...


class _Viewer:
    """The passive MuJoCo viewer, synced once per control step at the recorded rate."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, control_freq: float) -> None:
        from loop_rate_limiters import RateLimiter

        from mjteleop.display.native import DEFAULT_VIEW, check_display

        check_display()
        import mujoco.viewer

        before = set(threading.enumerate())
        self.handle = mujoco.viewer.launch_passive(model, data, show_left_ui=False, show_right_ui=False)
        self._thread = next((t for t in threading.enumerate() if t not in before), None)
        with self.handle.lock():
            for key, value in DEFAULT_VIEW.items():
                setattr(self.handle.cam, key, value)
        self.limiter = RateLimiter(control_freq, warn=False)

    def show(self, data: mujoco.MjData) -> bool:
        if not self.handle.is_running():
            return False
        self.handle.sync()
        self.limiter.sleep()
        return self.handle.is_running()

    def close(self) -> None:
        self.handle.close()
        if self._thread is not None:  # a viewer thread left running hangs the interpreter's exit
            self._thread.join(timeout=10.0)


class _Film:
    """Offscreen frames from one camera, appended to a video when there is one."""

    def __init__(self, model: mujoco.MjModel, camera: str, video: VideoWriter | None) -> None:
        self.renderer = CameraRenderer(model, [camera], VIDEO_HEIGHT, VIDEO_WIDTH, shadows=True)
        self.frames = self.renderer.frames()
        self.video = video

    def show(self, data: mujoco.MjData) -> bool:
        self.renderer.render(data, self.frames)
        if self.video is not None:
            self.video.append(self.frames[0])
        return True

    def close(self) -> None:
        self.renderer.close()


class Replayer:
    """Replays the demonstrations of one file (opened read-only: replay never changes it)."""

    def __init__(self, path: str | Path, mode: str = "actions", render: str = "none", video: str | Path | None = None,
                 camera: str | None = None, assets: str | Path | None = None) -> None:
        if mode not in MODES:
            raise DataError(f"unknown replay mode {mode!r}; choose one of: {', '.join(MODES)}")
        self.path = Path(path)
        self.mode = mode
        self.render = render
        self.camera = camera or VIDEO_CAMERA
        self.assets = Path(assets) if assets is not None else None  # for foreign model_files' meshes
        self.file = open_file(path)
        self.names = demo_names(self.file)
        self.control_freq = _control_freq(self.file)
        self.video = VideoWriter(video, fps=self.control_freq) if video is not None else None

    def run(self, demo: str | None = None, log: TextIO | None = None) -> list[ReplayResult]:
        """Replay ``demo`` (default: every demo in order); prints one line per demo to ``log``
        (None: whatever sys.stdout is then)."""
        names = [demo] if demo is not None else self.names
        if not names:
            raise DataError(f"{self.path}: no demonstrations to replay")
        results = []
        for name in names:
            result = self.replay(name)
            results.append(result)
            print(f"{name}: {result.steps} steps, max divergence {result.divergence:g} ({result.seconds:.2f} s)", file=log)
        return results

    def replay(self, name: str) -> ReplayResult:
        """Replay one demonstration."""
        demo = read_demo(self.file, name, self.assets)
        start = time.perf_counter()
        if self.mode == "actions":
            env = rebuild_env(controller_settings(self.file, demo), demo.scene, f"{self.path}: {DATA}/{name}")
            env.reset_to(demo.task_params or {})
            model, data = env.model, env.data
            step: Callable[[int], None] = lambda i: env.step(demo.actions[i])
        else:
            model, data = demo.scene.model, demo.scene.data
            step = lambda i: None
        screens = self._screens(model, data)
        try:
            steps, divergence = _play(model, data, demo, self.mode, step, screens)
        finally:
            for screen in screens:
                screen.close()
        return ReplayResult(name, steps, divergence, time.perf_counter() - start)

    def _screens(self, model: mujoco.MjModel, data: mujoco.MjData) -> list[Screen]:
        screens: list[Screen] = []
        if self.render == "native":
            screens.append(_Viewer(model, data, self.control_freq))
        if self.render == "offscreen" or self.video is not None:
            screens.append(_Film(model, self.camera, self.video))
        return screens

    def close(self) -> None:
        """Finish the video and close the file."""
        if self.video is not None:
            self.video.close()
        self.file.close()


def _play(model: mujoco.MjModel, data: mujoco.MjData, demo: Demo, mode: str, step: Callable[[int], None],
          screens: list[Screen]) -> tuple[int, float]:
    """Run the replay loop; returns (steps shown, max state divergence)."""
    recorded = demo.physics_state if demo.physics_state is not None else demo.states
    flags = demo.state_flags  # of physics_state, or robosuite's [time, qpos, qvel]
    state = np.zeros(demo.states.shape[1])
    worst = np.float64(0.0)
    steps = 0
    for i in range(len(demo.actions)):
        if mode == "states":
            mujoco.mj_setState(model, data, recorded[i], flags)
            mujoco.mj_forward(model, data)
        mujoco.mj_getState(model, data, state, ROBOSUITE_STATE)
        worst = np.maximum(worst, np.max(np.abs(state - demo.states[i])))  # NaN propagates
        steps += 1
        if not all(screen.show(data) for screen in screens):
            break
        step(i)
    return steps, float(worst)


def _control_freq(f: h5py.File) -> float:
    try:
        return float(read_json_attr(f, "env_args")["env_kwargs"]["control_freq"])
    except (DataError, KeyError, TypeError, ValueError):
        return DEFAULT_CONTROL_FREQ


def controller_settings(f: h5py.File, demo: Demo) -> dict:
    """What rebuilds the environment that recorded ``demo``; files not made by mjteleop have none."""
    settings = read_settings(f)
    if settings is None or demo.task_params is None:
        raise DataError(
            f"{f.filename}: {DATA}/{demo.name} was not recorded by mjteleop (no controller settings or task_params); "
            "only --mode states can replay it"
        )
    return settings


def rebuild_env(settings: dict, scene: Scene, where: str) -> TeleopEnv:
    """The recording environment on a demo's own scene (core_api's replay recipe), not yet reset."""
    try:
        robot = dict(settings["robot"])
        for key in ("velocity_limits", "joints"):
            if robot.get(key) is not None:
                robot[key] = tuple(robot[key])
        return TeleopEnv(
            settings["task"],
            robot=Robot(**robot),
            scene=scene,
            control_hz=float(settings["control_freq"]),
            ik_settings=IKSettings(**settings["ik_settings"]),
            leash=Leash(**settings["leash"]),
        )
    except MjteleopError as exc:
        raise DataError(f"{where}: cannot rebuild the environment ({exc})") from exc
    except (KeyError, TypeError, ValueError) as exc:
        raise DataError(f"{where}: the stored controller settings do not fit this mjteleop ({exc!r})") from exc
