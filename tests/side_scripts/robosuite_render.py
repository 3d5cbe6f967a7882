"""robosuite 1.5.2's own images of given states (side environment): robosuite.make(TASK, robots="Panda") with
its camera observations (RGB and per-geom segmentation), the given flattened states set one by one.

Lift's cube is drawn at a random size by robosuite; it is set to the given half size first, so both scenes hold
the same cube. Images are written upright (robosuite returns them flipped, its "opengl" convention).

Usage: python robosuite_render.py TASK IN.npz OUT.npz   (IN: states (N, S), cameras, size, cube_half_size;
OUT: <camera>_rgb (N, H, W, 3) uint8, <camera>_mask_<body> (N, H, W) bool for each cube body)
"""

import sys

import numpy as np
import robosuite

CUBES = {"Lift": ("cube",), "Stack": ("cubeA", "cubeB")}


def main(task: str, source: str, target: str) -> None:
    given = np.load(source)
    cameras, size = [str(c) for c in given["cameras"]], int(given["size"])
    env = robosuite.make(task, robots="Panda", has_renderer=False, has_offscreen_renderer=True, use_camera_obs=True,
                         camera_names=cameras, camera_heights=size, camera_widths=size,
                         camera_segmentations="element", ignore_done=True)
    env.reset()
    model = env.sim.model._model
    if task == "Lift":
        for geom in ("cube_g0", "cube_g0_vis"):
            model.geom_size[model.geom(geom).id] = given["cube_half_size"]
    cube_geoms = {body: model.geom(f"{body}_g0_vis").id for body in CUBES[task]}
    out: dict[str, list[np.ndarray]] = {}
    for state in given["states"]:
        env.sim.set_state_from_flattened(state)
        env.sim.forward()
        obs = env._get_observations(force_update=True)
        for camera in cameras:
            out.setdefault(f"{camera}_rgb", []).append(obs[f"{camera}_image"][::-1])
            segmentation = obs[f"{camera}_segmentation_element"][::-1, :, 0]
            for body, geom in cube_geoms.items():
                out.setdefault(f"{camera}_mask_{body}", []).append(segmentation == geom)
    env.close()
    np.savez_compressed(target, **{key: np.stack(values) for key, values in out.items()})


if __name__ == "__main__":
    main(*sys.argv[1:4])
