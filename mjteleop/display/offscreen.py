"""The session rendered offscreen into a video (``--render offscreen --video OUT.mp4``), no window.

One frame per control step, written at the control rate, so the video plays in real time. On a
machine without a display set ``MUJOCO_GL=egl`` (the command line does so itself).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from mjteleop.display import DisplayError
from mjteleop.display.camera import camera_id
from mjteleop.display.markers import TargetMarkers
from mjteleop.display.video import VideoWriter
from mjteleop.env import TeleopEnv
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
        self.markers = TargetMarkers(env)
        self.frame = np.zeros((height, width, 3), dtype=np.uint8)
        self._drawn = (-1, -1)  # (episode, step) of the last frame

    def render(self, status: LoopStatus) -> bool:
        """Add a frame for each new control step (none for a reset or a pause); never closes."""
        if status.step == 0 or (status.episode, status.step) == self._drawn:
            return True
        self._drawn = (status.episode, status.step)
        renderer = self.renderer
        renderer.update_scene(self.env.data, self.camera)
        self.markers.draw(renderer.scene)
        renderer.render(out=self.frame)
        self.video.append(self.frame)
        return True

    @property
    def frames(self) -> int:
        """Frames written so far."""
        return self.video.frames

    def close(self) -> None:
        """Finish the video file and free the GL context; safe to call twice."""
        self.video.close()
        self.renderer.close()
