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


def normalising(obs: dict[str, np.ndarray]) -> np.ndarray:
    """The expert, then an in-place edit of the observation it was handed (as a normalising policy does)."""
    action = expert(obs)
    obs["robot0_eef_pos"] -= 1.0
    obs["cube_pos"][:] = 0.0
    obs["object"] *= 2.0
    return action


normalising.reset = expert.reset  # type: ignore[attr-defined]


class Failing:
    """The expert, until it raises ``error`` at ``step`` of ``episode`` (in reset() when ``step`` is None)."""

    def __init__(self, error: Exception, episode: int, step: int | None) -> None:
        self.error, self.episode, self.step = error, episode, step
        self.episodes, self.steps = -1, 0

    def reset(self) -> None:
        self.episodes += 1
        self.steps = 0
        _EXPERT.reset()
        if self.step is None and self.episodes == self.episode:
            raise self.error

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        if self.episodes == self.episode and self.steps == self.step:
            raise self.error
        self.steps += 1
        return expert(obs)


runtime_error = Failing(RuntimeError("the network diverged"), episode=1, step=5)
key_error = Failing(KeyError("agentview_image"), episode=1, step=0)
reset_error = Failing(ValueError("no checkpoint loaded"), episode=1, step=None)


class _GradTensor:
    """What a torch tensor that requires grad does when numpy asks for its values."""

    def __array__(self, dtype=None, copy=None):  # noqa: ANN001, ANN204
        raise RuntimeError("Can't call numpy() on Tensor that requires grad")


def grad_tensor(obs: dict[str, np.ndarray]) -> _GradTensor:
    return _GradTensor()
