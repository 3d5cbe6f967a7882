"""A robomimic checkpoint as a policy (``--policy robomimic:PATH.pth``; ``pip install ".[robomimic]"``).

robomimic's own loader rebuilds the trained network from the checkpoint; it is fed the
observation keys it was trained on, straight from our observation dict (the same robosuite names
the recorded files hold), and its action is our recorded action layout. No robosuite is needed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from mjteleop.devices.device import Observation
from mjteleop.devices.policy import PolicyError
from mjteleop.paths import regular_file


class RobomimicPolicy:
    """Callable from the observation dict to a 7-vector, through robomimic's ``RolloutPolicy`` on the CPU."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise PolicyError(f"--policy robomimic:{path}: no such checkpoint file")
        regular_file(self.path, PolicyError, "--policy robomimic:")
        try:
            import torch
            import robomimic.utils.file_utils as file_utils
        except ImportError as exc:
            raise PolicyError(f"--policy robomimic:... needs robomimic and torch ({exc}); pip install \"mjteleop[robomimic]\"") from None
        try:
            self.policy, checkpoint = file_utils.policy_from_checkpoint(ckpt_path=str(self.path), device=torch.device("cpu"))
        except Exception as exc:  # robomimic raises bare exceptions (KeyError, pickle errors) for a wrong file
            raise PolicyError(f"--policy robomimic:{path}: not a robomimic checkpoint ({type(exc).__name__}: {exc})") from None
        self.keys: list[str] = list(checkpoint["shape_metadata"]["all_obs_keys"])
        self.env_name: str = checkpoint.get("env_metadata", {}).get("env_name", "")
        self._started = False

    def reset(self) -> None:
        """A new episode: robomimic's policies keep per-episode state (RNN hidden state, action chunks)."""
        self.policy.start_episode()
        self._started = True

    def __call__(self, observation: Observation) -> Any:
        if not self._started:
            self.reset()
        missing = [key for key in self.keys if key not in observation]
        if missing:
            raise PolicyError(f"robomimic:{self.path.name} needs observation {missing[0]!r}, which this scene does not have")
        return np.asarray(self.policy({key: np.asarray(observation[key]) for key in self.keys}))
