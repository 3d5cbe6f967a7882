"""Put another robot into the Lift/Stack scenes in place of the bundled Panda, with MjSpec.

The robot's root body is attached at the scene's mount ``robot0_base`` with the prefix
``robot0_``, like the bundled Panda: its own offset in its file is dropped (the root's origin sits
on the mount, its rotation is kept) and ``--robot-pos`` / ``--robot-yaw`` move and turn the mount.
A gripper from another file (``--gripper-xml``) is attached at the robot's flange first, with the
prefix ``gripper0_``, the way robosuite composes robots and grippers: the site or body ``--flange``
names, else Menagerie's ``attachment_site`` on the last link, robosuite's ``right_hand`` body,
the last link's only site, or the last link's frame, in that order. Every composed robot gets
a TCP site ``robot0_tcp`` and a wrist camera ``robot0_eye_in_hand``, and the scene a ``home``
keyframe (the robot's own, the given joints, or one found by IK: the end effector pointing down
above the table centre in the best-conditioned posture), so the environment, tasks and recorder
see the same names whatever the robot. Asset file paths are made absolute before attaching, so a
recorded ``model_file`` still finds its meshes.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import math
import warnings
import xml.etree.ElementTree as ElementTree
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np

from mjteleop.errors import MjteleopError
from mjteleop.paths import regular_file
from mjteleop.sim.home import find_home
from mjteleop.sim.arm import Arm, chain_joints, joint_actuators, subtree
from mjteleop.sim.assets import model_path
from mjteleop.sim.bundled import BUNDLED_FINGER, bundled_spec
from mjteleop.sim.robot import PANDA, Robot
from mjteleop.sim.scene import Scene
from mjteleop.tasks import TASKS

PREFIX = "robot0_"
MOUNT = "robot0_base"
RENAMED_MOUNT = "robot0_mount"
TCP_SITE = "tcp"
GRIPPER_PREFIX = "gripper0_"
FLANGE_SITE = "attachment_site"  # MuJoCo Menagerie's name for the flange
FLANGE_BODY = "right_hand"  # robosuite's arms carry their flange as this body (offset and turned from the last link)
# The automatic home: the end effector 20 cm above the table centre, pointing down (z down, x forward).
HOME_POSITION = np.array([0.0, 0.0, 1.0])
POINTING_DOWN = np.diag([1.0, -1.0, -1.0])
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
    if path.is_dir():  # before MuJoCo, which would print its own warning line first
        raise CompositionError(f"{path}: is a folder, not an MJCF file")
    regular_file(path, CompositionError)
    _check_includes(path)
    messages: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(messages.append)  # MuJoCo's "WARNING: ..." lines go into ours
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        said = f" (MuJoCo: {' '.join(messages[0].split())})" if messages else ""
        raise CompositionError(f"{path}: {str(exc).splitlines()[0]}{said}") from exc
    finally:
        mujoco.set_mju_user_warning(previous)
    for message in messages:
        if "NaN" in message:  # MuJoCo reads on after it: a NaN anywhere in a robot is never meant
            raise CompositionError(f"{path}: {' '.join(message.split())}")
        warnings.warn(f"{path.name}: {' '.join(message.split())}", stacklevel=2)
    folder = path.parent
    dirs = {"meshes": spec.meshdir, "hfields": spec.meshdir, "skins": spec.meshdir, "textures": spec.texturedir}
    for kind, subdir in dirs.items():
        for element in getattr(spec, kind):
            if element.file:
                element.file = str((folder / subdir / element.file).resolve())
    spec.meshdir = ""
    spec.texturedir = ""
    return spec


MAX_INCLUDE_DEPTH = 20


def _check_includes(path: Path, depth: int = 0) -> None:
    """Every ``<include file=...>`` names a regular file: an include of /dev/stdin or a FIFO would block the parser."""
    if depth > MAX_INCLUDE_DEPTH:
        raise CompositionError(f"{path}: includes nested more than {MAX_INCLUDE_DEPTH} deep")
    try:
        root = ElementTree.parse(path).getroot()
    except (ElementTree.ParseError, OSError, RecursionError):
        return  # MuJoCo's parser says what is wrong with it
    for include in root.iter("include"):
        name = include.get("file")
        if name:
            target = regular_file(path.parent / name, CompositionError, f"{path}: <include> ")
            _check_includes(target, depth + 1)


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


def compose(
    scene_file: str | Path,
    robot: mujoco.MjSpec,
    ee_site: str | None = TCP_SITE,
    *,
    ee_body: str | None = None,
    ee_offset: Sequence[float] | None = None,
    gripper: mujoco.MjSpec | None = None,
    pos: Sequence[float] | None = None,
    yaw: float = 0.0,
    home_qpos: Sequence[float] | None = None,
    flange: str | None = None,
    gripper_actuator: str | None = None,
) -> tuple[Scene, list[str]]:
    """The scene with its bundled Panda replaced by ``robot``, and notes on what was decided.

    The end effector is the robot's (or the attached gripper's) site ``ee_site``, or the frame of
    ``ee_body`` moved by ``ee_offset``. ``pos`` / ``yaw`` (deg) place the mount; ``flange`` (a
    site or body of the robot) is where ``gripper`` goes; ``gripper_actuator`` names the gripper's
    actuator where several could be it.
    """
    if flange is not None and gripper is None:
        raise CompositionError("--flange says where --gripper-xml attaches: add --gripper-xml PATH")
    with mujoco_warnings_once():
        return _compose(scene_file, robot, ee_site, ee_body, ee_offset, gripper, pos, yaw, home_qpos, flange,
                        gripper_actuator)


def _compose(scene_file: str | Path, robot: mujoco.MjSpec, ee_site: str | None, ee_body: str | None,
             ee_offset: Sequence[float] | None, gripper: mujoco.MjSpec | None, pos: Sequence[float] | None, yaw: float,
             home_qpos: Sequence[float] | None, flange: str | None,
             gripper_actuator: str | None) -> tuple[Scene, list[str]]:
    scene = mujoco.MjSpec.from_file(str(scene_file))
    _remove_bundled_panda(scene)
    robot.option = scene.option  # the scene's physics options rule; aligned, attaching reports no conflict
    notes: list[str] = []
    if not robot.actuators:
        raise CompositionError("the robot file has no actuators: mjteleop drives an arm through its actuators")
    if gripper is not None:
        gripper.option = robot.option  # likewise: no attach conflict to report
        notes.append(_attach_gripper(robot, gripper, flange))
    standalone = _compile(robot)
    body, site = _end_effector(robot, standalone, ee_site, ee_body)
    _require_actuated_chain(standalone, int(standalone.site_bodyid[site]) if site >= 0 else standalone.body(body.name).id,
                            ee_site or ee_body)
    if site >= 0:
        _add_tcp(robot, standalone, body, site, standalone.site(site).name)
        tcp_pos, tcp_quat = standalone.site_pos[site].copy(), standalone.site_quat[site].copy()
    else:
        tcp_pos, tcp_quat = np.asarray(ee_offset if ee_offset is not None else np.zeros(3), dtype=float), np.array([1.0, 0, 0, 0])
        body.add_site(name=TCP_SITE, pos=tcp_pos, size=[0.005, 0.005, 0.005], group=3)
    _add_wrist_camera(robot, standalone, body, tcp_pos, tcp_quat)
    _name_geoms(robot)
    root = robot.body(standalone.body(_root_body(standalone, standalone.body(body.name).id)).name)
    root.pos = np.zeros(3)  # the root's own offset in its file: the robot stands on the mount
    mount = scene.body(MOUNT)
    _place_mount(mount, pos, yaw)
    if robot.body(MOUNT.removeprefix(PREFIX)) is not None:
        mount.name = RENAMED_MOUNT  # the robot brings its own robot0_base
    _yield_cameras(scene, robot)
    mount.add_frame().attach_body(root, PREFIX, "")
    for key in list(scene.keys):  # the robot's own keys, namespaced; the scene gets one home
        scene.delete(key)
    notes.append(_add_home(scene, standalone, home_qpos, gripper_actuator))
    return Scene.from_spec(scene), notes


@dataclass(frozen=True)
class RobotOptions:
    """Which robot a task scene gets and where: what the CLI's robot flags fill in (the gymnasium envs reuse it)."""

    robot: str = "panda"  # one of ROBOTS, unless robot_xml is given
    robot_xml: str | Path | None = None
    ee_site: str | None = None
    ee_body: str | None = None
    ee_offset: Sequence[float] | None = None  # m in the ee_body's frame
    gripper_xml: str | Path | None = None
    gripper_open: str | None = None  # "low" or "high": which end of the gripper's ctrl range opens
    robot_pos: Sequence[float] | None = None  # the mount's world position (default robosuite's)
    robot_yaw: float = 0.0  # deg about world z
    home_qpos: Sequence[float] | None = None  # arm joints of the home pose
    flange: str | None = None  # the robot's site or body the gripper_xml attaches at (default: found)
    gripper_actuator: str | None = None  # the gripper's actuator, where several could be it (default: found)


def task_scene(task: str, options: RobotOptions = RobotOptions()) -> tuple[Scene | None, Robot, list[str]]:
    """Scene, robot and notes of a task: the bundled ones (None, PANDA), Menagerie's Panda, or any MJCF arm."""
    if task not in TASKS:
        raise CompositionError(f"unknown task {task!r}; choose one of: {', '.join(TASKS)}")
    scene_file = model_path(TASKS[task].scene)
    o = options
    _check_numbers(o)
    placement = dict(pos=o.robot_pos, yaw=o.robot_yaw, home_qpos=o.home_qpos)
    if o.robot_xml is not None:
        if (o.ee_site is None) == (o.ee_body is None):
            raise CompositionError("--robot-xml needs --ee-site NAME or --ee-body NAME, the robot's end effector")
        if o.ee_offset is not None and o.ee_body is None:
            raise CompositionError("--ee-offset goes with --ee-body")
        gripper = load_robot_spec(o.gripper_xml) if o.gripper_xml is not None else None
        scene, notes = compose(scene_file, load_robot_spec(o.robot_xml), o.ee_site, ee_body=o.ee_body,
                               ee_offset=o.ee_offset, gripper=gripper, flange=o.flange,
                               gripper_actuator=o.gripper_actuator, **placement)
        actuator = None if o.gripper_actuator is None else scene_actuator(scene.model, o.gripper_actuator)
        return scene, Robot(Path(o.robot_xml).stem, PREFIX + TCP_SITE, gripper_actuator=actuator,
                            gripper_open=o.gripper_open), notes
    if any(v is not None for v in (o.ee_site, o.ee_body, o.gripper_xml, o.flange, o.gripper_actuator)):
        raise CompositionError("--ee-site, --ee-body, --gripper-xml, --flange and --gripper-actuator go with --robot-xml")
    if o.robot == "panda":
        panda = replace(PANDA, gripper_open=o.gripper_open)
        if o.robot_pos is None and o.robot_yaw == 0.0 and o.home_qpos is None:
            return None, panda, []
        return _placed_panda(TASKS[task].scene, **placement), panda, []
    if o.robot == "menagerie-panda":
        scene, notes = compose(scene_file, menagerie_panda(menagerie_panda_path()), **placement)
        return scene, Robot("menagerie-panda", PREFIX + TCP_SITE, velocity_limits=PANDA.velocity_limits,
                            gripper_open=o.gripper_open), notes
    raise CompositionError(f"unknown robot {o.robot!r}; choose one of: {', '.join(ROBOTS)}, or give --robot-xml")


# How far the numbers of the robot options may go: beyond these a value is a typo, not a placement.
MAX_PLACEMENT = 10.0  # m from the world origin (the table is at it)
MAX_EE_OFFSET = 1.0  # m from the end-effector body
MAX_YAW = 360.0  # deg
MAX_JOINT = 100.0  # rad (or m) for an unlimited joint's home


def _check_numbers(o: RobotOptions) -> None:
    """Non-finite or absurd placement, yaw, offset and home values are refused before anything is built."""
    for flag, values, bound, unit in (("--robot-pos", o.robot_pos, MAX_PLACEMENT, " m"),
                                      ("--robot-yaw", None if o.robot_yaw is None else (o.robot_yaw,), MAX_YAW, " deg"),
                                      ("--ee-offset", o.ee_offset, MAX_EE_OFFSET, " m"),
                                      ("--home-qpos", o.home_qpos, MAX_JOINT, "")):
        if values is None:
            continue
        array = np.asarray(values, dtype=float)
        if not np.all(np.isfinite(array)):
            raise CompositionError(f"{flag} {','.join(f'{v:g}' for v in array)}: every value must be a finite number")
        if np.any(np.abs(array) > bound):
            raise CompositionError(f"{flag} {','.join(f'{v:g}' for v in array)}: each value must be within "
                                   f"+-{bound:g}{unit}")


def scene_actuator(model: mujoco.MjModel, name: str) -> str:
    """The composed scene's name of a robot or gripper actuator given as in its file (or as composed)."""
    for candidate in (name, PREFIX + name, PREFIX + GRIPPER_PREFIX + name):
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, candidate) >= 0:
            return candidate
    names = ", ".join(n for i in range(model.nu) if (n := model.actuator(i).name).startswith(PREFIX))
    raise CompositionError(f"--gripper-actuator {name!r}: the robot has no actuator of that name; its actuators: {names}")


def _placed_panda(name: str, pos: Sequence[float] | None, yaw: float, home_qpos: Sequence[float] | None) -> Scene:
    """The bundled scene with its mount moved or turned, or another home."""
    scene = bundled_spec(name)
    _place_mount(scene.body(MOUNT), pos, yaw)
    if home_qpos is not None:
        model = scene.compile()
        # the gripper is the bundled one (two finger servos): only the arm's joints matter here
        arm = Arm.find(model, PANDA.tcp_site, gripper_actuator=BUNDLED_FINGER, home_key=None)
        key = scene.key("home")
        qpos = np.array(key.qpos)
        qpos[arm.qpos_adr] = _checked_home(home_qpos, arm)
        key.qpos = qpos  # the controller writes the controls at reset
    return Scene.from_spec(scene)


def _place_mount(mount: mujoco.MjsBody, pos: Sequence[float] | None, yaw: float) -> None:
    if pos is not None:
        mount.pos = np.asarray(pos, dtype=float)
    if yaw:
        half = math.radians(yaw) / 2
        mount.quat = np.array([math.cos(half), 0.0, 0.0, math.sin(half)])


def _checked_home(home_qpos: Sequence[float], arm: Arm) -> np.ndarray:
    home = np.asarray(home_qpos, dtype=float)
    if home.shape != (arm.dof,):
        raise CompositionError(f"--home-qpos has {home.size} values; the arm has {arm.dof} joints")
    low, high = arm.joint_range.T
    if np.any(home < low) or np.any(home > high):
        raise CompositionError(f"--home-qpos {home.tolist()} is outside the joint limits")
    return home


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


def _yield_cameras(scene: mujoco.MjSpec, robot: mujoco.MjSpec) -> None:
    """The scene's robot cameras (``robot0_robotview``) give way to the robot's own of the same name: robosuite's
    arms carry theirs in their robot files."""
    own = {PREFIX + camera.name for camera in robot.cameras if camera.name}
    for camera in list(scene.cameras):
        if camera.name in own:
            scene.delete(camera)


def _root_body(model: mujoco.MjModel, body: int) -> int:
    """The top-level body (child of the world) above ``body``."""
    while model.body_parentid[body] != 0:
        body = int(model.body_parentid[body])
    return body


def _sites(model: mujoco.MjModel) -> str:
    names = [model.site(i).name for i in range(model.nsite) if model.site(i).name]
    return ", ".join(names) if names else "none"


def _end_effector(robot: mujoco.MjSpec, model: mujoco.MjModel, ee_site: str | None,
                  ee_body: str | None) -> tuple[mujoco.MjsBody, int]:
    """The body carrying the end effector and the site id (-1 for a body frame), by the user's names."""
    if ee_body is not None:
        for name in (ee_body, GRIPPER_PREFIX + ee_body):
            if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) > 0:
                return robot.body(name), -1
        bodies = ", ".join(model.body(i).name for i in range(1, model.nbody) if model.body(i).name)
        raise CompositionError(f"the robot has no body named {ee_body!r}; its bodies: {bodies}")
    assert ee_site is not None
    for name in (ee_site, GRIPPER_PREFIX + ee_site):
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
        if site >= 0:
            return robot.body(model.body(model.site_bodyid[site]).name), site
    raise CompositionError(f"the robot has no site named {ee_site!r}; its sites: {_sites(model)} (or use --ee-body NAME)")


def _require_actuated_chain(model: mujoco.MjModel, body: int, user_name: str | None) -> None:
    """The user's end effector must hang from actuated hinge or slide joints."""
    chain = chain_joints(model, body)
    if chain.size == 0 or np.all(joint_actuators(model, chain) < 0):
        where = model.body(body).name or f"body #{body}"
        raise CompositionError(
            f"{user_name!r} is on {where!r}, which no actuated hinge or slide joint moves; pick a site on the arm's "
            f"last link or beyond it (sites: {_sites(model)})"
        )


def _add_tcp(robot: mujoco.MjSpec, model: mujoco.MjModel, body: mujoco.MjsBody, site: int, ee_site: str) -> None:
    """A site named ``tcp`` at the end effector (the end-effector site itself when so named)."""
    if ee_site == TCP_SITE:
        return
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, TCP_SITE) >= 0:
        raise CompositionError(f"the robot already has another site named {TCP_SITE!r}: pass it as the end-effector site")
    body.add_site(
        name=TCP_SITE, pos=model.site_pos[site].copy(), quat=model.site_quat[site].copy(), size=[0.005, 0.005, 0.005], group=3
    )


def _add_wrist_camera(robot: mujoco.MjSpec, model: mujoco.MjModel, body: mujoco.MjsBody, tcp_pos: np.ndarray,
                      tcp_quat: np.ndarray) -> None:
    """robosuite's eye-in-hand camera beside the TCP, looking along it, unless the robot has one."""
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, WRIST_CAMERA) >= 0:
        return
    site_rot = np.zeros(9)
    mujoco.mju_quat2Mat(site_rot, tcp_quat)
    site_rot = site_rot.reshape(3, 3)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (site_rot @ WRIST_CAMERA_ROT).ravel())
    pos = tcp_pos + site_rot @ WRIST_CAMERA_POS
    body.add_camera(name=WRIST_CAMERA, pos=pos, quat=quat, fovy=WRIST_CAMERA_FOVY)


def _attach_gripper(robot: mujoco.MjSpec, gripper: mujoco.MjSpec, flange: str | None = None) -> str:
    """Attach the gripper of ``gripper``'s file at the robot's flange; returns a note saying where."""
    robot_model, gripper_model = _compile(robot), _compile(gripper)
    root = _gripper_root(gripper_model)
    part = gripper.body(gripper_model.body(root).name)
    part.pos = np.zeros(3)  # the gripper's mount frame goes onto the flange frame
    part.quat = np.array([1.0, 0.0, 0.0, 0.0])
    kind, name = _flange(robot_model, flange)
    if kind == "site":
        robot.site(name).attach_body(part, GRIPPER_PREFIX, "")
    else:
        robot.body(name).add_frame().attach_body(part, GRIPPER_PREFIX, "")
    return f"gripper: {gripper_model.body(root).name!r} and below attached at the robot's {kind} {name!r} (prefix {GRIPPER_PREFIX})"


def _flange(model: mujoco.MjModel, flange: str | None) -> tuple[str, str]:
    """("site" or "body", name) of where a gripper goes: the given name, else the conventions in order."""
    if flange is not None:
        for kind, obj in (("site", mujoco.mjtObj.mjOBJ_SITE), ("body", mujoco.mjtObj.mjOBJ_BODY)):
            if mujoco.mj_name2id(model, obj, flange) >= 0 and (kind == "site" or flange != model.body(0).name):
                return kind, flange
        bodies = ", ".join(model.body(i).name for i in range(1, model.nbody) if model.body(i).name)
        raise CompositionError(f"--flange {flange!r}: the robot has no site or body of that name; its sites: {_sites(model)}; "
                               f"its bodies: {bodies}")
    last = _last_link(model)
    sites = [i for i in range(model.nsite) if model.site_bodyid[i] == last]
    named = [i for i in sites if model.site(i).name == FLANGE_SITE]
    if named:
        return "site", FLANGE_SITE
    hand = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, FLANGE_BODY)
    if hand >= 0 and hand in subtree(model, last):
        return "body", FLANGE_BODY
    if len(sites) == 1 and model.site(sites[0]).name:
        return "site", model.site(sites[0]).name
    return "body", model.body(last).name


def _jointed(model: mujoco.MjModel) -> np.ndarray:
    """Per body: whether it or a body below it has a joint."""
    has = model.body_jntnum > 0
    for body in range(model.nbody - 1, 0, -1):
        if has[body]:
            has[model.body_parentid[body]] = True
    return has


def _last_link(model: mujoco.MjModel) -> int:
    """The deepest body of the robot's serial chain of actuated joints (where a gripper goes)."""
    actuated = set(joint_actuators(model, np.arange(model.njnt)).tolist()) - {-1}
    driven = {int(model.actuator_trnid[a, 0]) for a in actuated}
    deepest, depth = -1, -1
    for j in driven:
        body = int(model.jnt_bodyid[j])
        d = len(chain_joints(model, body))
        if d > depth:
            deepest, depth = body, d
    if deepest < 0:
        raise CompositionError("the robot has no actuated joint to attach a gripper after")
    return deepest


def _gripper_root(model: mujoco.MjModel) -> int:
    """The gripper's top body in its file: below the last arm joint above the palm (where the fingers branch)."""
    jointed = _jointed(model)
    body, path = 0, []
    while True:
        children = [c for c in range(1, model.nbody) if model.body_parentid[c] == body and jointed[c]]
        if len(children) != 1:
            break
        body = children[0]
        path.append(body)
    if len(children) < 2:
        raise CompositionError("the gripper file has no fingers: no body with two moving children")
    with_joints = [k for k, b in enumerate(path) if model.body_jntnum[b] > 0]
    return path[with_joints[-1] + 1] if with_joints else path[0]


def _name_geoms(robot: mujoco.MjSpec) -> None:
    """Name the robot's unnamed geoms, so the IK can list the hand's geoms to keep off obstacles."""
    for body in robot.bodies:
        for k, geom in enumerate(body.geoms):
            if not geom.name:
                geom.name = f"{body.name or 'body'}_geom{k}"


def _add_home(scene: mujoco.MjSpec, robot: mujoco.MjModel, home_qpos: Sequence[float] | None,
              gripper_actuator: str | None) -> str:
    """The scene's ``home`` key (given joints, the robot's own home, or one found by IK); returns the note."""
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
    gripper = None if gripper_actuator is None else scene_actuator(model, gripper_actuator)
    arm = Arm.find(model, PREFIX + TCP_SITE, gripper_actuator=gripper, home_key=None)
    if home_qpos is not None:
        qpos[arm.qpos_adr] = _checked_home(home_qpos, arm)
        note = "home: the given --home-qpos"
    elif key >= 0:
        note = "home: the robot's keyframe 'home'"
    else:
        orientation = 1.0 if arm.dof >= 6 else 0.0
        home = find_home(model, arm, HOME_POSITION, _mount_rotation(model) @ POINTING_DOWN, orientation_cost=orientation)
        qpos[arm.qpos_adr] = home.qpos
        note = (f"home: no keyframe, found one by IK (end effector {HOME_POSITION[2] - 0.8:.2f} m above the table centre, "
                f"pointing down; Jacobian conditioning {home.conditioning:.2f}); --home-qpos sets another")
    for j, a in zip(arm.joint_ids, arm.actuator_ids):  # position servos hold the home from the first step
        if a >= 0 and int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT) and model.actuator_biastype[a]:
            ctrl[a] = qpos[model.jnt_qposadr[j]]
    scene.add_key(name="home", qpos=qpos, ctrl=ctrl)
    return note


def _mount_rotation(model: mujoco.MjModel) -> np.ndarray:
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    name = RENAMED_MOUNT if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, RENAMED_MOUNT) >= 0 else MOUNT
    return data.xmat[model.body(name).id].reshape(3, 3).copy()


def _qpos_width(joint_type: int) -> int:
    return {int(mujoco.mjtJoint.mjJNT_FREE): 7, int(mujoco.mjtJoint.mjJNT_BALL): 4}.get(joint_type, 1)


@contextlib.contextmanager
def mujoco_warnings_once() -> Iterator[None]:
    """MuJoCo's warnings (printed by its C side and raised again in Python, two lines each) as one line, once each."""
    messages: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(messages.append)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            yield
    finally:
        mujoco.set_mju_user_warning(previous)
    messages += [str(w.message) for w in caught]
    lines = list(dict.fromkeys(" ".join(m.split()) for m in messages))
    for line in lines:
        if not any(other != line and other.startswith(line) for other in lines):  # the C side's is the first line
            warnings.warn(line, stacklevel=3)


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Swallow what robot_descriptions prints while cloning (progress bars, 'Cloning ...')."""
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        yield
