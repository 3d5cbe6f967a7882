"""Gymnasium environments of the Lift and Stack scenes: ``mjteleop/Lift-v0`` and ``mjteleop/Stack-v0``.

Importing this module only registers the two ids (entry points are strings: MuJoCo, mink and
the environment code load at ``gymnasium.make``). Gymnasium 1.x loads no plugins by itself, so
either import it first or name it in the id::

    import gymnasium
    env = gymnasium.make("mjteleop.gym:mjteleop/Lift-v0")   # imports this module, then makes the env

The package also declares ``register_envs`` in the ``gymnasium.envs`` entry-point group, the
plugin group Gymnasium 0.26-0.29 called at its own import (1.0 removed that loader).
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

NAMESPACE = "mjteleop"
HORIZON = 1000  # robosuite's, the same as mjteleop.tasks.Task.horizon
ENVS = {"Lift-v0": "lift", "Stack-v0": "stack"}


def register_envs() -> None:
    """Register ``mjteleop/Lift-v0`` and ``mjteleop/Stack-v0`` (again: no-op)."""
    for name, task in ENVS.items():
        env_id = f"{NAMESPACE}/{name}"
        if env_id in registry:
            continue
        register(
            id=env_id,
            entry_point="mjteleop.gym.env:TeleopGymEnv",
            kwargs={"task": task},
            max_episode_steps=HORIZON,
        )


register_envs()
