"""Embed the IK teleop in any MuJoCo model: a device command in, the arm's ``data.ctrl`` out."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import replace

import mujoco
import numpy as np

from mjteleop.command import Command
from mjteleop.ik.kinematic_model import kinematic_model
from mjteleop.ik.pose_target import Leash, PoseTarget, Workspace
from mjteleop.ik.solver import IKSettings
from mjteleop.ik.teleop import TeleopIK
from mjteleop.sim.actuation import (
    JointDriver,
    PDGains,
    TorqueDriver,
    compensates_gravity,
    driver_type,
    make_driver,
)
from mjteleop.sim.arm import Arm, ArmSpecError, actuator_joints, chain_joints, gripper_candidates, joint_actuators, name2id
from mjteleop.sim.gripper import infer_open_ends, parse_open_ends
from mjteleop.sim.native import drive_tendons
from mjteleop.sim.robot import hand_geoms

log = logging.getLogger("mjteleop")

CONTROL_DT = 0.05  # s, robosuite's 20 Hz control rate
FULL_POSE_DOF = 6  # arms with fewer joints track position only (orientation weighted down)
REDUCED_ORIENTATION_WEIGHT = 0.05  # of the orientation cost, for arms with fewer than 6 joints


class TeleopController:
    """Drives one arm's end effector from device commands, inside the caller's own simulation loop.

    Built from a compiled model and the end effector's ``site`` (or ``body``); the arm joints
    are the hinge and slide joints from there to the world, the gripper the actuators that move
    only joints below the last arm joint; both can be named instead. Which end of each gripper's
    ctrl range opens is found by moving the fingers (``gripper_open="low"|"high"`` overrides it).
    The home posture the IK leans toward is ``home_qpos``, else the ``home_key`` keyframe, else the
    joints at reset. Arms with fewer than 6 joints track the position and only weakly the
    orientation. Twists are read in the frame of the arm's mount (the top-level body above it).
    Pass the model's ``spec``
    to let the IK work on a reduced model with every other joint welded (faster, and required
    when a joint that moves the end effector is not driven). :meth:`summary` says what was
    found and what is left unused.

    Each control step (``control_dt``) :meth:`apply` runs the IK toward the command and writes
    ``data.ctrl``; it never steps physics. Before each ``mj_step`` :meth:`update` rewrites the
    arm's controls for the current state, ramping the joint targets across the substeps: that
    is optional for position servos and required for torque motors, whose PD with gravity
    compensation depends on the state. :meth:`step` does all of it and steps physics itself.
    Torque motors of a model built by :func:`mjteleop.sim.native.native_model` (as ``TeleopEnv``
    builds its own) get that PD from MuJoCo's own actuators, so :meth:`update` only writes the next
    row of a ramp computed once per control step (``gains.driver == "native"``, the default).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        site: str | None = None,
        *,
        body: str | None = None,
        spec: mujoco.MjSpec | None = None,
        joints: Sequence[str] | None = None,
        gripper: str | Sequence[str] | None = None,
        control_dt: float = CONTROL_DT,
        velocity_limits: Sequence[float] | None = None,
        home_key: str = "home",
        home_qpos: Sequence[float] | None = None,
        gripper_open: str | Sequence[str] | None = None,
        workspace: Workspace = Workspace(),
        leash: Leash = Leash(),
        ik_settings: IKSettings = IKSettings(),
        obstacle_geoms: Sequence[str] = (),
        gravity_compensation: bool = True,
        gains: PDGains = PDGains(),
    ) -> None:
        self.model = model
        self.control_dt = control_dt
        self.substeps = max(1, round(control_dt / model.opt.timestep))
        self.gravity_compensation = gravity_compensation
        self.gains = gains
        notes: list[str] = []
        chain = chain_joints(model, _frame_body(model, site, body))
        joint_ids = arm_joint_ids(model, site, body=body, joints=joints)
        held = [int(j) for j in chain if j not in set(joint_ids.tolist())]
        for j in held:
            why = "has no actuator" if joint_actuators(model, np.array([j]))[0] < 0 else "is not one of the arm joints"
            notes.append(f"joint {model.joint(j).name} moves the end effector but {why}: the IK holds it fixed")
        if held and spec is None:
            raise ArmSpecError(
                f"joint {model.joint(held[0]).name} moves the end effector but is not driven; "
                "pass spec= so the IK can hold it fixed"
            )
        joint_names = [model.joint(j).name for j in joint_ids]
        if not all(joint_names):
            raise ArmSpecError("the IK finds joints by name (mink): name every arm joint in the model")
        grippers = self._grippers(model, joint_ids, gripper)
        self.arm = Arm.find(
            model,
            site,
            joints=joint_ids.tolist(),
            gripper_actuator=grippers[0] if grippers else None,
            velocity_limits=velocity_limits,
            home_key=home_key,
            tcp_body=body,
        )
        self.gripper_ids = grippers
        self.driver_type = driver_type(model, self.arm)
        self.native = self.driver_type is TorqueDriver and gains.driver == "native" and drive_tendons(model, self.arm) is not None
        if gains.driver == "native" and not self.native:  # what runs, as recordings store it
            self.gains = replace(gains, driver="python")
        key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, home_key)
        if home_qpos is not None:
            home = np.asarray(home_qpos, dtype=float)
            if home.shape != (self.arm.dof,):
                raise ArmSpecError(f"home_qpos has {home.size} values; the arm has {self.arm.dof} joints")
            self.arm = replace(self.arm, home_qpos=home)
            self.home_source = "home_qpos"
        else:
            self.home_source = f"keyframe {home_key!r}" if key >= 0 else "the joints at reset"
        self.posture_from_home = home_qpos is not None or key >= 0
        if gripper_open is not None:
            self.gripper_open = parse_open_ends(gripper_open, len(grippers))
        else:
            self.gripper_open = infer_open_ends(model, grippers, self.arm, key)
        if self.arm.dof < FULL_POSE_DOF:
            ik_settings = replace(ik_settings, orientation_cost=ik_settings.orientation_cost * REDUCED_ORIENTATION_WEIGHT)
            self.orientation_mode = (f"weighted ({self.arm.dof} joints < {FULL_POSE_DOF}: position first, orientation "
                                     f"cost {ik_settings.orientation_cost:g})")
        else:
            self.orientation_mode = "full pose"
        hand = hand_geoms(model, self.arm) if obstacle_geoms else []
        ik_model = kinematic_model(spec, joint_names, [*hand, *obstacle_geoms], [site] if site else []) if spec is not None else model
        self.ik = TeleopIK(
            model,
            self.arm,
            control_dt,
            ik_model=ik_model,
            settings=ik_settings,
            workspace=workspace,
            leash=leash,
            hand_geoms=hand,
            obstacle_geoms=obstacle_geoms,
        )
        used = set(self.arm.actuator_ids.tolist()) | set(grippers)
        for act in range(model.nu):
            if act not in used:
                moved = ", ".join(model.joint(j).name for j in actuator_joints(model, act)) or "no joint"
                notes.append(f"actuator {model.actuator(act).name or f'#{act}'} (moves {moved}) is not used")
        if obstacle_geoms and not hand:
            notes.append("no named colliding geom on the hand: obstacle avoidance is off")
        self._summary = self._describe(spec is not None, ik_model, hand, notes)
        self.driver: JointDriver | None = None
        self._data: mujoco.MjData | None = None
        self._updates = 0
        self._warned = False
        log.info("%s", self._summary)

    # -- control loop ----------------------------------------------------------------------
    def reset(self, data: mujoco.MjData, gripper: float = -1.0) -> None:
        """Bind to ``data``: hold the current joints, target the current end-effector pose."""
        model = self.model
        mujoco.mj_forward(model, data)
        solver = self.ik.solver
        if solver.model is model:  # full-model IK: every other joint where it really is
            solver.configuration.update(data.qpos)
        q = data.qpos[self.arm.qpos_adr]
        posture = solver.configuration.q.copy() if solver.model is model else solver.model.qpos0.copy()
        posture[solver.arm.qpos_adr] = self.arm.home_qpos if self.posture_from_home else q
        solver.posture_task.set_target(posture)
        targets = self.ik.reset(data)
        if data is not self._data:
            self.driver = make_driver(
                model, data, self.arm, self.substeps, self.gravity_compensation, self.gains, self.gripper_ids,
                [end.ctrl(model, g) for end, g in zip(self.gripper_open, self.gripper_ids)],
            )
            self._data = data
        self.driver.reset(targets, gripper)
        self._updates = self.substeps

    def apply(self, data: mujoco.MjData, command: Command) -> np.ndarray:
        """One control step: move the target by ``command``, solve the IK, write ``data.ctrl``.

        Returns the new arm joint targets. Physics is not stepped; the arm's controls written
        here hold the new targets from the current state (see :meth:`update`).
        """
        driver = self._bound(data)
        if driver.state_dependent and self._updates == 0 and not self._warned:
            log.warning("%s: call update(data) before every mj_step, or use step()", self.driver_type.__name__)
            self._warned = True
        mujoco.mj_kinematics(self.model, data)
        targets = self.ik.step(data, command.twist, command.target)
        driver.set_gripper(command.gripper)
        driver.begin(targets)
        driver.write(targets)
        self._updates = 0
        return targets

    def update(self, data: mujoco.MjData) -> None:
        """Before each ``mj_step``: the arm's controls for the current state and the next ramp point."""
        self._bound(data).advance()
        self._updates += 1

    def step(self, data: mujoco.MjData, command: Command) -> np.ndarray:
        """One control step including physics: IK, then ``substeps`` ramped ``mj_step`` calls."""
        driver = self._bound(data)
        mujoco.mj_kinematics(self.model, data)
        targets = self.ik.step(data, command.twist, command.target)
        driver.step(targets, command.gripper)
        mujoco.mj_kinematics(self.model, data)
        self._updates = self.substeps
        return targets

    def snapshot(self) -> tuple:
        """Everything of the controller that its next steps depend on (IK and driver), for rewind.

        The simulation's own state is the caller's: take it with ``mj_getState`` and
        ``mjSTATE_INTEGRATION``, and restore it before :meth:`restore`.
        """
        return self.ik.snapshot(), self._bound(self._data).snapshot(), self._updates

    def restore(self, data: mujoco.MjData, state: tuple) -> None:
        """Go back to a state taken by :meth:`snapshot`; ``data`` already holds the restored physics."""
        ik, driver, self._updates = state
        self.ik.restore(ik)
        self._bound(data).restore(driver)
        mujoco.mj_kinematics(self.model, data)  # as step() leaves it: poses of the restored state

    # -- what it found ---------------------------------------------------------------------
    @property
    def target(self) -> PoseTarget:
        """The end-effector pose the operator steers (world frame)."""
        return self.ik.target

    def summary(self) -> str:
        """What the controller found in the model, how it drives it, and what it leaves unused."""
        return self._summary

    def _bound(self, data: mujoco.MjData) -> JointDriver:
        if self.driver is None or data is not self._data:
            raise RuntimeError("call reset(data) with this MjData first")
        return self.driver

    @staticmethod
    def _grippers(model: mujoco.MjModel, joint_ids: np.ndarray, gripper: str | Sequence[str] | None) -> list[int]:
        if isinstance(gripper, str):
            return [name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, gripper)]
        if gripper is not None:
            return [name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, g) for g in gripper]
        candidates = gripper_candidates(model, joint_ids, joint_actuators(model, joint_ids))
        if len(candidates) > 1:
            # Several candidates are one gripper only when each drives its own single finger joint.
            moved = [actuator_joints(model, a) for a in candidates]
            if any(len(m) != 1 for m in moved) or len({m[0] for m in moved}) != len(moved):
                names = ", ".join(model.actuator(a).name or f"#{a}" for a in candidates)
                raise ArmSpecError(f"several actuators could be the gripper ({names}): name them with gripper= (--gripper-actuator NAME on the command line)")
        return candidates

    def _describe(self, reduced: bool, ik_model: mujoco.MjModel, hand: list[str], notes: list[str]) -> str:
        model, arm = self.model, self.arm
        joints = ", ".join(model.joint(j).name for j in arm.joint_ids)
        actuators = ", ".join(model.actuator(a).name or f"#{a}" for a in arm.actuator_ids)
        if self.driver_type is TorqueDriver:
            how = ("run by MuJoCo's actuators on drive tendons, scaled per control step where a motor saturates" if self.native
                   else "in Python every physics step")
            drive = (
                f"torque motors ({actuators}): joint PD at {self.gains.frequency:g} Hz, damping ratio "
                f"{self.gains.damping_ratio:g}, with gravity compensation, {how}"
            )
        else:
            if not self.gravity_compensation:
                gravity = "no gravity feed-forward"
            elif compensates_gravity(model, arm):
                gravity = "the model's gravcomp holds gravity"
            else:
                gravity = "with gravity feed-forward"
            drive = f"position servos ({actuators}), {gravity}"
        if self.gripper_ids:
            ranges = "; ".join(
                f"{model.actuator(g).name or f'#{g}'} {end.ctrl(model, g)[0]:g} open .. {end.ctrl(model, g)[1]:g} closed ({end.how})"
                for end, g in zip(self.gripper_open, self.gripper_ids)
            )
            gripper = ranges + (" (driven together)" if len(self.gripper_ids) > 1 else "")
        else:
            gripper = "none found: grasping is off"
        if reduced:
            ik = f"reduced model with only the arm joints ({ik_model.nv} dof)"
        else:
            ik = f"the full model ({ik_model.nv} dof; pass spec= to reduce it)"
        lines = [
            f"TeleopController on {arm.frame_type} {arm.frame_name(model)!r}",
            f"  arm joints ({arm.dof}): {joints}",
            f"  drive: {drive}",
            f"  control: {self.substeps} substeps of {model.opt.timestep * 1e3:g} ms per {self.control_dt * 1e3:g} ms step",
            f"  gripper: {gripper}",
            f"  IK: {ik}; orientation: {self.orientation_mode}; home posture: {self.home_source}",
        ]
        if hand:
            lines.append(f"  obstacle avoidance: {len(hand)} hand geoms")
        lines += [f"  note: {n}" for n in notes]
        return "\n".join(lines)


def arm_joint_ids(model: mujoco.MjModel, site: str | None = None, *, body: str | None = None,
                  joints: Sequence[str] | None = None) -> np.ndarray:
    """The arm joints :class:`TeleopController` drives: ``joints`` by name, else the actuated hinge and
    slide joints from the end effector's body to the world."""
    if joints is not None:
        return np.array([name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints], dtype=int)
    chain = chain_joints(model, _frame_body(model, site, body))
    joint_ids = chain[joint_actuators(model, chain) >= 0]
    if joint_ids.size == 0:
        raise ArmSpecError(f"no actuated hinge or slide joint moves the end effector {site or body!r}")
    return joint_ids


def _frame_body(model: mujoco.MjModel, site: str | None, body: str | None) -> int:
    """The body that carries the end effector."""
    if (site is None) == (body is None):
        raise ArmSpecError("name the end effector by exactly one of site= or body=")
    if site is not None:
        return int(model.site_bodyid[name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)])
    return name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
