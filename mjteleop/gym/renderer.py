"""Camera renderers made on first use, in the process that renders.

An OpenGL context does not survive ``fork``: Gymnasium's ``AsyncVectorEnv`` makes one env in the
parent to read its spaces and then forks its workers, and once the parent had rendered, the
workers hung in their first render (Mesa's llvmpipe threads exist only in the parent). So an env
checks its cameras when it is made and opens the context only when it first renders, in whichever
process that is; a process forked after its parent rendered through EGL gets a clear error instead
of the hang.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

import mujoco
import numpy as np

from mjteleop.data.images import CameraError, CameraRenderer, check_cameras

_forked_after_egl = False  # this process is a fork of one whose EGL display was already up


def _note_fork() -> None:
    global _forked_after_egl
    egl = sys.modules.get("mujoco.egl")
    _forked_after_egl = _forked_after_egl or getattr(egl, "EGL_DISPLAY", None) is not None


os.register_at_fork(after_in_child=_note_fork)


class ForkedContextError(CameraError):
    """This process was forked after its parent had rendered through EGL: a context made here would hang."""


class LazyRenderer:
    """A :class:`CameraRenderer` of ``cameras`` opened at the first :meth:`render` of each process."""

    def __init__(self, model: mujoco.MjModel, cameras: Sequence[str], height: int, width: int, shadows: bool = False) -> None:
        check_cameras(model, cameras, height, width)  # a wrong name or size fails at make, not at the first step
        self.model = model
        self.cameras = tuple(cameras)
        self.shape = (height, width, 3)
        self.shadows = shadows
        self._renderer: CameraRenderer | None = None
        self._pid = 0
        self._inherited: list[CameraRenderer] = []  # a parent's, kept alive: freeing it here would call into its context

    def frames(self) -> list[np.ndarray]:
        """One output array per camera, for :meth:`render`."""
        return [np.zeros(self.shape, np.uint8) for _ in self.cameras]

    def render(self, data: mujoco.MjData, out: Sequence[np.ndarray]) -> None:
        """Render every camera of ``data``'s current state into ``out``, opening the context if this process has none."""
        if self._renderer is None or self._pid != os.getpid():  # a forked copy never touches its parent's context
            if self._renderer is not None:
                self._inherited.append(self._renderer)
            if _forked_after_egl:
                raise ForkedContextError(
                    "this process was forked from one that had already rendered a camera (EGL), and OpenGL hangs "
                    "after fork; make the vector env with vector_kwargs={'context': 'spawn'}, or render no camera "
                    "in the parent before it forks")
            height, width, _ = self.shape
            self._renderer = CameraRenderer(self.model, self.cameras, height, width, shadows=self.shadows)
            self._pid = os.getpid()
        self._renderer.render(data, out)

    def close(self) -> None:
        """Free this process's context (a context inherited through fork is left to its owner)."""
        if self._renderer is not None and self._pid == os.getpid():
            self._renderer.close()
            self._renderer = None
