"""robosuite 1.5.2's Panda dynamics on the bundled Panda, so an OSC action moves our arm as far as robosuite's.

robosuite's Panda (models/assets/robots/panda/robot.xml, grippers/panda_gripper.xml, robot_model.py's
armature default 5/(i+1), base.xml's options) has other link inertias, far larger joint armature,
less damping, j5's torque range 80 N*m and a stiffer, slower gripper than mjteleop's Panda, which
takes Franka's identified numbers. The same OSC torques then move the two arms differently (the
grip site travels 9% less per +x action on ours). OSC mode therefore puts robosuite's numbers into
the scene's spec; the kinematics and shapes stay ours, and the recorded model_file carries them.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mjteleop.sim.scene import Scene


@dataclass(frozen=True)
class Inertial:
    """One body's mass, centre of mass and principal inertia (in its body frame)."""

    mass: float
    pos: tuple[float, float, float]
    inertia: tuple[float, float, float]
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


_HALF = float(np.sqrt(0.5))
BODIES = {
    "robot0_link1": Inertial(3.0, (0.0, 0.0, -0.07), (0.3, 0.3, 0.3)),
    "robot0_link2": Inertial(3.0, (0.0, -0.1, 0.0), (0.3, 0.3, 0.3)),
    "robot0_link3": Inertial(2.0, (0.04, 0.0, -0.05), (0.2, 0.2, 0.2)),
    "robot0_link4": Inertial(2.0, (-0.04, 0.05, 0.0), (0.2, 0.2, 0.2)),
    "robot0_link5": Inertial(2.0, (0.0, 0.0, -0.15), (0.2, 0.2, 0.2)),
    "robot0_link6": Inertial(1.5, (0.06, 0.0, 0.0), (0.1, 0.1, 0.1)),
    "robot0_link7": Inertial(0.5, (0.0, 0.0, 0.08), (0.05, 0.05, 0.05)),
    "robot0_right_hand": Inertial(0.5, (0.0, 0.0, 0.0), (0.05, 0.05, 0.05)),
    "gripper0_right_right_gripper": Inertial(0.3, (0.0, 0.0, 0.17), (0.09, 0.07, 0.05), (_HALF, _HALF, 0.0, 0.0)),
    "gripper0_right_leftfinger": Inertial(0.1, (0.0, 0.0, 0.05), (0.01, 0.01, 0.005)),
    "gripper0_right_rightfinger": Inertial(0.1, (0.0, 0.0, 0.05), (0.01, 0.01, 0.005)),
}
# robosuite's fingertip bodies: inertia only here (our finger geoms stay where they are)
TIPS = {
    "gripper0_right_finger_joint1_tip": ("gripper0_right_leftfinger", (0.0, 0.0085, 0.056)),
    "gripper0_right_finger_joint2_tip": ("gripper0_right_rightfinger", (0.0, -0.0085, 0.056)),
}
TIP = Inertial(0.01, (0.0, 0.0, 0.0), (0.01, 0.01, 0.01), (0.0, 0.0, 0.0, 1.0))
# joint: (armature, damping, frictionloss)
JOINTS = {f"robot0_joint{i + 1}": (5.0 / (i + 1), 0.1 if i < 5 else 0.01, 0.1) for i in range(7)}
JOINTS.update({"gripper0_right_finger_joint1": (1.0, 100.0, 1.0), "gripper0_right_finger_joint2": (1.0, 100.0, 1.0)})
CTRL_RANGES = {f"robot0_torq_j{i + 1}": (-80.0, 80.0) if i < 5 else (-12.0, 12.0) for i in range(7)}
FORCE_RANGES = {"gripper0_right_gripper_finger_joint1": (-20.0, 20.0), "gripper0_right_gripper_finger_joint2": (-20.0, 20.0)}
OPTIONS = {"integrator": int(mujoco.mjtIntegrator.mjINT_EULER), "impratio": 20.0, "density": 1.2, "viscosity": 2e-5}


def has_robosuite_panda_names(model: mujoco.MjModel) -> bool:
    """Whether the scene's arm is a Panda named as robosuite names it (the bundled one, or robosuite's own)."""
    return all(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) >= 0 for name in BODIES) and all(
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) >= 0 for name in JOINTS)


def has_robosuite_dynamics(model: mujoco.MjModel) -> bool:
    """Whether the compiled model already has robosuite's Panda dynamics (e.g. an OSC-mode model_file)."""
    close = lambda a, b: bool(np.allclose(a, b, rtol=1e-5, atol=1e-9))  # noqa: E731 - MJCF keeps 6 digits
    for name, inertial in BODIES.items():
        body = model.body(name)
        if not (close(body.mass, inertial.mass) and close(body.ipos, inertial.pos) and close(body.inertia, inertial.inertia)):
            return False
    for name, values in JOINTS.items():
        dof = model.jnt_dofadr[model.joint(name).id]
        if not close((model.dof_armature[dof], model.dof_damping[dof], model.dof_frictionloss[dof]), values):
            return False
    if any(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) < 0 for name in TIPS):
        return False
    options = (int(model.opt.integrator), model.opt.impratio, model.opt.density, model.opt.viscosity)
    return close(options, tuple(OPTIONS.values()))


def with_robosuite_dynamics(scene: Scene) -> Scene:
    """``scene`` with robosuite's Panda dynamics: the same scene when it has them already or has no
    robosuite-named Panda, else a new one compiled from a patched copy of its spec."""
    if not has_robosuite_panda_names(scene.model) or has_robosuite_dynamics(scene.model):
        return scene
    spec = mujoco.MjSpec.from_string(scene.to_xml())
    for name, inertial in BODIES.items():
        _set_inertial(spec.body(name), inertial)
    for name, (parent, pos) in TIPS.items():
        if spec.body(name) is None:
            tip = spec.body(parent).add_body(name=name, pos=list(pos))
            _set_inertial(tip, TIP)
    for name, (armature, damping, friction) in JOINTS.items():
        joint = spec.joint(name)
        joint.armature, joint.frictionloss = armature, friction
        joint.damping = _damping(joint.damping, damping)
    for name, limits in CTRL_RANGES.items():
        spec.actuator(name).ctrlrange = list(limits)
    for name, limits in FORCE_RANGES.items():
        actuator = spec.actuator(name)
        if actuator is not None:
            actuator.forcerange = list(limits)
    spec.option.integrator = OPTIONS["integrator"]
    spec.option.impratio = OPTIONS["impratio"]
    spec.option.density = OPTIONS["density"]
    spec.option.viscosity = OPTIONS["viscosity"]
    return Scene.from_spec(spec)


def _damping(current: object, value: float) -> object:
    """The joint's damping with its linear coefficient set (MuJoCo 4 keeps a polynomial, MuJoCo 3 one number)."""
    if np.ndim(current) == 0:
        return value
    out = np.zeros(np.size(current))
    out[0] = value
    return out


def _set_inertial(body: mujoco.MjsBody, inertial: Inertial) -> None:
    body.explicitinertial = True
    body.mass = inertial.mass
    body.ipos = list(inertial.pos)
    body.iquat = list(inertial.quat)
    body.inertia = list(inertial.inertia)
    body.fullinertia = [np.nan] * 6
