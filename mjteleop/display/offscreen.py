"""The session rendered offscreen into a video (``--render offscreen --video OUT.mp4``), no window.

One frame per control step, written at the control rate, so the video plays in real time. On a
machine without a display set ``MUJOCO_GL=egl`` (the command line does so itself). An episode's
frames are rendered when it ends, from the states kept of each step, so that a rewind takes its
steps out of the video too: the video shows the kept timeline only.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from mjteleop.display import DisplayError
from mjteleop.display.camera import camera_id
from mjteleop.display.markers import TargetMarkers
from mjteleop.display.video import VideoWriter
from mjteleop.env import STATE_INTEGRATION, TeleopEnv
from mjteleop.ik.pose_target import PoseTarget
from mjteleop.session import LoopStatus

DEFAULT_CAMERA = "frontview"  # robosuite's default render camera
WIDTH, HEIGHT = 640, 480


class OffscreenError(DisplayError):
    """No OpenGL context for offscreen rendering."""


class OffscreenVideo:
    """Renders the scene from a named camera after every control step and appends it to an mp4."""

    def __init__(self, env: TeleopEnv, path: str | Path, camera: str = DEFAULT_CAMERA,
                 width: int = WIDTH, height: int = HEIGHT) -> None:
        self.env = env
        self.camera = camera_id(env.model, camera)
        self.video = VideoWriter(path, fps=1.0 / env.control_dt)  # before the GL context: a bad path fails fast
        try:
            self.renderer = mujoco.Renderer(env.model, height, width)
        except (mujoco.FatalError, RuntimeError, ValueError, AttributeError, ImportError) as exc:  # GL setup failures
            self.video.close()
            raise OffscreenError(f"offscreen rendering failed ({str(exc).splitlines()[0]}); try MUJOCO_GL=egl") from exc
        # the markers draw a kept step's target and TCP, not the live ones
        self.markers = TargetMarkers(env)
        self.markers.target = PoseTarget(leash=env.ik.target.leash)
        self.markers.tcp = np.zeros(3)
        self.frame = np.zeros((height, width, 3), dtype=np.uint8)
        self._scratch = mujoco.MjData(env.model)
        self._size = mujoco.mj_stateSize(env.model, STATE_INTEGRATION)
        self._episode = -1
        self._closed = False
        self._pending: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # this episode's steps 1, 2, ...

    def render(self, status: LoopStatus) -> bool:
        """Keep the state of each new control step (none for a reset or a pause); never closes."""
        if status.episode != self._episode:
            self.flush()
            self._episode = status.episode
        del self._pending[max(status.step - 1, 0) :]  # steps a rewind took back, and the one drawn now
        if status.step == 0:
            return True
        env = self.env
        state = np.empty(self._size)
        mujoco.mj_getState(env.model, env.data, state, STATE_INTEGRATION)
        self._pending.append((state, env.ik.target.snapshot(), env.obs["robot0_eef_pos"].copy()))
        return True

    def flush(self) -> None:
        """Render and write the kept steps of the episode so far."""
        model, data, renderer = self.env.model, self._scratch, self.renderer
        for state, target, tcp in self._pending:
            mujoco.mj_setState(model, data, state, STATE_INTEGRATION)
            mujoco.mj_forward(model, data)
            self.markers.target.restore(target)
            self.markers.tcp[:] = tcp
            renderer.update_scene(data, self.camera)
            self.markers.draw(renderer.scene)
            renderer.render(out=self.frame)
            self.video.append(self.frame)
        self._pending.clear()

    @property
    def frames(self) -> int:
        """Frames of the kept timeline so far (written, or waiting for the episode's end)."""
        return self.video.frames + len(self._pending)

    def close(self) -> None:
        """Write what is left, finish the video file and free the GL context; safe to call twice."""
        if not self._closed:
            self.flush()
            self._closed = True
        self.video.close()
        self.renderer.close()
