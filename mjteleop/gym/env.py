"""A Gymnasium view of :class:`~mjteleop.env.TeleopEnv`: same scene, physics, IK and action meaning."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mjteleop.display import prepare_headless_gl

prepare_headless_gl()  # before MuJoCo is imported: cameras render through EGL where there is no display

import gymnasium  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from gymnasium import spaces  # noqa: E402

from mjteleop.data.export_lerobot import INSTRUCTIONS, STATE_KEYS  # noqa: E402
from mjteleop.data.images import image_key  # noqa: E402
from mjteleop.devices.device import Device, Observation  # noqa: E402
from mjteleop.display.offscreen import DEFAULT_CAMERA, HEIGHT, WIDTH  # noqa: E402
from mjteleop.env import ACTION_DIM, CONTROL_HZ, TeleopEnv  # noqa: E402
from mjteleop.errors import MjteleopError  # noqa: E402
from mjteleop.gym.renderer import LazyRenderer  # noqa: E402
from mjteleop.session import STEPS_AFTER_SUCCESS, LoopStatus  # noqa: E402
from mjteleop.sim.compose import RobotOptions, task_scene  # noqa: E402

RENDER_MODES = ("human", "rgb_array")
ROBOSUITE, LEROBOT = "robosuite", "lerobot"
OBS_TYPES = (ROBOSUITE, LEROBOT)
DEFAULT = "default"  # render_mode / action_dtype not given: the obs_type's own default
RENDER_DEFAULTS = {ROBOSUITE: None, LEROBOT: "rgb_array"}  # LeRobot's gym envs (gym_pusht, gym_aloha) render by default
ACTION_DTYPES = {ROBOSUITE: np.float64, LEROBOT: np.float32}  # float32: what LeRobot's envs and stable-baselines3 expect
GYM_WAY_OUT = 'use render_mode="rgb_array", or run under xvfb-run'


class GymEnvError(MjteleopError):
    """An option of the Gymnasium environment that does not fit (render mode, camera, size)."""


class _Agent(Device):
    """Stands for whoever calls ``step()`` in the viewer's status line; never read."""

    name = "gymnasium agent"

    def read(self, observation: Observation) -> Any:
        raise NotImplementedError("the Gymnasium agent is the caller of step()")


class TeleopGymEnv(gymnasium.Env):
    """Lift or Stack as a Gymnasium environment, step for step the same as :class:`TeleopEnv`.

    Actions are ``Box(-1, 1, (7,))``, the recorded ``actions``: a base-frame twist (1 = 0.05 m or
    0.5 rad per step) and the gripper (-1 open, +1 closed). Observations, ``obs_type="robosuite"``:
    a ``Dict`` of the recorded low-dim keys (robosuite's names), plus ``<camera>_image`` for each of
    ``cameras``; ``obs_type="lerobot"``: LeRobot's env convention, ``agent_pos`` (the
    ``observation.state`` of ``export-lerobot``, same order) and ``pixels`` {camera: image}, with a
    float32 action space and ``render_mode="rgb_array"`` unless given. ``info["is_success"]`` is the
    task's success check (also ``info["success"]``); ``task`` / ``task_description`` the export's task text.
    The reward is the recorded shaped reward; an episode terminates once success has held for
    ``STEPS_AFTER_SUCCESS`` more steps (like the collector) and is truncated at the horizon.
    ``controller="osc"`` steps robosuite's OSC_POSE instead of the IK (see :class:`TeleopEnv`).
    ``reset(seed=s)`` draws the same task parameters as ``TeleopEnv.reset(s)`` and a recorded
    episode with seed ``s``; ``options={"task_params": {...}}`` resets to given parameters.
    Camera renderers open at the first render, in the process that renders (safe to fork).
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": int(CONTROL_HZ)}

    def __init__(
        self,
        task: str = "lift",
        render_mode: str | None = DEFAULT,
        cameras: Sequence[str] = (),
        image_size: int = 84,
        obs_type: str = ROBOSUITE,
        action_dtype: Any = DEFAULT,
        robot: str = "panda",
        robot_xml: str | Path | None = None,
        ee_site: str | None = None,
        render_camera: str | None = None,
        controller: str = "ik",
        **robot_options: Any,
    ) -> None:
        if obs_type not in OBS_TYPES:
            raise GymEnvError(f"unknown obs_type {obs_type!r}; choose one of: {', '.join(OBS_TYPES)}")
        render_mode = RENDER_DEFAULTS[obs_type] if render_mode == DEFAULT else render_mode
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise GymEnvError(f"unknown render_mode {render_mode!r}; choose one of: {', '.join(RENDER_MODES)}")
        dtype = np.dtype(ACTION_DTYPES[obs_type] if isinstance(action_dtype, str) and action_dtype == DEFAULT else action_dtype)
        if dtype not in (np.float32, np.float64):
            raise GymEnvError(f"action_dtype must be float32 or float64, not {dtype}")
        options = RobotOptions(robot=robot, robot_xml=None if robot_xml is None else str(robot_xml), ee_site=ee_site,
                               **robot_options)  # ee_body, gripper_xml, robot_pos, ... as the CLI's flags
        scene, robot_spec, _ = task_scene(task, options)
        self.teleop = TeleopEnv(task, robot=robot_spec, scene=scene, controller=controller)
        self.render_mode = render_mode
        self.render_camera = render_camera
        self.obs_type = obs_type
        self.task = self.task_description = INSTRUCTIONS.get(task, task)  # the two names LeRobot reads the task text by
        self.cameras = tuple(cameras)
        self._images = LazyRenderer(self.teleop.model, self.cameras, image_size, image_size) if self.cameras else None
        self._frames = self._images.frames() if self._images is not None else []
        self._viewer: Any = None
        self._screen: LazyRenderer | None = None
        self._screen_frame = np.zeros((HEIGHT, WIDTH, 3), np.uint8)
        self._action = np.zeros(ACTION_DIM)
        self._held = 0
        self._episode = -1
        self._state_keys = [key for key in STATE_KEYS if key in self.teleop.obs]  # export-lerobot's observation.state
        self.action_space = spaces.Box(-1.0, 1.0, (ACTION_DIM,), dtype.type)
        image = spaces.Box(0, 255, (image_size, image_size, 3), np.uint8)
        if obs_type == LEROBOT:
            width = sum(self.teleop.obs[key].size for key in self._state_keys)
            lerobot: dict[str, spaces.Space] = {"agent_pos": spaces.Box(-np.inf, np.inf, (width,), np.float64)}
            if self.cameras:
                lerobot["pixels"] = spaces.Dict({c: image for c in self.cameras})
            self.observation_space = spaces.Dict(lerobot)
        else:
            low_dim = {key: spaces.Box(-np.inf, np.inf, value.shape, np.float64) for key, value in self.teleop.obs.items()}
            self.observation_space = spaces.Dict({**low_dim, **{image_key(c): image for c in self.cameras}})

    # -- Gymnasium API ---------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Home pose and new task parameters, drawn from the environment's generator."""
        super().reset(seed=seed)
        params = (options or {}).get("task_params")
        if params is None:
            params = self.teleop.task.sample(self.np_random)
        self.teleop.reset_to(params)
        self._held = 0
        self._episode += 1
        if self.render_mode == "human":
            self.render()
        success = self.teleop.success()
        return self._observation(), {"is_success": success, "success": success, "task_params": self.teleop.params}

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """One 20 Hz control step of the twist + gripper ``action`` (clipped to [-1, 1])."""
        np.minimum(action, 1.0, out=self._action)  # a clip to [-1, 1]; np.clip costs 5x more per call
        np.maximum(self._action, -1.0, out=self._action)
        env = self.teleop
        env.step(self._action)
        success = env.success()
        self._held = self._held + 1 if success else 0
        terminated = self._held > STEPS_AFTER_SUCCESS
        truncated = env.steps >= env.task.horizon and not terminated
        if self.render_mode == "human":
            self.render()
        return self._observation(), env.reward(), terminated, truncated, {"is_success": success, "success": success}

    def render(self) -> np.ndarray | None:
        """``rgb_array``: a 640x480 frame (frontview unless ``render_camera``); ``human``: the viewer."""
        if self.render_mode == "rgb_array":
            if self._screen is None:
                self._screen = LazyRenderer(self.teleop.model, [self.render_camera or DEFAULT_CAMERA], HEIGHT, WIDTH, shadows=True)
            mujoco.mj_forward(self.teleop.model, self.teleop.data)  # cameras where the state is; no state changes
            self._screen.render(self.teleop.data, [self._screen_frame])
            return self._screen_frame.copy()
        if self.render_mode == "human":
            if self._viewer is None:
                from mjteleop.display.native import NativeViewer, check_display

                check_display(GYM_WAY_OUT)  # the CLI's own message names its flags
                self._viewer = NativeViewer(self.teleop, _Agent(), self.render_camera)
            status = LoopStatus(episode=self._episode, step=self.teleop.steps, success=self._held > 0)
            self._viewer.render(status)
        return None

    def close(self) -> None:
        """Free the renderers and close the viewer; safe to call twice."""
        for renderer in (self._images, self._screen):
            if renderer is not None:
                renderer.close()
        self._images = self._screen = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    # -- observations ----------------------------------------------------------------------
    def _observation(self) -> dict[str, Any]:
        images = self._camera_images()
        if self.obs_type == LEROBOT:
            obs: dict[str, Any] = {"agent_pos": np.concatenate([self.teleop.obs[key] for key in self._state_keys])}
            if images:
                obs["pixels"] = images
            return obs
        obs = {key: value.copy() for key, value in self.teleop.obs.items()}
        obs.update((image_key(camera), image) for camera, image in images.items())
        return obs

    def _camera_images(self) -> dict[str, np.ndarray]:
        """{camera: a new (H, W, 3) uint8 image} of the current state, upright as recorded and exported."""
        if self._images is None:
            return {}
        mujoco.mj_forward(self.teleop.model, self.teleop.data)  # as the recorder does before its images
        self._images.render(self.teleop.data, self._frames)
        return {camera: frame.copy() for camera, frame in zip(self.cameras, self._frames, strict=True)}
