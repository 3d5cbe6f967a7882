"""robosuite 1.5.2's OSC_POSE controller, written on MuJoCo: actions that mean what robosuite's mean."""

from mjteleop.osc.controller import PANDA_INIT_QPOS, GripperRamp, OSCConfig, OSCController

__all__ = ["PANDA_INIT_QPOS", "GripperRamp", "OSCConfig", "OSCController"]
