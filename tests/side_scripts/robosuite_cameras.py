"""robosuite 1.5.2's cameras of robosuite.make(TASK, robots="Panda") (side environment); prints one JSON object:
{camera name: {"body", "pos", "quat", "fovy", "mode"}} from the compiled model.

Usage: python robosuite_cameras.py TASK
"""

import json
import sys

import robosuite


def main(task: str) -> None:
    env = robosuite.make(task, robots="Panda", has_renderer=False, has_offscreen_renderer=False, use_camera_obs=False)
    env.reset()
    model = env.sim.model._model
    cameras = {
        model.camera(i).name: {"body": model.body(model.cam_bodyid[i]).name, "pos": model.cam_pos[i].tolist(),
                               "quat": model.cam_quat[i].tolist(), "fovy": float(model.cam_fovy[i]),
                               "mode": int(model.cam_mode[i])}
        for i in range(model.ncam)
    }
    env.close()
    print(json.dumps(cameras))


if __name__ == "__main__":
    main(sys.argv[1])
