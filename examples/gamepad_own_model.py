"""Teleoperate your own MuJoCo model with an Xbox-style gamepad.

Left stick moves in the horizontal plane, triggers up and down, right stick and bumpers turn
(the device's bindings are printed at start); Start resets, Back quits.

    python examples/gamepad_own_model.py --model my_arm.xml --site gripper_site
"""

from __future__ import annotations

import argparse
import threading
import time

import mujoco
import mujoco.viewer
import numpy as np

import mjteleop
from mjteleop.sim.bundled import panda_spec


def main(argv: list[str] | None = None) -> float:
    """Run until the pad's QUIT, the window closes or ``--seconds`` pass; returns how far (m) the end effector went."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default=None, help="MJCF file of your robot (default: the bundled Panda)")
    parser.add_argument("--site", default="gripper0_right_grip_site", help="its end-effector site")
    parser.add_argument("--seconds", type=float, default=None, help="stop after this much simulated time")
    parser.add_argument("--no-viewer", action="store_true", help="run without a window, as fast as possible")
    args = parser.parse_args(argv)

    spec = panda_spec() if args.model is None else mujoco.MjSpec.from_file(args.model)
    model = spec.compile()
    data = mujoco.MjData(model)

    def home() -> None:
        if model.nkey:
            mujoco.mj_resetDataKeyframe(model, data, 0)
        else:
            mujoco.mj_resetData(model, data)
        controller.reset(data)

    controller = mjteleop.TeleopController(model, site=args.site, spec=spec)
    print(controller.summary())
    home()
    pad = mjteleop.make_device("xbox")
    for control, effect in pad.bindings():
        print(f"  {control:<28} {effect}")
    before = set(threading.enumerate())
    viewer = None if args.no_viewer else mujoco.viewer.launch_passive(model, data)
    start_position = controller.arm.frame_pose(data)[0].copy()
    try:
        while viewer is None or viewer.is_running():
            if args.seconds is not None and data.time >= args.seconds:
                break
            start = time.perf_counter()
            command = pad.read({})
            if command.events & mjteleop.Event.QUIT:
                break
            if command.events & mjteleop.Event.RESET:
                home()
            controller.step(data, command)  # IK, then the substeps of physics
            if viewer is not None:
                viewer.sync()
                time.sleep(max(0.0, controller.control_dt - (time.perf_counter() - start)))
    finally:
        pad.close()
        if viewer is not None:
            viewer.close()
            for thread in set(threading.enumerate()) - before:  # let the render thread finish first
                thread.join(timeout=10.0)
    return float(np.linalg.norm(controller.arm.frame_pose(data)[0] - start_position))


if __name__ == "__main__":
    main()
