"""Which robosuite environment a recorded file corresponds to: ``env_info`` and robomimic's ``env_args``.

``env_info`` is what robosuite's own collector stores and its playback passes to
``robosuite.make(**env_info)``: the environment, the robot and robosuite's default controller
configuration for it. For the bundled Panda that is robosuite 1.5.2's BASIC composite controller
with an OSC_POSE arm: deltas in the base frame, clipped to [-1, 1] and scaled to 0.05 m / 0.5 rad
per step, the same meaning as mjteleop's action. ``env_args`` is robomimic's description of the
same environment (type 1: robosuite) with the keyword arguments robosuite.make accepts.
"""

from __future__ import annotations

import copy
from typing import Any

ROBOT = "Panda"  # robosuite's name of the bundled Panda
ROBOSUITE_ENV_TYPE = 1  # robomimic's EnvType.ROBOSUITE_TYPE
ROBOSUITE_VERSION = "1.5.2"  # the robosuite whose environments and controller these describe

# robosuite 1.5.2's load_composite_controller_config(controller=None, robot="Panda"), as its collector stores it.
PANDA_CONTROLLER: dict[str, Any] = {
    "type": "BASIC",
    "body_parts": {
        "right": {
            "type": "OSC_POSE",
            "input_max": 1,
            "input_min": -1,
            "output_max": [0.05, 0.05, 0.05, 0.5, 0.5, 0.5],
            "output_min": [-0.05, -0.05, -0.05, -0.5, -0.5, -0.5],
            "kp": 150,
            "damping_ratio": 1,
            "impedance_mode": "fixed",
            "kp_limits": [0, 300],
            "damping_ratio_limits": [0, 10],
            "position_limits": None,
            "orientation_limits": None,
            "uncouple_pos_ori": True,
            "input_type": "delta",
            "input_ref_frame": "base",
            "interpolation": None,
            "ramp_ratio": 0.2,
            "gripper": {"type": "GRIP"},
        }
    },
}


def env_info(env_name: str) -> dict[str, Any]:
    """``robosuite.make(**env_info)`` for robosuite's own ``env_name`` with a Panda."""
    return {"env_name": env_name, "robots": [ROBOT], "controller_configs": copy.deepcopy(PANDA_CONTROLLER)}


def env_args(env_name: str, control_freq: float, horizon: int, camera_kwargs: dict[str, Any]) -> dict[str, Any]:
    """robomimic's ``env_args``: robosuite's environment, controller and robosuite.make keyword arguments."""
    kwargs = {
        "robots": [ROBOT],
        "controller_configs": copy.deepcopy(PANDA_CONTROLLER),
        "control_freq": control_freq,
        "horizon": horizon,
        "reward_shaping": True,
        "ignore_done": True,
        "use_object_obs": True,
        **camera_kwargs,
    }
    return {"env_name": env_name, "env_version": ROBOSUITE_VERSION, "type": ROBOSUITE_ENV_TYPE, "env_kwargs": kwargs}
