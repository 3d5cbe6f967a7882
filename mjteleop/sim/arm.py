"""Where one robot arm lives in a compiled model: joints, actuators, TCP site and gripper."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from mjteleop.errors import MjteleopError

_ARM_JOINT_TYPES = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
DEFAULT_VELOCITY_LIMIT = np.pi  # rad/s, for joints whose model gives none


class ArmSpecError(MjteleopError):
    """The model has no arm matching the requested names, or the arm is ambiguous."""


def name2id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    """Id of a named element; raises :class:`ArmSpecError` saying what is missing."""
    idx = mujoco.mj_name2id(model, kind, name)
    if idx < 0:
        label = kind.name.removeprefix("mjOBJ_").lower()
        count = {"site": model.nsite, "body": model.nbody, "joint": model.njnt, "actuator": model.nu}.get(label, 0)
        names = [n for i in range(count) if (n := mujoco.mj_id2name(model, kind, i))]
        listed = f"; its {label}s: {', '.join(names[:40])}{' ...' if len(names) > 40 else ''}" if names else ""
        raise ArmSpecError(f"no {label} named {name!r} in the model{listed}")
    return idx


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, element: str | int) -> int:
    """An element's id from its name or its id (unnamed elements have only an id)."""
    return int(element) if isinstance(element, (int, np.integer)) else name2id(model, kind, element)


def mount_body(model: mujoco.MjModel, body: int) -> int:
    """The body the arm with first link ``body`` is mounted on: up from its parent through bodies without joints.

    In a task scene that is the mount the robot is attached to, so twists read in its frame move
    "forward" along the mount's x axis even when the model's own base is turned; on a mobile base
    it is the moving base itself.
    """
    mount = int(model.body_parentid[body])
    while mount != 0 and model.body_jntnum[mount] == 0 and model.body_parentid[mount] != 0:
        mount = int(model.body_parentid[mount])
    return mount


def subtree(model: mujoco.MjModel, root: int) -> set[int]:
    """Ids of body ``root`` and every body below it."""
    bodies = {root}
    for body in range(root + 1, model.nbody):
        if model.body_parentid[body] in bodies:
            bodies.add(body)
    return bodies


def actuator_joints(model: mujoco.MjModel, actuator: int) -> list[int]:
    """Joints an actuator moves: its own joint, or the joints of its fixed tendon."""
    trn = int(model.actuator_trntype[actuator])
    target = model.actuator_trnid[actuator, 0]
    if trn == int(mujoco.mjtTrn.mjTRN_JOINT):
        return [int(target)]
    if trn == int(mujoco.mjtTrn.mjTRN_TENDON):
        first, num = model.tendon_adr[target], model.tendon_num[target]
        wraps = range(first, first + num)
        return [int(model.wrap_objid[w]) for w in wraps if int(model.wrap_type[w]) == int(mujoco.mjtWrap.mjWRAP_JOINT)]
    return []


def chain_joints(model: mujoco.MjModel, body: int) -> np.ndarray:
    """Hinge and slide joints on the path from the world to ``body``, base first."""
    chain: list[int] = []
    while body > 0:
        first, num = int(model.body_jntadr[body]), int(model.body_jntnum[body])
        chain += [j for j in reversed(range(first, first + num)) if int(model.jnt_type[j]) in _ARM_JOINT_TYPES]
        body = int(model.body_parentid[body])
    return np.array(chain[::-1], dtype=int)


def joint_actuators(model: mujoco.MjModel, joint_ids: np.ndarray) -> np.ndarray:
    """The first actuator with a joint transmission on each joint; -1 where there is none."""
    drives: dict[int, int] = {}
    for act in range(model.nu):
        if int(model.actuator_trntype[act]) == int(mujoco.mjtTrn.mjTRN_JOINT):
            drives.setdefault(int(model.actuator_trnid[act, 0]), act)
    return np.array([drives.get(int(j), -1) for j in joint_ids], dtype=int)


def gripper_candidates(model: mujoco.MjModel, joint_ids: np.ndarray, actuator_ids: np.ndarray) -> list[int]:
    """Actuators, other than the arm's, that move only joints below the last arm joint: grippers."""
    hand_bodies = subtree(model, int(model.jnt_bodyid[joint_ids[-1]]))
    arm_joints = set(joint_ids.tolist())
    return [
        act
        for act in range(model.nu)
        if act not in actuator_ids
        and (moved := actuator_joints(model, act))
        and all(model.jnt_bodyid[j] in hand_bodies and j not in arm_joints for j in moved)
    ]


@dataclass(frozen=True)
class Arm:
    """Resolved indices of one arm, so the control loop never looks anything up by name.

    ``actuator_ids[i]`` drives ``joint_ids[i]``; -1 marks a joint without an actuator.
    ``gripper_actuator_id`` is -1 when the arm has no gripper. ``base_body_id`` is the mount
    (:func:`mount_body`), whose frame twists are read in. The end effector is the site
    ``tcp_site_id``, or, when that is -1, the frame of the body ``tcp_body_id``.
    """

    tcp_site_id: int
    base_body_id: int
    joint_ids: np.ndarray
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    actuator_ids: np.ndarray
    gripper_actuator_id: int
    joint_range: np.ndarray
    velocity_limits: np.ndarray
    home_qpos: np.ndarray
    tcp_body_id: int = -1

    @classmethod
    def find(
        cls,
        model: mujoco.MjModel,
        tcp_site: str | None,
        joints: Sequence[str | int] | None = None,
        gripper_actuator: str | int | None = None,
        velocity_limits: Sequence[float] | None = None,
        home_key: str | None = "home",
        tcp_body: str | None = None,
    ) -> Arm:
        """Resolve an arm from its TCP site (or a body's frame); joints and gripper are inferred when not given.

        Inferred joints are the hinge and slide joints on the path from the site's body to the
        world. The inferred gripper is the one actuator, outside the arm's own, that moves joints
        below the last arm joint.
        """
        if (tcp_site is None) == (tcp_body is None):
            raise ArmSpecError("name the end effector by exactly one of a site or a body")
        if tcp_site is not None:
            site = name2id(model, mujoco.mjtObj.mjOBJ_SITE, tcp_site)
            frame_body, ee_body, label = int(model.site_bodyid[site]), -1, f"site {tcp_site!r}"
        else:
            site = -1
            frame_body = ee_body = name2id(model, mujoco.mjtObj.mjOBJ_BODY, tcp_body)
            label = f"body {tcp_body!r}"
        if joints is None:
            joint_ids = chain_joints(model, frame_body)
        else:
            joint_ids = np.array([_id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints], dtype=int)
        if joint_ids.size == 0:
            raise ArmSpecError(f"no hinge or slide joints between {label} and the world")

        actuator_ids = joint_actuators(model, joint_ids)
        if gripper_actuator is not None:
            gripper = _id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, gripper_actuator)
        else:
            candidates = gripper_candidates(model, joint_ids, actuator_ids)
            if len(candidates) > 1:
                raise ArmSpecError(
                    f"several actuators could be the gripper ({', '.join(model.actuator(a).name for a in candidates)}): name one with --gripper-actuator NAME (gripper_actuator= in the API)"
                )
            gripper = candidates[0] if candidates else -1

        if velocity_limits is None:
            limits = np.full(joint_ids.size, DEFAULT_VELOCITY_LIMIT)
        else:
            limits = np.asarray(velocity_limits, dtype=float)
            if limits.shape != joint_ids.shape:
                raise ArmSpecError(f"{limits.size} velocity limits for {joint_ids.size} joints")

        qpos_adr = model.jnt_qposadr[joint_ids]
        key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, home_key) if home_key else -1
        home = (model.key_qpos[key] if key >= 0 else model.qpos0)[qpos_adr].copy()
        joint_range = model.jnt_range[joint_ids].copy()
        unlimited = ~model.jnt_limited[joint_ids].astype(bool)
        joint_range[unlimited] = (-np.inf, np.inf)
        return cls(
            tcp_site_id=site,
            base_body_id=mount_body(model, int(model.jnt_bodyid[joint_ids[0]])),
            joint_ids=joint_ids,
            qpos_adr=qpos_adr,
            dof_adr=model.jnt_dofadr[joint_ids],
            actuator_ids=actuator_ids,
            gripper_actuator_id=gripper,
            joint_range=joint_range,
            velocity_limits=limits,
            home_qpos=home,
            tcp_body_id=ee_body,
        )

    @property
    def frame_type(self) -> str:
        """mink's frame type of the end effector: "site" or "body"."""
        return "site" if self.tcp_site_id >= 0 else "body"

    def frame_name(self, model: mujoco.MjModel) -> str:
        """Name of the end-effector site or body in ``model``."""
        return model.site(self.tcp_site_id).name if self.tcp_site_id >= 0 else model.body(self.tcp_body_id).name

    def frame_pose(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) and rotation matrix (9,) of the end effector: views into ``data``."""
        if self.tcp_site_id >= 0:
            return data.site_xpos[self.tcp_site_id], data.site_xmat[self.tcp_site_id]
        return data.xpos[self.tcp_body_id], data.xmat[self.tcp_body_id]

    @property
    def dof(self) -> int:
        """Number of arm joints."""
        return int(self.joint_ids.size)
