"""Which end of each gripper actuator's ctrl range opens the hand, found by moving the fingers."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from mjteleop.errors import MjteleopError
from mjteleop.sim.arm import Arm, actuator_joints, subtree

SETTLE_TIME = 0.1  # s of simulation at each ctrl limit before the fingers are measured (only the direction counts)
MIN_STROKE = 1e-3  # m of finger separation change below which the direction counts as unknown
OPEN_ENDS = ("low", "high")


class GripperOpenError(MjteleopError):
    """A gripper-open override is not "low" or "high", or there are not as many as grippers."""


@dataclass(frozen=True)
class OpenEnd:
    """One gripper actuator's open end: ``high`` is True when the top of its ctrl range opens."""

    high: bool
    how: str  # what decided it, for summary()

    def ctrl(self, model: mujoco.MjModel, actuator: int) -> tuple[float, float]:
        """The (open, closed) ctrl values of ``actuator``."""
        low, high = model.actuator_ctrlrange[actuator]
        return (float(high), float(low)) if self.high else (float(low), float(high))


def parse_open_ends(values: str | Sequence[str], count: int) -> list[OpenEnd]:
    """The user's override: one "low"/"high" for all grippers, or one per gripper actuator."""
    items = [values] * count if isinstance(values, str) else list(values)
    if len(items) != count or any(v not in OPEN_ENDS for v in items):
        raise GripperOpenError(f"gripper open end must be 'low' or 'high' (one, or one per gripper actuator), not {values!r}")
    return [OpenEnd(v == "high", "given") for v in items]


def infer_open_ends(model: mujoco.MjModel, grippers: Sequence[int], arm: Arm, home_key: int) -> list[OpenEnd]:
    """Drive each gripper actuator to both ctrl limits (the others at mid range) and compare finger separation.

    Separation is the largest distance between two finger bodies (the bodies below the palm that
    the gripper's joints move). The arm is held at its home joints, gravity and contacts are off,
    and the simulation runs on scratch data: the caller's data is never touched. A mirrored
    finger pair driven by two actuators is handled because each actuator is tried on its own.
    """
    if not grippers:
        return []
    fingers = _finger_bodies(model, grippers)
    data = mujoco.MjData(model)
    flags = model.opt.disableflags
    model.opt.disableflags = flags | int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(mujoco.mjtDisableBit.mjDSBL_GRAVITY)
    try:
        ends = []
        for actuator in grippers:
            spread = [_separation(model, data, grippers, actuator, end, fingers, arm, home_key) for end in (0, 1)]
            stroke = spread[1] - spread[0]
            name = model.actuator(actuator).name or f"#{actuator}"
            if abs(stroke) < MIN_STROKE:
                ends.append(OpenEnd(True, f"{name}: fingers moved {abs(stroke) * 1e3:.1f} mm, assumed high = open"))
            else:
                how = f"found: fingers {abs(stroke) * 1e3:.0f} mm farther apart at this end after {SETTLE_TIME:g} s"
                ends.append(OpenEnd(stroke > 0, how))
        return ends
    finally:
        model.opt.disableflags = flags


def _finger_bodies(model: mujoco.MjModel, grippers: Sequence[int]) -> np.ndarray:
    """Bodies below the palm (the lowest body above every gripper joint)."""
    bodies = {int(model.jnt_bodyid[j]) for a in grippers for j in actuator_joints(model, a)}
    paths = []
    for body in bodies:
        path = [body]
        while path[-1] != 0:
            path.append(int(model.body_parentid[path[-1]]))
        paths.append(path[::-1])
    palm = 0
    for level in zip(*paths):
        if len(set(level)) != 1:
            break
        palm = level[0]
    if len(bodies) == 1:  # one moved body: its parent is the palm
        palm = int(model.body_parentid[next(iter(bodies))])
    return np.array(sorted(subtree(model, palm) - {palm}), dtype=int)


def _separation(model: mujoco.MjModel, data: mujoco.MjData, grippers: Sequence[int], actuator: int, end: int,
                fingers: np.ndarray, arm: Arm, home_key: int) -> float:
    if home_key >= 0:
        mujoco.mj_resetDataKeyframe(model, data, home_key)
    else:
        mujoco.mj_resetData(model, data)
    data.qpos[arm.qpos_adr] = arm.home_qpos
    for g in grippers:
        data.ctrl[g] = model.actuator_ctrlrange[g].mean()
    data.ctrl[actuator] = model.actuator_ctrlrange[actuator, end]
    for _ in range(max(1, round(SETTLE_TIME / model.opt.timestep))):
        data.qpos[arm.qpos_adr] = arm.home_qpos
        data.qvel[arm.dof_adr] = 0.0
        mujoco.mj_step(model, data)
    mujoco.mj_kinematics(model, data)
    points = data.xpos[fingers]
    if len(points) < 2:
        return 0.0
    return float(np.max(np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1)))
