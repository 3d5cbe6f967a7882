"""Camera observations: named scene cameras rendered offscreen into uint8 RGB arrays.

With software OpenGL (Mesa under ``MUJOCO_GL=egl``, what these 2-core machines have) the shadow
pass and the floor reflection dominate a small frame: an 84x84 camera takes ~15 ms with them and
~5 ms without. Observation images are therefore rendered without both, the same way live and in
``export-images``, which keeps two cameras well inside a 20 Hz control step next to the viewer.
Replay videos keep the shadows.

Images are stored upright (row 0 at the top) by default; ``opengl`` stores them the way
robosuite's renderer returns them, vertically flipped (row 0 at the bottom), so files mixed with
robosuite-made ones match. The file says which in ``data.attrs["image_convention"]``.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from mjteleop.data.layout import IMAGE_SUFFIX, DataError


UPRIGHT, OPENGL = "upright", "opengl"
IMAGE_CONVENTIONS = (UPRIGHT, OPENGL)


class CameraError(DataError):
    """A camera name or image size the scene cannot render."""


def check_convention(convention: str) -> str:
    """``convention`` if it is one of :data:`IMAGE_CONVENTIONS`."""
    if convention not in IMAGE_CONVENTIONS:
        raise CameraError(f"unknown image convention {convention!r}; choose one of: {', '.join(IMAGE_CONVENTIONS)}")
    return convention


def image_key(camera: str) -> str:
    """robosuite's observation key of a camera, e.g. ``agentview_image``."""
    return camera + IMAGE_SUFFIX


def parse_cameras(text: str) -> tuple[str, ...]:
    """Camera names from a comma-separated command-line value."""
    cameras = tuple(name.strip() for name in text.split(",") if name.strip())
    if not cameras:
        raise CameraError("--cameras needs at least one camera name")
    return cameras


def check_cameras(model: mujoco.MjModel, cameras: Sequence[str], height: int, width: int) -> list[int]:
    """Ids of ``cameras``, after checking that they exist and that the image fits the offscreen buffer."""
    known = [model.camera(i).name for i in range(model.ncam)]
    unknown = [c for c in cameras if c not in known]
    if unknown:
        raise CameraError(f"unknown camera {unknown[0]!r}; choose from: {', '.join(known)}")
    max_width, max_height = model.vis.global_.offwidth, model.vis.global_.offheight
    if not (1 <= width <= max_width and 1 <= height <= max_height):
        raise CameraError(f"image size {width}x{height} does not fit the scene's offscreen buffer (1..{max_width} x 1..{max_height})")
    return [known.index(c) for c in cameras]


class CameraRenderer:
    """Renders ``cameras`` of ``model`` at ``height`` x ``width`` pixels, into caller-owned arrays.

    ``convention`` ``opengl`` flips each image vertically, as robosuite's renderer returns it.
    """

    def __init__(self, model: mujoco.MjModel, cameras: Sequence[str], height: int, width: int, shadows: bool = False,
                 convention: str = UPRIGHT) -> None:
        self.flip = check_convention(convention) == OPENGL
        self.camera_ids = check_cameras(model, cameras, height, width)
        self.cameras = tuple(cameras)
        try:
            self._renderer = mujoco.Renderer(model, height, width)
        except mujoco.FatalError as exc:
            raise CameraError(f"offscreen rendering failed ({exc}); without a display set MUJOCO_GL=egl") from exc
        flags = self._renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(shadows)
        self.shape = (height, width, 3)
        self._upright = np.zeros(self.shape, np.uint8) if self.flip else None

    def frames(self) -> list[np.ndarray]:
        """One output array per camera, for :meth:`render`."""
        return [np.zeros(self.shape, np.uint8) for _ in self.cameras]

    def render(self, data: mujoco.MjData, out: Sequence[np.ndarray]) -> None:
        """Render every camera of the current state of ``data`` into ``out`` (one (H, W, 3) per camera)."""
        renderer, upright = self._renderer, self._upright
        for camera_id, frame in zip(self.camera_ids, out, strict=True):
            renderer.update_scene(data, camera=camera_id)
            if upright is None:
                renderer.render(out=frame)
            else:
                renderer.render(out=upright)
                np.copyto(frame, upright[::-1])

    def close(self) -> None:
        """Free the OpenGL context."""
        self._renderer.close()
