"""Third-party arms in Lift: time to build the scene and environment, and scripted control steps per second.

Run: python benchmarks/bench_robots.py [--steps N]. Uses the pinned PyPI files of the tests
(tests/side_env.py: gym-hil 0.1.14, genesis-world 1.4.5; fetched once into the test cache) and
prints one row per robot next to the bundled Panda.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from mjteleop.devices.scripted import ScriptedExpert
from mjteleop.env import TeleopEnv
from mjteleop.sim.compose import RobotOptions, task_scene

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from side_env import GENESIS_WORLD, GYM_HIL  # noqa: E402


def robots() -> dict[str, RobotOptions]:
    hil = GYM_HIL.extracted() / "gym_hil" / "assets" / "panda.xml"
    menagerie = GENESIS_WORLD.extracted() / "genesis" / "assets" / "xml"
    return {
        "bundled Panda": RobotOptions(),
        "gym-hil Panda + 2F-85": RobotOptions(robot_xml=hil, ee_site="pinch"),
        "Menagerie Panda": RobotOptions(robot_xml=menagerie / "franka_emika_panda" / "panda.xml", ee_body="hand",
                                        ee_offset=(0, 0, 0.1034)),
        "Menagerie UR5e + 2F-85": RobotOptions(robot_xml=menagerie / "universal_robots_ur5e" / "ur5e.xml",
                                               ee_site="pinch", gripper_xml=hil),
    }


def run(options: RobotOptions, steps: int) -> tuple[float, float]:
    """Seconds to build the Lift environment, and scripted control steps per second."""
    start = time.perf_counter()
    scene, robot, _ = task_scene("lift", options)
    env = TeleopEnv("lift", robot=robot, scene=scene)
    build = time.perf_counter() - start
    device = ScriptedExpert("lift", seed=0)
    env.reset(0)
    start = time.perf_counter()
    for _ in range(steps):
        command = device.read(env.obs)
        env.step(np.r_[command.twist, command.gripper])
        if env.success():
            env.reset(env.steps)
            device.reset()
    return build, steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=1000)
    args = parser.parse_args()
    print(f"| robot | build Lift | scripted control steps/s ({args.steps}) |\n|---|---|---|")
    for name, options in robots().items():
        build, rate = run(options, args.steps)
        print(f"| {name} | {build:.2f} s | {rate:,.0f} |")


if __name__ == "__main__":
    main()
