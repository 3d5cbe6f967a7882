"""robosuite's element names that the bundled Panda scenes have no real element for, as placeholders.

robosuite 1.5.2's playback looks up about 92 names in a model_file (``robosuite_names.txt`` in
the shared reference). The real ones (joints, actuators, finger pads, grip site, cameras) are
named so in ``models/*.xml``; what only robosuite's own models have (one visual geom per mesh
part, the mount's pedestal parts, the force-torque sensor, the axis sites) is added here as
inert placeholders: tiny invisible geoms without contacts or mass, invisible sites, sensors.
None of them changes the dynamics.
"""

from __future__ import annotations

import mujoco

ARM_PREFIX = "robot0_"
GRIPPER_PREFIX = "gripper0_right_"
OBJECT_BODY_SUFFIX = "_main"  # robosuite's object bodies: cube_main, cubeA_main, cubeB_main
MESH_GEOMS = 50  # robosuite's Panda has 50 visual mesh parts, named robot0_g0_vis .. robot0_g49_vis
MOUNT_GEOMS = ("fixed_mount0_torso_vis", "fixed_mount0_controller_box_col", "fixed_mount0_pedestal_feet_col",
               "fixed_mount0_pedestal_col")
# Sites on the gripper's eef body, as robosuite's panda_gripper.xml places them (its visualisation axes).
EEF_SITES = {
    "ee_x": ((0.1, 0.0, 0.0), (0.707105, 0.0, 0.707108, 0.0)),
    "ee_y": ((0.0, 0.1, 0.0), (0.707105, 0.707108, 0.0, 0.0)),
    "ee_z": ((0.0, 0.0, 0.1), (1.0, 0.0, 0.0, 0.0)),
    "grip_site_cylinder": ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)),
}
_TINY = [1e-4, 1e-4, 1e-4]
_INVISIBLE = [0.0, 0.0, 0.0, 0.0]


def _placeholder_geom(body: mujoco.MjsBody, name: str) -> None:
    body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=_TINY, rgba=_INVISIBLE, contype=0,
                  conaffinity=0, group=1, density=0.0, mass=0.0)


def _placeholder_site(body: mujoco.MjsBody, name: str, pos=(0.0, 0.0, 0.0), quat=(1.0, 0.0, 0.0, 0.0)) -> mujoco.MjsSite:
    return body.add_site(name=name, pos=list(pos), quat=list(quat), size=[0.005, 0.005, 0.005], rgba=_INVISIBLE, group=1)


def add_robosuite_names(spec: mujoco.MjSpec) -> None:
    """Add robosuite's names that ``spec`` (a bundled scene with its gripper attached) lacks."""
    for body in spec.bodies:  # robosuite's objects (cube_main, ...) carry a site at their centre
        if body.name.endswith(OBJECT_BODY_SUFFIX) and body.name != OBJECT_BODY_SUFFIX:
            _placeholder_site(body, body.name.removesuffix(OBJECT_BODY_SUFFIX) + "_default_site")
    link0 = spec.body(ARM_PREFIX + "link0")
    for k in range(MESH_GEOMS):
        _placeholder_geom(link0, f"{ARM_PREFIX}g{k}_vis")
    _placeholder_site(link0, ARM_PREFIX + "right_center")
    for name in MOUNT_GEOMS:
        _placeholder_geom(spec.worldbody, name)
    gripper = spec.body(GRIPPER_PREFIX + "right_gripper")
    ft_frame = _placeholder_site(gripper, GRIPPER_PREFIX + "ft_frame")
    eef = spec.body(GRIPPER_PREFIX + "eef")
    for name, (pos, quat) in EEF_SITES.items():
        _placeholder_site(eef, GRIPPER_PREFIX + name, pos, quat)
    for name, kind in (("force_ee", mujoco.mjtSensor.mjSENS_FORCE), ("torque_ee", mujoco.mjtSensor.mjSENS_TORQUE)):
        spec.add_sensor(name=GRIPPER_PREFIX + name, type=kind, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=ft_frame.name)
