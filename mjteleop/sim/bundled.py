"""The bundled Lift/Stack scenes as simulated and recorded: arm, gripper, robosuite's names, home.

The scene file brings the table, the objects and the arm (``models/panda.xml``, prefix
``robot0_``); the gripper (``models/panda_gripper.xml``) is attached at the arm's flange
``robot0_right_hand`` with the prefix ``gripper0_right_``, the way robosuite composes a robot and
its gripper; :func:`mjteleop.robosuite.names.add_robosuite_names` adds robosuite's remaining
names; the ``home`` key joins the arm's and the gripper's own home keys.
"""

from __future__ import annotations

import mujoco

from mjteleop.robosuite.names import ARM_PREFIX, GRIPPER_PREFIX, add_robosuite_names
from mjteleop.sim.assets import model_path
from mjteleop.sim.scene import Scene, SceneError

FLANGE = ARM_PREFIX + "right_hand"  # where a gripper is attached
GRIPPER = "panda_gripper"
HOME = "home"


def attach_gripper(scene: mujoco.MjSpec, gripper: mujoco.MjSpec, prefix: str = GRIPPER_PREFIX) -> None:
    """Attach the gripper's root body (with its actuators, equalities, keys) at the arm's flange."""
    flange = scene.body(FLANGE)
    if flange is None:
        raise SceneError(f"the scene has no flange body {FLANGE!r} to attach a gripper to")
    flange.add_frame().attach_body(gripper.worldbody.first_body(), prefix, "")


def bundled_scene(name: str) -> Scene:
    """A bundled task scene (``"lift"``, ``"stack"``) with the Panda gripper, ready to simulate and record."""
    spec = _load(name)
    attach_gripper(spec, _load(GRIPPER))
    add_robosuite_names(spec)
    _join_home_keys(spec, (ARM_PREFIX, GRIPPER_PREFIX))
    return Scene.from_spec(spec)


def panda_spec() -> mujoco.MjSpec:
    """The bundled Panda alone, arm and gripper (end-effector site ``gripper0_right_grip_site``), for your own scenes."""
    spec = _load("panda")
    spec.body("right_hand").add_frame().attach_body(_load(GRIPPER).worldbody.first_body(), GRIPPER_PREFIX, "")
    _join_home_keys(spec, ("", GRIPPER_PREFIX))
    return spec


def _load(name: str) -> mujoco.MjSpec:
    path = model_path(name)
    try:
        return mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        raise SceneError(f"{path}: {str(exc).splitlines()[0]}") from exc


def _join_home_keys(spec: mujoco.MjSpec, prefixes: tuple[str, ...]) -> None:
    """Replace the attached parts' keys (``<prefix>home``) by one ``home`` key holding each part's values (later prefixes win)."""
    model = spec.compile()
    qpos, ctrl = model.qpos0.copy(), [0.0] * model.nu
    ends = [*model.jnt_qposadr[1:], model.nq]  # each joint's qpos runs up to the next joint's
    for prefix in prefixes:
        key = model.key(prefix + HOME).id
        for j in range(model.njnt):
            if model.joint(j).name.startswith(prefix):
                adr = model.jnt_qposadr[j]
                qpos[adr : ends[j]] = model.key_qpos[key, adr : ends[j]]
        for a in range(model.nu):
            if model.actuator(a).name.startswith(prefix):
                ctrl[a] = model.key_ctrl[key, a]
    for key in list(spec.keys):
        spec.delete(key)
    spec.add_key(name=HOME, qpos=qpos, ctrl=ctrl)
