"""Policies for the takeover and evaluation tests, loaded the way users load theirs: ``--policy policies:NAME``."""

from __future__ import annotations

import numpy as np

from mjteleop.devices.scripted import ScriptedExpert

COMFORT_XY = 0.04  # m: the drifting policy acts as the expert only this close to the cube (its "training data")
DRIFT = np.array([0.0, 0.2, 0.0, 0.0, 0.0, 0.0, -1.0])  # 1 cm per step to the left, gripper open


class DriftingExpert:
    """Out of its comfort zone (far from the cube) it drifts further away; close to it, it is the expert."""

    def __init__(self, seed: int = 0) -> None:
        self.expert = ScriptedExpert("lift", seed=seed)
        self.expert_steps = 0

    def reset(self) -> None:
        self.expert.reset()
        self.expert_steps = 0

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        if self.expert_steps == 0 and np.linalg.norm(obs["cube_pos"][:2] - obs["robot0_eef_pos"][:2]) > COMFORT_XY:
            return DRIFT
        self.expert_steps += 1
        command = self.expert.read(obs)
        return np.r_[command.twist, command.gripper]


drifting = DriftingExpert()


def expert(obs: dict[str, np.ndarray]) -> np.ndarray:
    """The scripted Lift expert as a plain function of the observation."""
    command = _EXPERT.read(obs)
    return np.r_[command.twist, command.gripper]


expert.reset = lambda: _EXPERT.reset()  # type: ignore[attr-defined]
_EXPERT = ScriptedExpert("lift", seed=0)


def six_values(obs: dict[str, np.ndarray]) -> np.ndarray:
    """A broken policy: one value short."""
    return np.zeros(6)
