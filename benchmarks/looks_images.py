"""The README's look comparison: the same Lift and Stack states in the builtin look, the robosuite look and robosuite's own render.

Run: MUJOCO_GL=egl python benchmarks/looks_images.py [--size PX] [--out docs/looks.png]. It builds the bundled scenes in
both looks (the robosuite look from the robosuite in the tests' ROBOSUITE side environment, tests/side_env.py), puts
each at a reset state of seed 3, renders agentview, frontview and robot0_eye_in_hand, has robosuite 1.5.2 render the
same states (tests/side_scripts/robosuite_render.py) and writes one PNG: a row per look and task, a column per camera,
with the mean absolute pixel difference to robosuite's render printed for each.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

import imageio.v3 as iio  # noqa: E402
import numpy as np  # noqa: E402
from side_env import ROBOSUITE  # noqa: E402

from mjteleop.data.images import CameraRenderer  # noqa: E402
from mjteleop.env import TeleopEnv  # noqa: E402
from mjteleop.sim.bundled import bundled_scene  # noqa: E402
from mjteleop.sim.looks import LOOKS  # noqa: E402

CAMERAS = ("agentview", "frontview", "robot0_eye_in_hand")
TASKS = {"lift": "Lift", "stack": "Stack"}
SEED = 3


def side_assets() -> Path:
    proc = ROBOSUITE.run(["-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"])
    return Path(proc.stdout.strip()) / "robosuite" / "models" / "assets"


def ours(task: str, look: str, size: int, assets: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(images (3, H, W, 3), the flattened state, the cube half size) of the task's reset state in ``look``."""
    env = TeleopEnv(task, scene=bundled_scene(task, look, assets))
    env.reset(seed=SEED)
    renderer = CameraRenderer(env.model, CAMERAS, size, size)
    frames = renderer.frames()
    renderer.render(env.data, frames)
    renderer.close()
    data = env.data
    state = np.concatenate([[data.time], data.qpos, data.qvel])
    return np.stack(frames), state, np.asarray(env.params.get("cube_half_size", [0.0, 0.0, 0.0]))


def robosuites(task: str, state: np.ndarray, half: np.ndarray, size: int, folder: Path) -> np.ndarray:
    given, out = folder / f"{task}_in.npz", folder / f"{task}_out.npz"
    np.savez(given, states=state[None], cameras=np.array(CAMERAS), size=size, cube_half_size=half)
    script = ROOT / "tests" / "side_scripts" / "robosuite_render.py"
    proc = ROBOSUITE.run([str(script), TASKS[task], str(given), str(out)], env={"MUJOCO_GL": "egl", "PATH": "/usr/bin:/bin"})
    if proc.returncode != 0:
        raise SystemExit(proc.stderr[-3000:])
    theirs = np.load(out)
    return np.stack([theirs[f"{camera}_rgb"][0] for camera in CAMERAS])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=192)
    parser.add_argument("--out", default=str(ROOT / "docs" / "looks.png"))
    args = parser.parse_args()
    assets = side_assets()
    rows = []
    print(f"{'task':<6} {'look':<10} " + " ".join(f"{c:>20}" for c in CAMERAS) + "   (mean |ours - robosuite's| of 255)")
    with tempfile.TemporaryDirectory() as tmp:
        for task in TASKS:
            images = {}
            for look in LOOKS:
                images[look], state, half = ours(task, look, args.size, assets)
            theirs = robosuites(task, state, half, args.size, Path(tmp))
            for look in LOOKS:
                diffs = [np.mean(np.abs(a.astype(int) - b.astype(int))) for a, b in zip(images[look], theirs, strict=True)]
                print(f"{task:<6} {look:<10} " + " ".join(f"{d:>20.2f}" for d in diffs))
                rows.append(np.concatenate(list(images[look]), axis=1))
            rows.append(np.concatenate(list(theirs), axis=1))
    gap = np.full((4, rows[0].shape[1], 3), 255, np.uint8)
    picture = np.concatenate([part for row in rows for part in (row, gap)][:-1], axis=0)
    iio.imwrite(args.out, picture)
    print(f"rows: lift builtin, lift robosuite look, lift robosuite's own render, then the same for stack -> {args.out}")


if __name__ == "__main__":
    main()
