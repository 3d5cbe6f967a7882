"""The marker a person drags in the viewer for ``--device mouse``: a mocap body added to the scene.

It is added with MjSpec only when the mouse device is chosen, so the other devices' scenes (and
their recorded model files) stay exactly the bundled ones. It has no collision (contype and
conaffinity 0) and no mass (mocap bodies are not simulated). The viewer moves it in its own copy
of the simulation data (see :mod:`mjteleop.display.native`), so the simulation itself never sees
it move: every recorded state stays a function of the recorded actions. Each episode starts with
the marker on the TCP's home pose, the body's own pose, which a reset restores.
"""

from __future__ import annotations

import mujoco

from mjteleop.devices.mouse import MouseTarget
from mjteleop.display import DisplayError
from mjteleop.env import TeleopEnv
from mjteleop.sim.scene import Scene

BODY = "mjteleop_drag_target"
RADIUS = 0.025  # m: large enough to hit with a double-click
RGBA = (1.0, 0.8, 0.1, 0.45)


def drag_target_scene(task: str) -> Scene:
    """The task's scene plus the drag target, placed on the IK target at the home pose."""
    env = TeleopEnv(task)
    env.reset(0)
    spec = env.scene.spec.copy()
    body = spec.worldbody.add_body(name=BODY, mocap=True, pos=env.ik.target.position, quat=env.ik.target.quat)
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[RADIUS, 0.0, 0.0], rgba=list(RGBA),
                  contype=0, conaffinity=0, group=2, density=0.0)
    # a short stick along the TCP's approach axis shows how the target is turned
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0.0, 0.0, -0.07, 0.0, 0.0, 0.0], size=[0.004, 0.0, 0.0],
                  rgba=list(RGBA), contype=0, conaffinity=0, group=2, density=0.0)
    return Scene.from_spec(spec)


class DragTarget:
    """Hands the drag target's pose to a :class:`MouseTarget`, and keeps it selected in the viewer."""

    def __init__(self, model: mujoco.MjModel, device: MouseTarget) -> None:
        self.body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, BODY)
        if self.body_id < 0:
            raise DisplayError("the scene has no drag target; build it with drag_target_scene()")
        self.mocap_id = int(model.body_mocapid[self.body_id])
        self.device = device

    def feed(self, data: mujoco.MjData) -> None:
        """Give the device the target's current world pose (after the viewer moved it)."""
        self.device.drag(data.mocap_pos[self.mocap_id], data.mocap_quat[self.mocap_id])

    def keep_selected(self, perturb: mujoco.MjvPerturb) -> None:
        """With nothing selected, select the target, so Ctrl + drag moves it without a double-click."""
        if perturb.select <= 0 and not perturb.active:
            perturb.select = self.body_id
            perturb.flexselect = -1
            perturb.skinselect = -1
