"""The bundled Lift/Stack scenes as simulated and recorded: the scene files with robosuite's names.

``models/lift.xml`` and ``stack.xml`` load straight into MuJoCo: the scene attaches the arm
(``models/panda.xml``) with the prefix ``robot0_``, and the arm attaches its gripper
(``models/panda_gripper.xml``) at its flange ``right_hand`` with the prefix ``gripper0_right_``,
the way robosuite composes a robot and a gripper. MJCF prefixes nest, so in the scene file the
gripper's elements are ``robot0_gripper0_right_*``; robosuite's are top-level ``gripper0_right_*``.
:func:`bundled_spec` renames them so, adds robosuite's remaining names
(:func:`mjteleop.robosuite.names.add_robosuite_names`) and names the home key ``home``.
"""

from __future__ import annotations

from pathlib import Path

import mujoco

from mjteleop.robosuite.names import ARM_PREFIX, GRIPPER_PREFIX, add_robosuite_names
from mjteleop.sim.assets import model_path
from mjteleop.sim.looks import BUILTIN, dress
from mjteleop.sim.scene import Scene, SceneError

NESTED_GRIPPER_PREFIX = ARM_PREFIX + GRIPPER_PREFIX  # the gripper's names inside the scene files
BUNDLED_FINGER = GRIPPER_PREFIX + "gripper_finger_joint1"  # one of the bundled gripper's two finger servos
HOME = "home"


def bundled_spec(name: str, look: str = BUILTIN, assets: Path | None = None) -> mujoco.MjSpec:
    """A bundled task scene (``"lift"``, ``"stack"``) with robosuite's names and the home key ``home``, in ``look``
    (:mod:`mjteleop.sim.looks`; ``assets``: robosuite's models/assets folder for the robosuite look)."""
    # renamed in the XML text, so every reference to a renamed element (actuator targets, equalities,
    # sensors, materials) follows; MjSpec's own renames leave references behind
    xml = _load(name).to_xml().replace(f'"{NESTED_GRIPPER_PREFIX}', f'"{GRIPPER_PREFIX}')
    spec = mujoco.MjSpec.from_string(xml)
    add_robosuite_names(spec)
    key = spec.key(ARM_PREFIX + HOME)
    if key is None:
        raise SceneError(f"{model_path(name)}: the arm brings no {HOME!r} keyframe")
    key.name = HOME
    dress(spec, look, assets)
    return spec


def bundled_scene(name: str, look: str = BUILTIN, assets: Path | None = None) -> Scene:
    """:func:`bundled_spec`, compiled: ready to simulate and record."""
    return Scene.from_spec(bundled_spec(name, look, assets))


def panda_spec() -> mujoco.MjSpec:
    """The bundled Panda alone, arm and gripper (end-effector site ``gripper0_right_grip_site``), for your own scenes."""
    return _load("panda")


def _load(name: str) -> mujoco.MjSpec:
    path = model_path(name)
    try:
        return mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        raise SceneError(f"{path}: {str(exc).splitlines()[0]}") from exc
