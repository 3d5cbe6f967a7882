"""robosuite 1.5.2's offscreen renderer on files recorded by mjteleop (side environment); prints one JSON object.

For each demo: robosuite's env from the file's env_info with camera observations on, reset_from_xml_string(model_file)
as robosuite's playback does, then the first, middle and last recorded states set; robosuite's own camera
observations (its offscreen renderer) are saved as .npy beside the file and summarised: contrast, number of
colours and the red cube's pixels per camera.

Usage: python robosuite_offscreen.py FILE.hdf5 CAMERA [CAMERA ...]
"""

import json
import sys
from pathlib import Path

import h5py
import numpy as np
import robosuite

SIZE = 128


def summary(image: np.ndarray) -> dict:
    pixels = image.astype(np.int16)
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    return {
        "std": float(pixels.std()),
        "colours": int(np.unique(pixels.reshape(-1, 3), axis=0).shape[0]),
        "red": int(np.sum((r > 100) & (r > 2 * g) & (r > 2 * b))),  # the red cube (robosuite's red wood)
    }


def main(path: str, cameras: list[str]) -> None:
    out = Path(path).parent
    report: dict[str, dict] = {}
    with h5py.File(path, "r") as f:
        env_info = json.loads(f["data"].attrs["env_info"])
        env = robosuite.make(**env_info, has_renderer=False, has_offscreen_renderer=True, use_camera_obs=True,
                             camera_names=cameras, camera_heights=SIZE, camera_widths=SIZE, ignore_done=True)
        for name in sorted(f["data"], key=lambda n: int(n[5:])):
            group = f[f"data/{name}"]
            env.reset()
            env.reset_from_xml_string(env.edit_model_xml(group.attrs["model_file"]))
            env.sim.reset()
            states = group["states"][()]
            for index in (0, len(states) // 2, len(states) - 1):
                env.sim.set_state_from_flattened(states[index])
                env.sim.forward()
                obs = env._get_observations(force_update=True)
                for camera in cameras:
                    image = obs[f"{camera}_image"]
                    np.save(out / f"robosuite_{name}_{index}_{camera}.npy", image)
                    report[f"{name}/{index}/{camera}"] = summary(image)
        env.close()
    print(json.dumps(report))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
