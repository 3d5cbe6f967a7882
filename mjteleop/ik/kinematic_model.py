"""A copy of a scene reduced to what differential IK needs: the arm's joints and the geometry."""

from __future__ import annotations

from collections.abc import Iterable

import mujoco

# Elements the IK never reads: no dynamics, no rendering.
_UNUSED = ("actuators", "sensors", "tendons", "equalities", "keys", "excludes", "pairs", "cameras", "lights")


def kinematic_model(
    spec: mujoco.MjSpec,
    keep_joints: Iterable[str],
    geoms: Iterable[str] | None = None,
    sites: Iterable[str] | None = None,
) -> mujoco.MjModel:
    """Compile ``spec`` with every joint but ``keep_joints`` welded and no actuation.

    The IK's quadratic program then has one variable per arm joint instead of one per scene
    dof (free cubes add six each), which makes each solve cheaper without changing its result.
    With ``geoms`` (the collision limit's geoms) and ``sites`` (the end-effector frame), every
    other geom and site goes too, and so does every body that then carries nothing the IK
    reads and no mass: visual meshes, placeholders, the cubes. What stays keeps its name and
    pose, and the arm's kinematics, Jacobians and geom distances are the same floats as on
    the whole scene (mass decides the frame MuJoCo's Jacobians are taken in, so the masses
    of the arm's tree stay; a body whose inertia comes from its geoms keeps its geoms).
    """
    keep = set(keep_joints)
    reduced = spec.copy()
    for kind in _UNUSED:
        for element in list(getattr(reduced, kind)):
            reduced.delete(element)
    for joint in list(reduced.joints):
        if joint.name not in keep:
            reduced.delete(joint)
    if geoms is not None or sites is not None:
        _prune(reduced, None if geoms is None else set(geoms), None if sites is None else set(sites))
    return reduced.compile()


def _prune(spec: mujoco.MjSpec, geoms: set[str] | None, sites: set[str] | None) -> None:
    """Drop the geoms and sites not named (None keeps all of a kind), then the bodies left empty.

    MuJoCo's discard_visual drops geoms that collide with nothing in one pass (with the meshes,
    materials and textures only they use), where deleting a hundred geoms one by one takes
    long: the geoms to drop are made non-colliding first, and the ones that stay but do not
    collide are shielded from it and restored.
    """
    inferred = _inertia_from_geoms(spec)
    if sites is not None:
        for site in list(spec.sites):
            if site.name not in sites:
                spec.delete(site)
    if geoms is not None:
        shielded = []
        for geom in spec.geoms:
            stays = geom.name in geoms or (geom.parent.name in inferred and _counts_for_inertia(spec, geom))
            if not stays:
                geom.contype = geom.conaffinity = 0
            elif not (geom.contype or geom.conaffinity):
                shielded.append(geom)
                geom.contype = 1
        spec.discard_visual()
        for geom in shielded:
            geom.contype = 0
    arm_trees = {_top(body).name for body in spec.bodies if body.joints}
    for body in reversed(list(spec.bodies)[1:]):  # children before parents
        if body.geoms or body.sites or body.joints or body.bodies:
            continue
        if _top(body).name in arm_trees and body.explicitinertial and body.mass > 0:
            continue  # the masses of the arm's tree set the point MuJoCo's Jacobians are taken about
        spec.delete(body)


def _top(body: mujoco.MjsBody) -> mujoco.MjsBody:
    """The top-level body (child of the world) above ``body``."""
    while body.parent.name != "world":
        body = body.parent
    return body


def _inertia_from_geoms(spec: mujoco.MjSpec) -> set[str]:
    """Bodies whose mass the compiler takes from their geoms (their geoms must stay)."""
    mode = spec.compiler.inertiafromgeom
    if mode == mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE:
        return set()
    every = mode == mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_TRUE
    return {body.name for body in list(spec.bodies)[1:] if every or not body.explicitinertial}


def _counts_for_inertia(spec: mujoco.MjSpec, geom: mujoco.MjsGeom) -> bool:
    """Whether a geom adds mass to its body (its group is in the compiler's inertia group range)."""
    low, high = spec.compiler.inertiagrouprange
    return low <= geom.group <= high and (geom.mass > 0 or geom.density > 0 or geom.mass < 0)
