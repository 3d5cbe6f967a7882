"""Cameras by name, with an error that lists the scene's cameras."""

from __future__ import annotations

import mujoco

from mjteleop.display import DisplayError


class CameraError(DisplayError):
    """The scene has no camera by the requested name."""


def camera_names(model: mujoco.MjModel) -> list[str]:
    """Names of the scene's cameras, in model order."""
    return [model.camera(i).name for i in range(model.ncam)]


def camera_id(model: mujoco.MjModel, name: str) -> int:
    """Id of the camera called ``name``; raises :class:`CameraError` naming the valid ones."""
    camera = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
    if camera < 0:
        raise CameraError(f"unknown camera {name!r}; choose one of: {', '.join(camera_names(model))}")
    return camera
