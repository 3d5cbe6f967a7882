"""Look benchmark: building the bundled scene and rendering two 84 px observation cameras, per look.

Run: MUJOCO_GL=egl python benchmarks/bench_looks.py [--repeats N] [--assets DIR]. The robosuite look needs
robosuite's models/assets folder: an installed robosuite's, --assets DIR, or (default here) the one in the tests'
ROBOSUITE side environment. Prints one table of medians (the machine is shared: say how loaded it was).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from side_env import ROBOSUITE  # noqa: E402
from table import print_table  # noqa: E402

from mjteleop.data.images import CameraRenderer  # noqa: E402
from mjteleop.env import TeleopEnv  # noqa: E402
from mjteleop.robosuite.assets import installed_robosuite_assets  # noqa: E402
from mjteleop.sim.bundled import bundled_scene  # noqa: E402
from mjteleop.sim.looks import LOOKS  # noqa: E402

CAMERAS = ("agentview", "robot0_eye_in_hand")


def build_ms(task: str, look: str, assets: Path, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        bundled_scene(task, look, assets)
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def render_ms(look: str, assets: Path, repeats: int) -> float:
    """Median ms to render both cameras once, at a reset state of Lift."""
    env = TeleopEnv("lift", scene=bundled_scene("lift", look, assets))
    env.reset(seed=0)
    renderer = CameraRenderer(env.model, CAMERAS, 84, 84)
    frames = renderer.frames()
    renderer.render(env.data, frames)  # the first frame uploads textures and meshes
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        renderer.render(env.data, frames)
        times.append(time.perf_counter() - start)
    renderer.close()
    return 1e3 * statistics.median(times)


def side_assets() -> Path:
    proc = ROBOSUITE.run(["-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"])
    return Path(proc.stdout.strip()) / "robosuite" / "models" / "assets"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--assets", default=None, metavar="DIR")
    args = parser.parse_args()
    assets = Path(args.assets) if args.assets else (installed_robosuite_assets() or side_assets())
    rows = []
    for look in LOOKS:
        for task in ("lift", "stack"):
            rows.append((f"build the {task} scene, {look} look (ms)", f"{build_ms(task, look, assets, args.repeats):.0f}"))
        rows.append((f"render agentview + robot0_eye_in_hand at 84 px, {look} look (ms)",
                     f"{render_ms(look, assets, 5 * args.repeats):.1f}"))
    print_table("look (medians)", rows)


if __name__ == "__main__":
    main()
