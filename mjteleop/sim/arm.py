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


def _name2id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    idx = mujoco.mj_name2id(model, kind, name)
    if idx < 0:
        label = kind.name.removeprefix("mjOBJ_").lower()
        raise ArmSpecError(f"no {label} named {name!r} in the model")
    return idx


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


@dataclass(frozen=True)
class Arm:
    """Resolved indices of one arm, so the control loop never looks anything up by name.

    ``actuator_ids[i]`` drives ``joint_ids[i]``; -1 marks a joint without an actuator.
    ``gripper_actuator_id`` is -1 when the arm has no gripper.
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

    @classmethod
    def find(
        cls,
        model: mujoco.MjModel,
        tcp_site: str,
        joints: Sequence[str] | None = None,
        gripper_actuator: str | None = None,
        velocity_limits: Sequence[float] | None = None,
        home_key: str | None = "home",
    ) -> Arm:
        """Resolve an arm from its TCP site; joints and gripper are inferred when not given.

        Inferred joints are the hinge and slide joints on the path from the site's body to the
        world. The inferred gripper is the one actuator, outside the arm's own, that moves joints
        below the site's body.
        """
        site = _name2id(model, mujoco.mjtObj.mjOBJ_SITE, tcp_site)
        if joints is None:
            chain = []
            body = int(model.site_bodyid[site])
            while body > 0:
                first, num = int(model.body_jntadr[body]), int(model.body_jntnum[body])
                chain += [j for j in reversed(range(first, first + num)) if int(model.jnt_type[j]) in _ARM_JOINT_TYPES]
                body = int(model.body_parentid[body])
            joint_ids = np.array(chain[::-1], dtype=int)
        else:
            joint_ids = np.array([_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints], dtype=int)
        if joint_ids.size == 0:
            raise ArmSpecError(f"no hinge or slide joints between site {tcp_site!r} and the world")

        drives = {}
        for act in range(model.nu):
            if int(model.actuator_trntype[act]) == int(mujoco.mjtTrn.mjTRN_JOINT):
                drives.setdefault(int(model.actuator_trnid[act, 0]), act)
        actuator_ids = np.array([drives.get(int(j), -1) for j in joint_ids], dtype=int)

        hand_bodies = subtree(model, int(model.jnt_bodyid[joint_ids[-1]]))
        if gripper_actuator is not None:
            gripper = _name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, gripper_actuator)
        else:
            arm_joints = set(joint_ids.tolist())
            candidates = [
                act
                for act in range(model.nu)
                if act not in actuator_ids
                and (moved := actuator_joints(model, act))
                and all(model.jnt_bodyid[j] in hand_bodies and j not in arm_joints for j in moved)
            ]
            if len(candidates) > 1:
                raise ArmSpecError(
                    f"several actuators could be the gripper ({', '.join(model.actuator(a).name for a in candidates)}): name one"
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
            base_body_id=int(model.body_parentid[model.jnt_bodyid[joint_ids[0]]]),
            joint_ids=joint_ids,
            qpos_adr=qpos_adr,
            dof_adr=model.jnt_dofadr[joint_ids],
            actuator_ids=actuator_ids,
            gripper_actuator_id=gripper,
            joint_range=joint_range,
            velocity_limits=limits,
            home_qpos=home,
        )

    @property
    def dof(self) -> int:
        """Number of arm joints."""
        return int(self.joint_ids.size)
