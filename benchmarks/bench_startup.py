"""Time from starting ``mjteleop lift ...`` (a real subprocess) to its first rendered offscreen frame.

The child is the real command line; the only addition is a print of the wall clock when the
offscreen display has written its first frame (the child imports that display before the command
line can choose EGL, so MUJOCO_GL=egl is set for it, as the command line would). Also shown: where the time goes (imports, scene and
IK, GL context, first frame) and the offscreen cost per frame. robosuite takes about 2.1 s from
import to its first step here. Run: ``python benchmarks/bench_startup.py [runs]``.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

CHILD = textwrap.dedent("""
    import sys, time
    import mjteleop.display.offscreen as offscreen

    render = offscreen.OffscreenVideo.render

    def first_frame(self, status):
        written = self.frames
        result = render(self, status)
        if written == 0 and self.frames == 1:
            print(f"FIRST_FRAME {time.time():.6f}", flush=True)
        return result

    offscreen.OffscreenVideo.render = first_frame
    from mjteleop.cli import main
    sys.exit(main(sys.argv[1:]))
""")

PHASES = textwrap.dedent("""
    import time
    t0 = time.perf_counter()
    import mujoco
    t1 = time.perf_counter()
    from mjteleop.env import TeleopEnv
    from mjteleop.devices.scripted import ScriptedExpert
    from mjteleop.display.offscreen import OffscreenVideo
    from mjteleop.session import LoopStatus
    t2 = time.perf_counter()
    env = TeleopEnv("lift")
    obs = env.reset(0)
    t3 = time.perf_counter()
    video = OffscreenVideo(env, "{video}")
    t4 = time.perf_counter()
    device = ScriptedExpert("lift", seed=0)
    device.reset()
    status = LoopStatus()
    frame_times = []
    for step in range(60):
        command = device.read(obs)
        obs = env.step(list(command.twist) + [command.gripper])
        status.step = env.steps
        start = time.perf_counter()
        video.render(status)
        frame_times.append(time.perf_counter() - start)
    video.close()
    frame_times.sort()
    print(f"{{t1 - t0:.3f}} {{t2 - t1:.3f}} {{t3 - t2:.3f}} {{t4 - t3:.3f}} {{frame_times[0] * 1e3:.1f}} "
          f"{{frame_times[len(frame_times) // 2] * 1e3:.1f}}")
""")


def startup_once(folder: Path, env: dict[str, str]) -> float:
    argv = [sys.executable, "-c", CHILD, "lift", "--device", "scripted", "--episodes", "1", "--max-fr", "0",
            "--video", str(folder / "startup.mp4")]
    start = time.time()
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        for line in proc.stdout:
            if line.startswith("FIRST_FRAME "):
                return float(line.split()[1]) - start
        raise RuntimeError(f"no frame was rendered: {proc.stderr.read()}")
    finally:
        proc.kill()
        proc.wait()


def main() -> None:
    runs = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MUJOCO_GL"] = "egl"
    with tempfile.TemporaryDirectory() as folder:
        startup_once(Path(folder), env)  # warm the file cache once
        times = [startup_once(Path(folder), env) for _ in range(runs)]
        print(f"mjteleop lift -> first offscreen frame: median {statistics.median(times):.3f} s, "
              f"best {min(times):.3f} s, worst {max(times):.3f} s over {runs} runs (goal < 1 s; robosuite ~2.1 s)")
        phases = subprocess.run([sys.executable, "-c", PHASES.format(video=Path(folder) / "phases.mp4")],
                                env=env, capture_output=True, text=True, check=True)
        mujoco_s, package_s, env_s, gl_s, best_ms, median_ms = phases.stdout.split()
        print(f"  import mujoco {mujoco_s} s, import mjteleop (mink, IK, tasks) {package_s} s, "
              f"scene + IK + reset {env_s} s, GL context + video writer {gl_s} s")
        print(f"  offscreen frame (640x480, render + encode): median {median_ms} ms, best {best_ms} ms")


if __name__ == "__main__":
    main()
