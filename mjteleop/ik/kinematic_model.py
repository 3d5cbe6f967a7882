"""A copy of a scene reduced to what differential IK needs: the arm's joints and the geometry."""

from __future__ import annotations

from collections.abc import Iterable

import mujoco


def kinematic_model(spec: mujoco.MjSpec, keep_joints: Iterable[str]) -> mujoco.MjModel:
    """Compile ``spec`` with every joint but ``keep_joints`` welded and no actuation.

    The IK's quadratic program then has one variable per arm joint instead of one per scene
    dof (free cubes add six each), which makes each solve cheaper without changing its result.
    """
    keep = set(keep_joints)
    reduced = spec.copy()
    for kind in ("actuators", "sensors", "tendons", "equalities", "keys", "excludes", "pairs"):
        for element in list(getattr(reduced, kind)):
            reduced.delete(element)
    for joint in list(reduced.joints):
        if joint.name not in keep:
            reduced.delete(joint)
    return reduced.compile()
