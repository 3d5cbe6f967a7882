"""Drive an arm in your own simulation loop, shown in MuJoCo's native viewer.

The controller only writes data.ctrl: this loop owns mj_step. Here the command is a 10 cm
circle traced by the end effector; replace it with any device's Command.

    python examples/embed_native_viewer.py                       # the bundled Panda
    python examples/embed_native_viewer.py --model my_arm.xml --site gripper_site
"""

from __future__ import annotations

import argparse
import math
import threading
import time

import mujoco
import mujoco.viewer
import numpy as np

import mjteleop
from mjteleop.sim.bundled import panda_spec


def main(argv: list[str] | None = None) -> float:
    """Run the loop; returns the largest distance (m) between the end effector and its target."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default=None, help="MJCF file of your robot (default: the bundled Panda)")
    parser.add_argument("--site", default="gripper0_right_grip_site", help="its end-effector site")
    parser.add_argument("--seconds", type=float, default=20.0, help="how long to run")
    parser.add_argument("--no-viewer", action="store_true", help="run headless, as fast as possible")
    args = parser.parse_args(argv)

    spec = panda_spec() if args.model is None else mujoco.MjSpec.from_file(args.model)
    model = spec.compile()
    data = mujoco.MjData(model)
    if model.nkey:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    controller = mjteleop.TeleopController(model, site=args.site, spec=spec)
    print(controller.summary())
    controller.reset(data)

    command = mjteleop.Command()
    radius, period = 0.05, 4.0  # m, s: tangential speed 2 pi r / T
    speed = 2 * math.pi * radius / period
    step_length = 0.05  # m per control step at twist 1 (mjteleop's scale)
    before = set(threading.enumerate())
    viewer = None if args.no_viewer else mujoco.viewer.launch_passive(model, data)
    worst = 0.0
    try:
        while data.time < args.seconds and (viewer is None or viewer.is_running()):
            start = time.perf_counter()
            phase = 2 * math.pi * data.time / period
            command.twist[0] = -math.sin(phase) * speed * controller.control_dt / step_length
            command.twist[1] = math.cos(phase) * speed * controller.control_dt / step_length
            controller.apply(data, command)  # IK toward the moved target, writes data.ctrl
            for _ in range(controller.substeps):
                controller.update(data)  # optional for servos, needed for torque motors
                mujoco.mj_step(model, data)
            position, _ = controller.arm.frame_pose(data)
            worst = max(worst, float(np.linalg.norm(controller.target.position - position)))
            if viewer is not None:
                viewer.sync()
                time.sleep(max(0.0, controller.control_dt - (time.perf_counter() - start)))
    finally:
        if viewer is not None:
            viewer.close()
            for thread in set(threading.enumerate()) - before:  # let the render thread finish first
                thread.join(timeout=10.0)
    print(f"largest end-effector lag behind its target: {worst * 1e3:.1f} mm")
    return worst


if __name__ == "__main__":
    main()
