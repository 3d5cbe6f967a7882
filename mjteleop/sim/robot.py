"""How a robot sits in a scene: its TCP site, joint velocity limits and the hand the IK protects."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco

from mjteleop.sim.arm import Arm, subtree


@dataclass(frozen=True)
class Robot:
    """Names that tie a robot model to mjteleop; everything else is inferred from the model."""

    name: str
    tcp_site: str
    velocity_limits: tuple[float, ...] | None = None
    joints: tuple[str, ...] | None = None
    gripper_actuator: str | None = None


def hand_geoms(model: mujoco.MjModel, arm: Arm) -> list[str]:
    """Named colliding geoms on the last arm link and below: what the IK keeps off the table."""
    bodies = subtree(model, int(model.jnt_bodyid[arm.joint_ids[-1]]))
    return [
        model.geom(g).name
        for g in range(model.ngeom)
        if model.geom_bodyid[g] in bodies and model.geom(g).name and (model.geom_contype[g] or model.geom_conaffinity[g])
    ]


# The bundled Panda (models/panda.xml with panda_gripper.xml) as the scenes attach it, with Franka's
# velocity limits; its end effector is robosuite's grip site, so actions mean what OSC_POSE deltas mean.
PANDA = Robot("panda", "gripper0_right_grip_site", velocity_limits=(2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61))
