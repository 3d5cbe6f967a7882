"""The IK target drawn as a ghost frame, and the leash line from it to the real TCP."""

from __future__ import annotations

import mujoco
import numpy as np

from mjteleop.env import TeleopEnv

AXIS_LENGTH = 0.08  # m
AXIS_RADIUS = 0.003  # m
LEASH_WIDTH = 3.0  # px
_AXIS_RGBA = np.array([[0.95, 0.2, 0.2, 0.55], [0.2, 0.9, 0.2, 0.55], [0.25, 0.45, 1.0, 0.55]], dtype=np.float32)
_SLACK_RGBA = np.array([1.0, 1.0, 1.0, 0.7], dtype=np.float32)
_TAUT_RGBA = np.array([1.0, 0.55, 0.1, 0.9], dtype=np.float32)  # the target is at the end of its leash
GEOMS = 4  # three axes and the leash


class TargetMarkers:
    """Appends the ghost frame (x red, y green, z blue) and the leash to any :class:`mujoco.MjvScene`.

    Works for the viewer's ``user_scn`` and the offscreen renderer's scene alike; buffers are
    allocated once, so drawing every frame allocates nothing.
    """

    def __init__(self, env: TeleopEnv) -> None:
        self.target = env.ik.target
        self.tcp = env.obs["robot0_eef_pos"]  # updated in place every step
        self._mat = np.zeros(9)
        self._tip = np.zeros(3)
        self._size = np.zeros(3)
        self._eye = np.eye(3).ravel()

    def draw(self, scene: mujoco.MjvScene) -> None:
        """Add the markers after the scene's current geoms (nothing if the scene is full)."""
        if scene.ngeom + GEOMS > scene.maxgeom:
            return
        target = self.target
        mujoco.mju_quat2Mat(self._mat, target.quat)
        axes = self._mat.reshape(3, 3)
        for i in range(3):
            np.multiply(axes[:, i], AXIS_LENGTH, out=self._tip)
            self._tip += target.position
            self._add(scene, mujoco.mjtGeom.mjGEOM_CAPSULE, AXIS_RADIUS, target.position, self._tip, _AXIS_RGBA[i])
        np.subtract(target.position, self.tcp, out=self._tip)
        length2 = self._tip @ self._tip
        if length2 < 1e-12:  # target on the TCP: no line to draw
            return
        taut = length2 >= (0.9 * target.leash.distance) ** 2
        self._add(scene, mujoco.mjtGeom.mjGEOM_LINE, LEASH_WIDTH, target.position, self.tcp,
                  _TAUT_RGBA if taut else _SLACK_RGBA)

    def _add(self, scene: mujoco.MjvScene, kind: int, width: float, start: np.ndarray, end: np.ndarray,
             rgba: np.ndarray) -> None:
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(geom, kind, self._size, start, self._eye, rgba)
        mujoco.mjv_connector(geom, kind, width, start, end)
        scene.ngeom += 1
