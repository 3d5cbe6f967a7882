"""Collect demonstrations in a scene of your own: the Lift task on a cluttered table, any device.

The scene is the bundled Lift scene edited with MjSpec (two fixed obstacles and a darker
table); the episodes go to robosuite/robomimic-layout HDF5 through mjteleop's recorder, exactly
as `mjteleop lift --out` writes them, with each episode's self-contained model_file.

    python examples/collect_custom_scene.py --out cluttered.hdf5 --episodes 5            # scripted expert
    python examples/collect_custom_scene.py --out cluttered.hdf5 --device xbox --render native
"""

from __future__ import annotations

import argparse

import mujoco

from mjteleop.data.recorder import HDF5Recorder
from mjteleop.devices import make_device
from mjteleop.env import TeleopEnv
from mjteleop.session import Session
from mjteleop.sim.bundled import bundled_scene
from mjteleop.sim.scene import Scene


def cluttered_lift() -> Scene:
    """The Lift scene with two obstacles at the far corners of the table."""
    spec = bundled_scene("lift").spec.copy()
    table = spec.body("table")
    for name, y in (("obstacle_left", 0.3), ("obstacle_right", -0.3)):
        table.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.04, 0.04, 0.06], pos=[0.3, y, 0.06],
                       rgba=[0.2, 0.3, 0.8, 1.0])
    spec.material("table_mat").rgba = [0.5, 0.5, 0.5, 1.0]
    return Scene.from_spec(spec)


def main(argv: list[str] | None = None) -> int:
    """Record the episodes; returns how many were kept."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="HDF5 file to write (appends when it exists)")
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--device", default="scripted", help="scripted, xbox, keyboard, spacemouse, ...")
    parser.add_argument("--render", default="none", choices=("none", "native"))
    args = parser.parse_args(argv)

    env = TeleopEnv("lift", scene=cluttered_lift())
    device = make_device(args.device, task="lift", seed=0)
    recorder = HDF5Recorder(args.out, env, device=args.device)
    display = None
    if args.render == "native":
        from mjteleop.display import open_display

        display = open_display("native", env, device)
    try:
        rate = 0 if args.device == "scripted" else 20  # control steps per second; 0 = as fast as possible
        Session(env, device, max_fr=rate, recorder=recorder, display=display).run(args.episodes, seed=0)
    finally:
        if display is not None:
            display.close()
        device.close()
        recorder.close()
    print(f"{recorder.kept} episodes written to {recorder.path}")
    return recorder.kept


if __name__ == "__main__":
    main()
