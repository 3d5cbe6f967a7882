"""Put another robot into the Lift/Stack scenes in place of the bundled Panda, with MjSpec.

The robot's root body is attached at the scene's mount ``robot0_base`` with the prefix
``robot0_``, like the bundled Panda. Every composed robot gets a TCP site ``robot0_tcp`` and a
wrist camera ``robot0_eye_in_hand``, and the scene a ``home`` keyframe from the robot's own,
so the environment, tasks and recorder see the same names whatever the robot. Asset file paths
are made absolute before attaching, so a recorded ``model_file`` still finds its meshes.
"""

from __future__ import annotations

import contextlib
import importlib
import io
from collections.abc import Iterator
from pathlib import Path

import mujoco
import numpy as np

from mjteleop.errors import MjteleopError
from mjteleop.sim.assets import model_path
from mjteleop.sim.robot import PANDA, Robot
from mjteleop.sim.scene import Scene
from mjteleop.tasks import TASKS

PREFIX = "robot0_"
MOUNT = "robot0_base"
RENAMED_MOUNT = "robot0_mount"
TCP_SITE = "tcp"
WRIST_CAMERA = "eye_in_hand"
ROBOTS = ("panda", "menagerie-panda")
MENAGERIE_PANDA = "panda_mj_description"
PREFETCH = f"python -m robot_descriptions pull {MENAGERIE_PANDA}"
PANDA_TCP_OFFSET = 0.1034  # m from Franka's flange (Menagerie's hand frame) to the fingertip centre
# The wrist camera in the TCP frame: 6 cm to the side, 6.84 cm behind the TCP, looking along it.
WRIST_CAMERA_POS = np.array([0.06, 0.0, -0.0684])
WRIST_CAMERA_ROT = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
WRIST_CAMERA_FOVY = 75.0
# What belongs to an attached robot besides its bodies: elements the bundled Panda brings along.
_ROBOT_ELEMENTS = ("actuators", "tendons", "equalities", "sensors", "excludes", "pairs", "materials", "textures", "meshes")


class CompositionError(MjteleopError):
    """A robot file cannot be loaded or put into the scene."""


class RobotDescriptionError(MjteleopError):
    """robot_descriptions could not fetch a robot (no network and nothing in its cache)."""


def load_robot_spec(path: str | Path) -> mujoco.MjSpec:
    """Parse a robot MJCF with its asset file paths made absolute, so they resolve from anywhere."""
    path = Path(path).resolve()
    if not path.is_file():  # before MuJoCo, which would print its own warning line first
        raise CompositionError(f"{path}: {'is a folder, not an MJCF file' if path.is_dir() else 'no such file'}")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        raise CompositionError(f"{path}: {str(exc).splitlines()[0]}") from exc
    folder = path.parent
    dirs = {"meshes": spec.meshdir, "hfields": spec.meshdir, "skins": spec.meshdir, "textures": spec.texturedir}
    for kind, subdir in dirs.items():
        for element in getattr(spec, kind):
            if element.file:
                element.file = str((folder / subdir / element.file).resolve())
    spec.meshdir = ""
    spec.texturedir = ""
    return spec


def menagerie_panda_path() -> Path:
    """Menagerie's panda.xml from robot_descriptions' cache (fetched on first use)."""
    try:
        with _quiet():
            module = importlib.import_module(f"robot_descriptions.{MENAGERIE_PANDA}")
    except Exception as exc:  # git, network and file errors all mean the same here
        raise RobotDescriptionError(
            f"cannot fetch MuJoCo Menagerie's Panda through robot_descriptions ({type(exc).__name__}); pre-fetch it on "
            f"a machine with network: `{PREFETCH}`, then copy ~/.cache/robot_descriptions here or point "
            "ROBOT_DESCRIPTIONS_CACHE at it"
        ) from exc
    return Path(module.MJCF_PATH)


def menagerie_panda(path: str | Path) -> mujoco.MjSpec:
    """Menagerie's Panda (or a file of its structure) with a TCP site at the fingertip centre."""
    spec = load_robot_spec(path)
    hand = spec.body("hand")
    if hand is None:
        raise CompositionError(f"{path}: no body named 'hand'")
    hand.add_site(name=TCP_SITE, pos=[0.0, 0.0, PANDA_TCP_OFFSET], size=[0.005, 0.005, 0.005], group=3)
    return spec


def compose(scene_file: str | Path, robot: mujoco.MjSpec, ee_site: str = TCP_SITE) -> Scene:
    """The scene with its bundled Panda replaced by ``robot``; ``ee_site`` is the robot's end effector."""
    scene = mujoco.MjSpec.from_file(str(scene_file))
    _remove_bundled_panda(scene)
    robot.option = scene.option  # the scene's physics options rule; aligned, attaching reports no conflict
    standalone = _compile(robot)
    site = mujoco.mj_name2id(standalone, mujoco.mjtObj.mjOBJ_SITE, ee_site)
    if site < 0:
        raise CompositionError(f"the robot has no site named {ee_site!r}")
    body = robot.body(standalone.body(standalone.site_bodyid[site]).name)
    _add_tcp(robot, standalone, body, site, ee_site)
    _add_wrist_camera(robot, standalone, body, site)
    _name_geoms(robot)
    root = robot.body(standalone.body(_root_body(standalone, int(standalone.site_bodyid[site]))).name)
    mount = scene.body(MOUNT)
    if robot.body(MOUNT.removeprefix(PREFIX)) is not None:
        mount.name = RENAMED_MOUNT  # the robot brings its own robot0_base
    mount.add_frame().attach_body(root, PREFIX, "")
    for key in list(scene.keys):  # the robot's own keys, namespaced; the scene gets one home
        scene.delete(key)
    _add_home(scene, standalone)
    return Scene.from_spec(scene)


def task_scene(
    task: str, robot: str = "panda", robot_xml: str | Path | None = None, ee_site: str | None = None
) -> tuple[Scene | None, Robot]:
    """Scene and robot of a task: the bundled ones (None, PANDA), Menagerie's Panda, or any MJCF arm."""
    if task not in TASKS:
        raise CompositionError(f"unknown task {task!r}; choose one of: {', '.join(TASKS)}")
    scene_file = model_path(TASKS[task].scene)
    if robot_xml is not None:
        if ee_site is None:
            raise CompositionError("--robot-xml needs --ee-site, the robot's end-effector site")
        scene = compose(scene_file, load_robot_spec(robot_xml), ee_site)
        return scene, Robot(Path(robot_xml).stem, PREFIX + TCP_SITE)
    if robot == "panda":
        return None, PANDA
    if robot == "menagerie-panda":
        scene = compose(scene_file, menagerie_panda(menagerie_panda_path()))
        return scene, Robot("menagerie-panda", PREFIX + TCP_SITE, velocity_limits=PANDA.velocity_limits)
    raise CompositionError(f"unknown robot {robot!r}; choose one of: {', '.join(ROBOTS)}, or give --robot-xml")


# -- pieces ------------------------------------------------------------------------------------
def _compile(spec: mujoco.MjSpec) -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as exc:
        raise CompositionError(f"the robot does not compile: {str(exc).splitlines()[0]}") from exc


def _remove_bundled_panda(scene: mujoco.MjSpec) -> None:
    """Delete every element the bundled Panda brought into the scene (its prefixed names)."""
    panda = mujoco.MjSpec.from_file(str(model_path("panda")))
    for body in panda.worldbody.bodies:
        scene.delete(scene.body(PREFIX + body.name))
    for kind in _ROBOT_ELEMENTS:
        names = {PREFIX + element.name for element in getattr(panda, kind) if element.name}
        for element in list(getattr(scene, kind)):
            if element.name in names:
                scene.delete(element)
    main = scene.find_default(PREFIX + "main")
    if main is not None:
        scene.delete(main)
    for key in list(scene.keys):  # their qpos includes the Panda's joints
        scene.delete(key)


def _root_body(model: mujoco.MjModel, body: int) -> int:
    """The top-level body (child of the world) above ``body``."""
    while model.body_parentid[body] != 0:
        body = int(model.body_parentid[body])
    return body


def _add_tcp(robot: mujoco.MjSpec, model: mujoco.MjModel, body: mujoco.MjsBody, site: int, ee_site: str) -> None:
    """A site named ``tcp`` at the end effector (the end-effector site itself when so named)."""
    if ee_site == TCP_SITE:
        return
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, TCP_SITE) >= 0:
        raise CompositionError(f"the robot already has another site named {TCP_SITE!r}: pass it as the end-effector site")
    body.add_site(
        name=TCP_SITE, pos=model.site_pos[site].copy(), quat=model.site_quat[site].copy(), size=[0.005, 0.005, 0.005], group=3
    )


def _add_wrist_camera(robot: mujoco.MjSpec, model: mujoco.MjModel, body: mujoco.MjsBody, site: int) -> None:
    """robosuite's eye-in-hand camera beside the TCP, looking along it, unless the robot has one."""
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, WRIST_CAMERA) >= 0:
        return
    site_rot = np.zeros(9)
    mujoco.mju_quat2Mat(site_rot, model.site_quat[site])
    site_rot = site_rot.reshape(3, 3)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (site_rot @ WRIST_CAMERA_ROT).ravel())
    pos = model.site_pos[site] + site_rot @ WRIST_CAMERA_POS
    body.add_camera(name=WRIST_CAMERA, pos=pos, quat=quat, fovy=WRIST_CAMERA_FOVY)


def _name_geoms(robot: mujoco.MjSpec) -> None:
    """Name the robot's unnamed geoms, so the IK can list the hand's geoms to keep off obstacles."""
    for body in robot.bodies:
        for k, geom in enumerate(body.geoms):
            if not geom.name:
                geom.name = f"{body.name or 'body'}_geom{k}"


def _add_home(scene: mujoco.MjSpec, robot: mujoco.MjModel) -> None:
    """The scene's ``home`` key: the robot's own home (or its reference pose) and the scene's rest."""
    try:
        model = scene.compile()
    except ValueError as exc:
        raise CompositionError(f"the robot does not fit into the scene: {str(exc).splitlines()[0]}") from exc
    qpos, ctrl = model.qpos0.copy(), np.zeros(model.nu)
    key = mujoco.mj_name2id(robot, mujoco.mjtObj.mjOBJ_KEY, "home")
    robot_qpos = robot.key_qpos[key] if key >= 0 else robot.qpos0
    for j in range(robot.njnt):
        scene_joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, PREFIX + robot.joint(j).name)
        if scene_joint < 0:  # on a body of the robot's file that was not attached (its own table, say)
            continue
        width = _qpos_width(int(robot.jnt_type[j]))
        src, dst = robot.jnt_qposadr[j], model.jnt_qposadr[scene_joint]
        qpos[dst : dst + width] = robot_qpos[src : src + width]
        if robot.jnt_limited[j] and width == 1:
            qpos[dst] = np.clip(qpos[dst], *robot.jnt_range[j])
    for a in range(robot.nu):
        scene_act = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, PREFIX + robot.actuator(a).name)
        if scene_act < 0:
            continue
        ctrl[scene_act] = robot.key_ctrl[key, a] if key >= 0 else 0.0
    scene.add_key(name="home", qpos=qpos, ctrl=ctrl)


def _qpos_width(joint_type: int) -> int:
    return {int(mujoco.mjtJoint.mjJNT_FREE): 7, int(mujoco.mjtJoint.mjJNT_BALL): 4}.get(joint_type, 1)


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Swallow what robot_descriptions prints while cloning (progress bars, 'Cloning ...')."""
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        yield
