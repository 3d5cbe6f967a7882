"""How the bundled scenes look: ``builtin`` (MJCF builtin textures only) or ``robosuite`` (robosuite's own meshes).

The builtin look is what ``models/*.xml`` draw: robosuite's table arena and the Panda in Franka's colours from
primitive shapes and MuJoCo's builtin textures, so a recorded ``model_file`` is one self-contained string.
The robosuite look dresses the same scene in robosuite 1.5.2's asset files (its Panda, gripper and mount
meshes, its floor, wall, table and cube textures), read from robosuite's ``models/assets`` folder (an
installed robosuite's, found without importing it, or a folder given): the primitive visual geoms give way
to robosuite's visual meshes, each in group 1 without contacts or mass. Collision geoms, bodies, joints and
inertias stay as they are, so the physics of both looks is the same.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from mjteleop.errors import MjteleopError
from mjteleop.robosuite.assets import installed_robosuite_assets
from mjteleop.robosuite.names import ARM_PREFIX, GRIPPER_PREFIX

BUILTIN, ROBOSUITE = "builtin", "robosuite"
LOOKS = (BUILTIN, ROBOSUITE)
MESH_PREFIX = "rs_"  # the robosuite look's meshes and materials: how a compiled model tells its look
# Which robosuite file dresses which of our bodies (prefix of ours); the bodies' frames are robosuite's.
ROBOT_FILE, GRIPPER_FILE, MOUNT_FILE, ARENA_FILE = (
    "robots/panda/robot.xml", "grippers/panda_gripper.xml", "bases/rethink_mount.xml", "arenas/table_arena.xml")
MOUNT_BODY = "pedestal"  # rethink_mount.xml's body with the visual pedestal mesh
MOUNT_OFFSET = (0.0, 0.0, 0.01)  # robosuite 1.5.2 puts the mount's base 1 cm above robot0_base (compiled Lift)
# Our arena materials and the table_arena.xml material that replaces each.
ARENA_MATERIALS = {"floor_mat": "floorplane", "walls_mat": "walls_mat", "table_mat": "table_ceramic",
                   "leg_mat": "table_legs_metal"}
# robosuite's cubes get their materials in Python (robosuite.utils.mjcf_utils.CustomMaterial), not from a file.
CUBE_TEXTURES = {"cube_red": "textures/red-wood.png", "cube_green": "textures/green-wood.png"}
# Our primitive visual geoms that robosuite's meshes replace (group 1, no contacts: none takes part in physics).
BUILTIN_MOUNT_GEOMS = ("fixed_mount0_pedestal_vis", "mount_feet_visual", "mount_top_visual")
VISUAL_MARK = "_visual"


class LookError(MjteleopError):
    """An unknown look, or robosuite's asset files are not where they were looked for."""


def check_look(look: str) -> str:
    """``look`` if it is one of :data:`LOOKS`."""
    if look not in LOOKS:
        raise LookError(f"unknown look {look!r}; choose one of: {', '.join(LOOKS)}")
    return look


def robosuite_assets(assets: Path | None = None) -> Path:
    """robosuite's ``models/assets`` folder: ``assets`` if given, else an installed robosuite's; one-line error if neither."""
    folder = assets if assets is not None else installed_robosuite_assets()
    if folder is None:
        raise LookError("--look robosuite: robosuite's assets were not found; pip install --no-deps robosuite==1.5.2, "
                        "or pass --assets DIR (robosuite/models/assets)")
    if not (folder / ROBOT_FILE).is_file():
        raise LookError(f"--assets {folder}: not robosuite's models/assets folder (no {ROBOT_FILE})")
    return folder


def look_of(model: mujoco.MjModel) -> str:
    """The look a compiled bundled scene was built with."""
    names = (model.mesh(i).name for i in range(model.nmesh))
    return ROBOSUITE if any(name.startswith(MESH_PREFIX) for name in names) else BUILTIN


def dress(spec: mujoco.MjSpec, look: str, assets: Path | None = None) -> None:
    """Give a bundled scene (``models/lift.xml``, ``stack.xml`` with robosuite's names) the look ``look``."""
    if check_look(look) == BUILTIN:
        return
    folder = robosuite_assets(assets)
    _Dresser(spec, folder).dress()


@dataclass
class _Dresser:
    """Puts robosuite's visual meshes and textures on a bundled scene, in place."""

    spec: mujoco.MjSpec
    folder: Path

    def dress(self) -> None:
        self._dress_bodies(ROBOT_FILE, ARM_PREFIX)
        self._dress_bodies(GRIPPER_FILE, GRIPPER_PREFIX)
        self._dress_mount()
        self._dress_arena()

    def _root(self, relative: str) -> ET.Element:
        try:
            return ET.parse(self.folder / relative).getroot()
        except (OSError, ET.ParseError) as exc:
            raise LookError(f"{self.folder / relative}: {exc}") from exc

    def _assets(self, root: ET.Element, relative: str, prefix: str) -> None:
        """Add the file's meshes and materials, renamed ``rs_<prefix><name>``, with absolute file paths."""
        base = (self.folder / relative).parent
        for mesh in root.iter("mesh"):
            if mesh.get("file") is not None:
                self.spec.add_mesh(name=MESH_PREFIX + prefix + mesh.get("name"), file=str((base / mesh.get("file")).resolve()))
        for material in root.iter("material"):
            _copy_material(self.spec.add_material(name=MESH_PREFIX + prefix + material.get("name")), material)

    def _dress_bodies(self, relative: str, prefix: str) -> None:
        """Each body of the file that the scene has (``prefix`` + name): our visual geoms out, the file's in."""
        root = self._root(relative)
        self._assets(root, relative, prefix)
        for body in root.find("worldbody").iter("body"):
            ours = self.spec.body(prefix + body.get("name"))
            visuals = [g for g in body.findall("geom") if _is_visual(g)]
            if ours is None or not visuals:
                continue
            offset = _offset(ours, body)
            for geom in list(ours.geoms):
                if VISUAL_MARK in geom.name and geom.contype == 0 and geom.conaffinity == 0:
                    self.spec.delete(geom)
            for k, geom in enumerate(visuals):
                self._visual_geom(ours, geom, prefix, offset, name=prefix + (geom.get("name") or f"{body.get('name')}_rsvis{k}"))

    def _visual_geom(self, body: mujoco.MjsBody, geom: ET.Element, prefix: str, offset: np.ndarray, name: str) -> None:
        """robosuite's visual mesh geom on ``body``: group 1, no contacts, no mass."""
        added = body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=MESH_PREFIX + prefix + geom.get("mesh"),
                              contype=0, conaffinity=0, group=1, density=0.0)
        added.pos = offset + _floats(geom.get("pos"), (0.0, 0.0, 0.0))
        added.quat = _floats(geom.get("quat"), (1.0, 0.0, 0.0, 0.0))
        if geom.get("material") is not None:
            added.material = MESH_PREFIX + prefix + geom.get("material")
        added.rgba = _floats(geom.get("rgba"), (0.5, 0.5, 0.5, 1.0))

    def _dress_mount(self) -> None:
        """robosuite's pedestal mesh in place of our cylinders and boxes."""
        root = self._root(MOUNT_FILE)
        prefix = "fixed_mount0_"
        self._assets(root, MOUNT_FILE, prefix)
        for name in BUILTIN_MOUNT_GEOMS:
            geom = self.spec.geom(name)
            if geom is not None:
                self.spec.delete(geom)
        pedestal = next(b for b in root.iter("body") if b.get("name") == MOUNT_BODY)
        base = self.spec.body(ARM_PREFIX + "base")
        for geom in pedestal.findall("geom"):
            if _is_visual(geom):
                self._visual_geom(base, geom, prefix, np.array(MOUNT_OFFSET), name=prefix + geom.get("name"))

    def _dress_arena(self) -> None:
        """robosuite's floor, wall, table and cube textures on our arena materials."""
        root = self._root(ARENA_FILE)
        base = (self.folder / ARENA_FILE).parent
        materials = {m.get("name"): m for m in root.iter("material")}
        textures = {t.get("name"): t for t in root.iter("texture")}
        for ours, theirs in ARENA_MATERIALS.items():
            material, element = self.spec.material(ours), materials[theirs]
            texture = textures[element.get("texture")]
            name = MESH_PREFIX + texture.get("name")
            self.spec.add_texture(name=name, type=_TEXTURE_TYPES[texture.get("type", "2d")],
                                  file=str((base / texture.get("file")).resolve()))
            self._retexture(material, name)
            _reset_material(material)
            _copy_material(material, element)
        for ours, relative in CUBE_TEXTURES.items():
            material = self.spec.material(ours)
            if material is None:
                continue
            name = MESH_PREFIX + ours
            self.spec.add_texture(name=name, type=mujoco.mjtTexture.mjTEXTURE_CUBE, file=str(self.folder / relative))
            self._retexture(material, name)

    def _retexture(self, material: mujoco.MjsMaterial, texture: str) -> None:
        """Point ``material`` at ``texture``; the builtin texture it had goes."""
        role = mujoco.mjtTextureRole.mjTEXROLE_RGB
        old = self.spec.texture(material.textures[role]) if material.textures[role] else None
        material.textures[role] = texture
        if old is not None:
            self.spec.delete(old)


_TEXTURE_TYPES = {"2d": mujoco.mjtTexture.mjTEXTURE_2D, "cube": mujoco.mjtTexture.mjTEXTURE_CUBE,
                  "skybox": mujoco.mjtTexture.mjTEXTURE_SKYBOX}


def _is_visual(geom: ET.Element) -> bool:
    return geom.get("type") == "mesh" and geom.get("contype") == "0" and geom.get("conaffinity") == "0" and geom.get("group") == "1"


def _floats(text: str | None, default: tuple[float, ...]) -> np.ndarray:
    return np.array([float(v) for v in text.split()] if text else default)


def _offset(ours: mujoco.MjsBody, theirs: ET.Element) -> np.ndarray:
    """Where robosuite's body frame is in ours: both have the same orientation, robosuite's may sit a little apart."""
    quat = _floats(theirs.get("quat"), (1.0, 0.0, 0.0, 0.0))
    if not np.allclose(quat / np.linalg.norm(quat), np.asarray(ours.quat) / np.linalg.norm(ours.quat), atol=1e-4):
        raise LookError(f"robosuite's body {theirs.get('name')} is turned from ours ({ours.name}): cannot dress it")
    delta = _floats(theirs.get("pos"), (0.0, 0.0, 0.0)) - np.asarray(ours.pos)
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, np.asarray(ours.quat, dtype=float) / np.linalg.norm(ours.quat))
    return rotation.reshape(3, 3).T @ delta


def _reset_material(material: mujoco.MjsMaterial) -> None:
    material.rgba, material.specular, material.shininess, material.reflectance = [1.0, 1.0, 1.0, 1.0], 0.5, 0.5, 0.0
    material.texrepeat, material.texuniform = [1.0, 1.0], False


def _copy_material(material: mujoco.MjsMaterial, element: ET.Element) -> None:
    """MJCF material attributes onto a spec material (MuJoCo's defaults where the file says nothing)."""
    for attribute in ("specular", "shininess", "reflectance"):
        if element.get(attribute) is not None:
            setattr(material, attribute, float(element.get(attribute)))
    if element.get("rgba") is not None:
        material.rgba = _floats(element.get("rgba"), ())
    if element.get("texrepeat") is not None:
        material.texrepeat = _floats(element.get("texrepeat"), ())
    if element.get("texuniform") is not None:
        material.texuniform = element.get("texuniform") == "true"


class LookTwin:
    """The same bundled scene in another look, posed as a physics model is: renders a recorded file's states anew.

    Only kinematics are copied (qpos, mocap poses) and the geom sizes a task draws per episode (the cubes), so
    the twin is never simulated; it must have the physics model's bodies where the physics model has them.
    """

    def __init__(self, model: mujoco.MjModel, name: str, look: str, assets: Path | None = None) -> None:
        from mjteleop.sim.bundled import bundled_scene  # bundled imports this module

        twin = bundled_scene(name, look, assets).model
        if twin.nq != model.nq or twin.nbody != model.nbody or not (
                np.allclose(twin.body_pos, model.body_pos) and np.allclose(twin.body_quat, model.body_quat)):
            raise LookError(f"--look {look}: this file's scene is not the bundled {name} scene (another robot or "
                            "placement); it renders in its own look only")
        for i in range(model.ngeom):  # the sizes of same-named primitives (the cubes); a mesh's size is its own
            other = mujoco.mj_name2id(twin, mujoco.mjtObj.mjOBJ_GEOM, model.geom(i).name) if model.geom(i).name else -1
            if other >= 0 and model.geom_type[i] == twin.geom_type[other] != mujoco.mjtGeom.mjGEOM_MESH:
                twin.geom_size[other] = model.geom_size[i]
        self.model, self.data = twin, mujoco.MjData(twin)

    def pose(self, data: mujoco.MjData) -> mujoco.MjData:
        """The twin's data in the pose of ``data``: what to render."""
        twin = self.data
        twin.qpos[:] = data.qpos
        twin.mocap_pos[:], twin.mocap_quat[:] = data.mocap_pos, data.mocap_quat
        mujoco.mj_kinematics(self.model, twin)
        mujoco.mj_camlight(self.model, twin)
        return twin
