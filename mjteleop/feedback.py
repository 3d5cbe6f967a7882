"""What the operator should feel: grasp made, leash end, joint near its limit, success, as edges.

Computed on the simulation side each control step and handed to the device as plain
:class:`~mjteleop.command.Feedback` data, so devices never see MuJoCo.
"""

from __future__ import annotations

import numpy as np

from mjteleop.command import Feedback
from mjteleop.env import TeleopEnv

JOINT_MARGIN = 0.05  # rad (or m) from a joint limit that counts as near it
BLOCKED_STEP = 0.005  # m: a TCP moving less than this per step while the target is at the leash end is blocked


class FeedbackSensor:
    """Turns the state after each step into :class:`Feedback` with each event's first step only."""

    def __init__(self, env: TeleopEnv, joint_margin: float = JOINT_MARGIN) -> None:
        self.env = env
        model, arm = env.model, env.arm
        self.fingers = env.task.gripper.fingers
        # geoms of bodies welded to the world (the table) are no object to grasp
        self._static = model.body_weldid[model.geom_bodyid] == 0
        limited = model.jnt_limited[arm.joint_ids].astype(bool)
        self._qpos_adr = arm.qpos_adr[limited]
        self._low = arm.joint_range[limited, 0] + joint_margin
        self._high = arm.joint_range[limited, 1] - joint_margin
        self._last = Feedback()
        self._tcp = np.zeros(3)
        self._moved = np.zeros(3)

    def begin(self) -> None:
        """A new episode: nothing is going on yet."""
        self._last = Feedback()
        self._tcp[:] = self.env.obs["robot0_eef_pos"]

    def grasping(self) -> bool:
        """True when every finger touches one and the same movable geom (robosuite's grasp test)."""
        data = self.env.data
        if not self.fingers or data.ncon == 0:
            return False
        g1, g2 = data.contact.geom1, data.contact.geom2
        common: set[int] | None = None
        for finger in self.fingers:
            on1, on2 = np.isin(g1, finger), np.isin(g2, finger)
            touched = set(g2[on1].tolist()) | set(g1[on2].tolist())
            common = touched if common is None else common & touched
        return any(not self._static[g] and not any(g in f for f in self.fingers) for g in common or ())

    def sense(self, success: bool) -> Feedback:
        """This step's events (True only where the condition has just begun)."""
        q = self.env.data.qpos[self._qpos_adr]
        tcp = self.env.obs["robot0_eef_pos"]
        np.subtract(tcp, self._tcp, out=self._moved)
        self._tcp[:] = tcp
        # at the leash end while moving fast is only the arm lagging; at it and (nearly) still is pressing, which lasts
        # until the target is back inside the leash (an arm inching along at its reach does not pulse again and again)
        at_leash = self.env.ik.target.at_leash
        blocked = at_leash and (self._last.leash or float(self._moved @ self._moved) < BLOCKED_STEP**2)
        now = Feedback(
            grasp=self.grasping(),
            leash=blocked,
            joint_limit=bool(np.any(q < self._low) or np.any(q > self._high)),
            success=success,
        )
        last, self._last = self._last, now
        return Feedback(
            grasp=now.grasp and not last.grasp,
            leash=now.leash and not last.leash,
            joint_limit=now.joint_limit and not last.joint_limit,
            success=now.success and not last.success,
        )

