"""Replays recorded demonstrations from their states or their actions, in a window, a video or headless.

``actions`` rebuilds the environment from the demo's ``model_file`` and task parameters, resets it
to the recorded first state and re-runs the actions through the same controller (the file's, or
``controller``) and physics: on the same MuJoCo version every recorded state is reproduced bit for
bit. Files recorded by robosuite replay their OSC_POSE actions with ``controller="osc"`` from their
first state, set as robosuite's playback sets it. ``states`` sets each recorded
physics state in turn (robosuite's playback). Both report the largest state difference seen.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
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
    recorded_controller,
)
from mjteleop.display.video import VideoWriter
from mjteleop.env import CONTROLLERS, TeleopEnv
from mjteleop.errors import MjteleopError
from mjteleop.ik.pose_target import Leash
from mjteleop.ik.solver import IKSettings
from mjteleop.sim.actuation import PDGains
from mjteleop.sim.robot import Robot
from mjteleop.sim.scene import Scene

MODES = ("states", "actions")
SCRUB_STATE = mujoco.mjtState.mjSTATE_INTEGRATION  # what the replay viewer keeps of each step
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


class _Film:
    """Offscreen frames from one camera, appended to a video when there is one, with the text
    overlay (task, demo, step, success) when asked."""

    def __init__(self, model: mujoco.MjModel, camera: str, video: VideoWriter | None,
                 overlay: Callable[[int], list[str]] | None = None) -> None:
        self.renderer = CameraRenderer(model, [camera], VIDEO_HEIGHT, VIDEO_WIDTH, shadows=True)
        self.frames = self.renderer.frames()
        self.video = video
        self.overlay = overlay
        self.step = 0

    def show(self, data: mujoco.MjData) -> bool:
        self.renderer.render(data, self.frames)
        if self.overlay is not None:
            from mjteleop.display.text import draw_text

            draw_text(self.frames[0], self.overlay(self.step))
        self.step += 1
        if self.video is not None:
            self.video.append(self.frames[0])
        return True

    def close(self) -> None:
        self.renderer.close()


class _Tape:
    """Keeps the full integration state of every step shown (for the replay viewer's scrubbing)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self.states: list[np.ndarray] = []

    def show(self, data: mujoco.MjData) -> bool:
        state = np.empty(mujoco.mj_stateSize(self.model, SCRUB_STATE))
        mujoco.mj_getState(self.model, data, state, SCRUB_STATE)
        self.states.append(state)
        return True

    def close(self) -> None:
        pass


@dataclass
class Trajectory:
    """One replayed demonstration, every step of it: what the replay viewer scrubs through."""

    result: ReplayResult
    model: mujoco.MjModel
    states: np.ndarray  # (steps + 1, S) mj_getState(SCRUB_STATE): before each action, then after the last
    success: np.ndarray  # (steps + 1,) the task succeeds in that state
    flags: int = SCRUB_STATE


class Replayer:
    """Replays the demonstrations of one file (opened read-only: replay never changes it)."""

    def __init__(self, path: str | Path, mode: str = "actions", render: str = "none", video: str | Path | None = None,
                 camera: str | None = None, overlay: bool = False, assets: str | Path | None = None,
                 controller: str | None = None) -> None:
        if mode not in MODES:
            raise DataError(f"unknown replay mode {mode!r}; choose one of: {', '.join(MODES)}")
        if controller is not None and controller not in CONTROLLERS:
            raise DataError(f"unknown controller {controller!r}; choose one of: {', '.join(CONTROLLERS)}")
        self.controller = controller  # None: the one that recorded the file
        self.path = Path(path)
        self.mode = mode
        self.render = render
        self.camera = camera or VIDEO_CAMERA
        self.assets = Path(assets) if assets is not None else None  # for foreign model_files' meshes
        self.file = open_file(path)
        self.names = demo_names(self.file)
        self.control_freq = _control_freq(self.file)
        self.video = VideoWriter(video, fps=self.control_freq) if video is not None else None
        self.overlay = overlay
        self.task = str(read_json_attr(self.file, "env_info").get("env_name", "")) if overlay else ""

    def run(self, demo: str | None = None, log: TextIO | None = None) -> list[ReplayResult]:
        """Replay ``demo`` (default: every demo in order); prints one line per demo to ``log``
        (None: whatever sys.stdout is then)."""
        names = [demo] if demo is not None else self.names
        if not names:
            raise DataError(f"{self.path}: no demonstrations to replay")
        if demo is not None and demo not in self.names:
            read_demo(self.file, demo, assets=self.assets)  # the layout's one-line error for a missing demo
        if self.render == "native":
            from mjteleop.display.replay_viewer import ReplayViewer

            return ReplayViewer(self, names, log).run()
        results = []
        for name in names:
            result = self.replay(name)
            results.append(result)
            print(f"{name}: {result.steps} steps, max divergence {result.divergence:g} ({result.seconds:.2f} s)", file=log)
        return results

    def replay(self, name: str) -> ReplayResult:
        """Replay one demonstration."""
        return self._replay(name, None)[0]

    def trajectory(self, name: str) -> Trajectory:
        """Replay one demonstration headless, keeping every step's state for the replay viewer."""
        result, model, tape, success = self._replay(name, _Tape)
        return Trajectory(result, model, np.array(tape.states), np.array(success))

    def _replay(self, name: str, tape_type: type[_Tape] | None) -> tuple[ReplayResult, mujoco.MjModel, _Tape | None, list[bool]]:
        demo = read_demo(self.file, name, assets=self.assets)
        start = time.perf_counter()
        if self.mode == "actions":
            env = self._action_env(demo, f"{self.path}: {DATA}/{name}")
            model, data = env.model, env.data
            step: Callable[[int], None] = lambda i: env.step(demo.actions[i])
        else:
            model, data = demo.scene.model, demo.scene.data
            step = lambda i: None
        success = _success_flags(self.file[DATA][name], len(demo.actions))
        tape = tape_type(model) if tape_type is not None else None
        screens = [tape] if tape is not None else self._screens(model, name, len(demo.actions), success)
        try:
            steps, divergence = _play(model, data, demo, self.mode, step, screens)
            if tape is not None:
                tape.show(data)  # and the state after the last action
        finally:
            for screen in screens:
                screen.close()
        return ReplayResult(name, steps, divergence, time.perf_counter() - start), model, tape, success

    def _action_env(self, demo: Demo, where: str) -> TeleopEnv:
        """The environment that re-runs ``demo``'s actions, reset to its first state."""
        settings = read_settings(self.file)
        if settings is None and self.controller == "osc":  # robosuite's file: its actions are OSC_POSE deltas
            env = foreign_env(self.file, demo, where)
            env.set_robosuite_state(demo.states[0])
            return env
        env = rebuild_env(controller_settings(self.file, demo), demo.scene, where, self.controller)
        env.reset_to(demo.task_params or {})
        return env

    def _screens(self, model: mujoco.MjModel, name: str, steps: int, success: list[bool]) -> list[Screen]:
        screens: list[Screen] = []
        if self.render == "offscreen" or self.video is not None:
            overlay = None
            if self.overlay:
                overlay = lambda i: [self.task, f"{name}   step {i} / {steps}", f"success: {'yes' if success[i] else 'no'}"]  # noqa: E731
            screens.append(_Film(model, self.camera, self.video, overlay))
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


def _success_flags(group: h5py.Group, steps: int) -> list[bool]:
    """Whether the task succeeds before each action and after the last one, from the recorded dones
    (robomimic's done: the next state succeeds) and, for the last state, the demo's success flag
    (the last done is set on every trajectory's end); the first state counts as no success."""
    dones = group.get("dones")
    if not isinstance(dones, h5py.Dataset) or dones.shape != (steps,):
        return [False] * (steps + 1)
    flags = [False] + [bool(d) for d in dones[()]]
    flags[-1] = bool(group.attrs.get("success", flags[-1]))
    return flags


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
            "replay it with --mode states, or its OSC_POSE actions with --mode actions --controller osc"
        )
    return settings


def foreign_env(f: h5py.File, demo: Demo, where: str) -> TeleopEnv:
    """Our OSC environment on the scene of a demo another tool (robosuite) recorded, not yet reset."""
    task = str(read_json_attr(f, "env_info").get("env_name", "")).lower()
    try:
        return TeleopEnv(task, scene=demo.scene, controller="osc")
    except MjteleopError as exc:
        raise DataError(f"{where}: cannot replay its actions here ({exc})") from exc


def rebuild_env(settings: dict, scene: Scene, where: str, controller: str | None = None) -> TeleopEnv:
    """The recording environment on a demo's own scene (core_api's replay recipe), not yet reset;
    ``controller`` overrides the one that recorded it."""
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
            gains=recorded_gains(settings),
            controller=controller or recorded_controller(settings) or "ik",
        )
    except MjteleopError as exc:
        raise DataError(f"{where}: cannot rebuild the environment ({exc})") from exc
    except (KeyError, TypeError, ValueError) as exc:
        raise DataError(f"{where}: the stored controller settings do not fit this mjteleop ({exc!r})") from exc


def gains_settings(gains: PDGains) -> dict:
    """What a file stores of its torque PD: "driver" only for the native one, so files recorded with the Python PD
    read as the files from before the setting (a session may append to those)."""
    stored = asdict(gains)
    if gains.driver == "python":
        del stored["driver"]
    return stored


def recorded_gains(settings: dict) -> PDGains:
    """The torque PD a file was recorded with: files before "driver" ran it in Python every physics step,
    files before "gains" also clipped each motor alone."""
    if "gains" not in settings:
        return PDGains(saturation="clip", driver="python")
    return PDGains(**{"driver": "python", **settings["gains"]})
