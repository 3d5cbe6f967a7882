"""LeRobot's env config for ``mjteleop/Lift-v0`` and ``mjteleop/Stack-v0``: ``lerobot-eval`` on our scenes.

LeRobot 0.4.4 loads env configs from a package named on its command line (``load_plugin``
imports the package and each of its modules), so with LeRobot installed::

    lerobot-eval --policy.path=outputs/act_lift/checkpoints/last/pretrained_model \\
        --env.discover_packages_path=mjteleop.gym --env.type=mjteleop --env.task=Lift-v0 \\
        --eval.n_episodes=20 --eval.batch_size=1

runs the policy in ``gymnasium.make("mjteleop/Lift-v0", obs_type="lerobot")`` through LeRobot's own
``preprocess_observation``, processors and ``select_action``, and reads ``info["is_success"]``.
Only this module imports LeRobot; the other modules of the package do not need it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig

from mjteleop.gym import HORIZON, NAMESPACE
from mjteleop.gym.env import LEROBOT


@EnvConfig.register_subclass("mjteleop")
@dataclass
class MjteleopEnv(EnvConfig):
    """``--env.type=mjteleop``: ``task`` is ``Lift-v0`` or ``Stack-v0``, ``cameras`` comma-separated names."""

    task: str | None = "Lift-v0"
    fps: int = 20  # the control rate, the export's fps
    episode_length: int = HORIZON
    cameras: str = "agentview"
    image_size: int = 84
    render_mode: str = "rgb_array"
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        env = gymnasium.make(self.gym_id, **self.gym_kwargs)  # the spaces say the shapes (they depend on robot and task)
        space = env.observation_space
        env.close()
        self.features = {
            "action": PolicyFeature(type=FeatureType.ACTION, shape=env.action_space.shape),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=space["agent_pos"].shape),
        }
        self.features_map = {"action": "action", "agent_pos": "observation.state"}
        for camera in self.camera_names:
            self.features[f"pixels/{camera}"] = PolicyFeature(type=FeatureType.VISUAL, shape=space["pixels"][camera].shape)
            self.features_map[f"pixels/{camera}"] = f"observation.images.{camera}"

    @property
    def camera_names(self) -> tuple[str, ...]:
        return tuple(name.strip() for name in self.cameras.split(",") if name.strip())

    @property
    def package_name(self) -> str:
        """What LeRobot imports when the id is not registered yet."""
        return "mjteleop.gym"

    @property
    def gym_id(self) -> str:
        return f"{NAMESPACE}/{self.task}"

    @property
    def gym_kwargs(self) -> dict:
        return {"obs_type": LEROBOT, "cameras": self.camera_names, "image_size": self.image_size,
                "render_mode": self.render_mode, "max_episode_steps": self.episode_length}
