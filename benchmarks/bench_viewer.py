"""The native viewer under Xvfb: real-time factor and loop time of a scripted session, viewer frame rate.

Starts its own Xvfb, runs three Lift episodes of the scripted expert at --max-fr 20 in the real
viewer window, then counts the frames the viewer draws in 3 s (each ``set_texts`` call returns
once the viewer has drawn the previous text, so calls per second = frames per second). With a
software renderer (Mesa llvmpipe) these numbers depend on the CPU; on a GPU the viewer draws at
the display's refresh rate. Run: ``python benchmarks/bench_viewer.py``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

CHILD = textwrap.dedent("""
    import time
    from mjteleop.devices.scripted import ScriptedExpert
    from mjteleop.display.native import NativeViewer
    from mjteleop.env import TeleopEnv
    from mjteleop.session import Session

    env = TeleopEnv("lift")
    device = ScriptedExpert("lift", seed=0)
    start = time.perf_counter()
    viewer = NativeViewer(env, device)
    opened = time.perf_counter() - start
    session = Session(env, device, max_fr=20, display=viewer, log=None)
    for index in range(3):
        result = session.run_episode(index, seed=index)
        print(f"episode {index}: {result.steps} steps in {result.wall_time:.2f} s, "
              f"real-time factor {session.status.realtime_factor:.2f}, loop {session.status.loop_time * 1e3:.1f} ms")
    viewer.texts.close()
    handle, frames, start = viewer.handle, 0, time.perf_counter()
    while time.perf_counter() - start < 3.0:
        handle.set_texts([(None, None, f"frame {frames}", "")])
        frames += 1
    print(f"viewer opened in {opened:.2f} s; draws {frames / (time.perf_counter() - start):.1f} frames/s")
    viewer.close()
""")


def main() -> None:
    read_fd, write_fd = os.pipe()
    server = subprocess.Popen(["Xvfb", "-displayfd", str(write_fd), "-screen", "0", "1280x960x24", "-nolisten", "tcp"],
                              pass_fds=(write_fd,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write_fd)
    with os.fdopen(read_fd) as pipe:
        display = pipe.readline().strip()
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env["DISPLAY"] = f":{display}"
    try:
        proc = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, timeout=300)
        print(proc.stdout, end="")
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr)
    finally:
        server.terminate()
        server.wait(timeout=10)


if __name__ == "__main__":
    main()
