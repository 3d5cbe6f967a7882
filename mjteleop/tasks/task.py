"""What every task provides: seeded reset, success check, staged reward and object observations."""

from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import Any, ClassVar

import mujoco
import numpy as np

from mjteleop.sim.arm import Arm, actuator_joints

TaskParams = dict[str, Any]  # JSON-able per-episode parameters (sizes, poses), stored with the episode


XYZW = np.array([1, 2, 3, 0])  # where robosuite's (x, y, z, w) are in MuJoCo's (w, x, y, z)


def xyzw(wxyz: np.ndarray, out: np.ndarray) -> np.ndarray:
    """MuJoCo's (w, x, y, z) quaternion as robosuite's (x, y, z, w), written into ``out``."""
    out[:] = wxyz[XYZW]
    return out


def yaw_quat(yaw: float) -> np.ndarray:
    """Quaternion (wxyz) of a rotation by ``yaw`` about world z."""
    return np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


class FreeObject:
    """A free-floating rigid body of the scene: its geom, joint addresses and pose views."""

    def __init__(self, model: mujoco.MjModel, body: str, geom: str) -> None:
        self.body_id = model.body(body).id
        self.geom_id = model.geom(geom).id
        joint = model.body_jntadr[self.body_id]
        self.qpos_adr = int(model.jnt_qposadr[joint])
        self.dof_adr = int(model.jnt_dofadr[joint])
        self._data: mujoco.MjData | None = None  # the data whose pose views _pose holds
        self._pose: tuple[np.ndarray, np.ndarray] = (np.zeros(3), np.zeros(4))

    def place(self, data: mujoco.MjData, position: np.ndarray, quat: np.ndarray) -> None:
        """Put the object at rest at a world pose."""
        data.qpos[self.qpos_adr : self.qpos_adr + 3] = position
        data.qpos[self.qpos_adr + 3 : self.qpos_adr + 7] = quat
        data.qvel[self.dof_adr : self.dof_adr + 6] = 0.0

    def position(self, data: mujoco.MjData) -> np.ndarray:
        """World position of the body (a view, current after kinematics)."""
        return self._views(data)[0]

    def quat(self, data: mujoco.MjData) -> np.ndarray:
        """World orientation of the body, wxyz (a view)."""
        return self._views(data)[1]

    def _views(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """The body's position and orientation views into ``data``, taken once per data (they stay valid for its life)."""
        if data is not self._data:
            self._data, self._pose = data, (data.xpos[self.body_id], data.xquat[self.body_id])
        return self._pose

    def pose_sources(self, data: mujoco.MjData) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
        """Where ``data`` holds the body's position and its quaternion as xyzw: (flat array, indices) each."""
        return (data.xpos.reshape(-1), 3 * self.body_id + np.arange(3)), (data.xquat.reshape(-1), 4 * self.body_id + XYZW)

    def resize_box(self, model: mujoco.MjModel, half_sizes: np.ndarray) -> None:
        """Set the box's half sizes in place (its visual twin's too), with the bounds collision detection derives from them.

        The body holds boxes centred on it: the collision geom and its visual twin. Size-derived
        constants such as ``dof_length`` are refreshed by ``mj_setConst``, which the environment
        runs after this.
        """
        for geom in np.flatnonzero(model.geom_bodyid == self.body_id):
            size = model.geom_size[geom]
            size[:] = half_sizes
            model.geom_rbound[geom] = np.sqrt(size[0] * size[0] + size[1] * size[1] + size[2] * size[2])
            model.geom_aabb[geom, 3:] = size
        model.bvh_aabb[model.body_bvhadr[self.body_id], 3:] = half_sizes


class Gripper:
    """Which geoms belong to each finger, for robosuite's grasp test (every finger touches)."""

    def __init__(self, model: mujoco.MjModel, actuators: Sequence[int]) -> None:
        self.fingers: list[np.ndarray] = []
        joints = dict.fromkeys(j for a in actuators for j in actuator_joints(model, a))
        for joint in joints:
            body = model.jnt_bodyid[joint]
            self.fingers.append(np.flatnonzero(model.geom_bodyid == body))
        self._finger_sets = [frozenset(finger.tolist()) for finger in self.fingers]  # sets: np.isin costs more

    def grasping(self, data: mujoco.MjData, geom_id: int) -> bool:
        """True when every finger has a contact with ``geom_id``."""
        if not self.fingers or data.ncon == 0:
            return False
        contact = data.contact
        g1, g2 = contact.geom1, contact.geom2
        touching = set(g2[g1 == geom_id].tolist())
        touching.update(g1[g2 == geom_id].tolist())
        return all(not finger.isdisjoint(touching) for finger in self._finger_sets)


class Task(abc.ABC):
    """A manipulation task on one of the bundled table scenes; robosuite's names and numbers."""

    name: ClassVar[str]  # robosuite's environment name, e.g. "Lift"
    scene: ClassVar[str]  # bundled scene file stem, e.g. "lift"
    horizon: ClassVar[int] = 1000
    table_height: ClassVar[float] = 0.8
    object_keys: ClassVar[tuple[str, ...]]  # observation keys concatenated into "object"

    def __init__(self, model: mujoco.MjModel, arm: Arm, gripper_actuators: Sequence[int] | None = None) -> None:
        """``gripper_actuators``: every actuator of the gripper (default: the arm's one gripper actuator)."""
        self.arm = arm
        if gripper_actuators is None:
            gripper_actuators = [arm.gripper_actuator_id] if arm.gripper_actuator_id >= 0 else []
        self.gripper = Gripper(model, gripper_actuators)

    @abc.abstractmethod
    def sample(self, rng: np.random.Generator) -> TaskParams:
        """Draw this episode's parameters (object sizes, positions, yaws)."""

    @abc.abstractmethod
    def apply(self, model: mujoco.MjModel, params: TaskParams) -> None:
        """Apply the parameters that live in the model (sizes); replay calls this too."""

    def write_spec(self, spec: mujoco.MjSpec, params: TaskParams) -> None:
        """Write the model-side parameters into ``spec``, so its XML describes this episode."""

    @abc.abstractmethod
    def place(self, data: mujoco.MjData, params: TaskParams) -> None:
        """Put the objects at their initial poses."""

    @abc.abstractmethod
    def success(self, data: mujoco.MjData) -> bool:
        """robosuite's success check for this task."""

    @abc.abstractmethod
    def reward(self, data: mujoco.MjData) -> float:
        """robosuite-style staged shaped reward, normalised so success gives 1."""

    def allocate_observations(self) -> dict[str, np.ndarray]:
        """Zeroed object observations, each of ``object_keys`` a view into "object": their concatenation
        is then up to date as soon as :meth:`observe` writes them, with no copy."""
        shapes = self.observation_shapes()
        flat = np.zeros(shapes["object"])
        views, start = {}, 0
        for key in self.object_keys:
            views[key] = flat[start : start + shapes[key]]
            start += shapes[key]
        views["object"] = flat
        return {key: views[key] if key in views else np.zeros(size) for key, size in shapes.items()}

    @abc.abstractmethod
    def state_copies(self, data: mujoco.MjData) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """The object observations that copy ``data``: key -> (flat array of ``data``, indices), copied by the env
        (with the robot's, in one loop) before :meth:`observe`."""

    @abc.abstractmethod
    def observe(self, data: mujoco.MjData, eef_pos: np.ndarray, obs: dict[str, np.ndarray]) -> None:
        """Write the other object observation keys into ``obs`` (as :meth:`allocate_observations` made it) in place."""

    def observation_shapes(self) -> dict[str, int]:
        """Sizes of this task's object observation keys, including the concatenated "object"."""
        shapes = dict(self._shapes())
        shapes["object"] = sum(shapes[k] for k in self.object_keys)
        return shapes

    @abc.abstractmethod
    def _shapes(self) -> dict[str, int]:
        """Sizes of each object observation key."""
