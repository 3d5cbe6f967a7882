"""Operator latency: device input to the control step that writes data.ctrl for it, and to the viewer's frame.

Runs the real ``mjteleop lift`` session loop (:class:`mjteleop.session.Session` at 20 Hz, the IK
controller, the bundled Panda) in a child process on its own Xvfb, driven by

- the Xbox pad: a virtual SDL game controller (tests/virtual_gamepad.py) inside pygame's own SDL,
  the left stick moved from another thread at random moments;
- the keyboard: pynput's X11 listener, keys pressed and released through the XTEST extension
  (what xdotool uses) from another thread.

The injecting thread notes the time of each input just before it makes it (the ground truth);
the session's :class:`~mjteleop.latency.LatencyMeter` notes when the device had it (the
``Command.stamp`` the HUD measures from), when the control step that writes ``data.ctrl`` for it
began, and with ``--render native`` when ``render`` handed the
frame to the MuJoCo viewer (the viewer then draws it with its next frame; its frame rate here is printed
too, as ``benchmarks/bench_viewer.py`` counts it). The benchmark also notes when each IK solve
returns: the controller writes ``data.ctrl`` right after it, so that is the first write. Run: ``python benchmarks/bench_latency.py``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from table import print_table  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent

CHILD = textwrap.dedent("""
    import io, json, os, random, sys, tempfile, threading, time
    sys.path.insert(0, os.path.join(sys.argv[1], "tests"))
    device_name, render, inputs, seed, cameras = sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5]), sys.argv[6]
    if cameras:
        os.environ["MUJOCO_GL"] = "egl"  # the recorder's cameras render offscreen, as the command line sets it
    from mjteleop.env import TeleopEnv
    from mjteleop.latency import LatencyMeter
    from mjteleop.session import Session

    env = TeleopEnv("lift")
    if device_name == "xbox":
        from virtual_gamepad import VirtualGamepad
        from mjteleop.devices.gamepad import Gamepad, init_sdl
        init_sdl()
        pad = VirtualGamepad().attach()
        device = Gamepad()
        def move(value):
            pad.set_axis("leftx", value)
        def quit():
            pad.press("back")
    else:
        from Xlib import X, XK, display as xdisplay
        from Xlib.ext import xtest
        from mjteleop.devices.keyboard import Keyboard
        device = Keyboard()
        conn = xdisplay.Display()
        codes = {name: conn.keysym_to_keycode(XK.string_to_keysym(name)) for name in ("Delete", "Next", "F12")}
        def key(name, down):
            xtest.fake_input(conn, X.KeyPress if down else X.KeyRelease, codes[name])
            conn.sync()
        held = []
        def move(value):
            if held:
                key(held.pop(), False)
            if value:
                held.append("Delete" if value > 0 else "Next")
                key(held[-1], True)
        def quit():
            key("F12", True)
            key("F12", False)

    display = None
    if render == "native":
        from mjteleop.display.native import NativeViewer
        display = NativeViewer(env, device)
    recorder = None
    if cameras:
        from mjteleop.data.recorder import HDF5Recorder
        recorder = HDF5Recorder(os.path.join(tempfile.mkdtemp(), "demo.hdf5"), env, device=device_name,
                                keep_failed=True, cameras=cameras.split(","))
    session = Session(env, device, max_fr=20, recorder=recorder, display=display, log=io.StringIO(), rumble=False)
    session.latency = LatencyMeter(keep=True)
    made, reads = [], []
    read = device.read
    def timed_read(observation):  # when each read returned, to show what lies between it and the step
        command = read(observation)
        reads.append(time.perf_counter())
        return command
    device.read = timed_read
    solved = []
    solve = env.ik.step
    def timed_solve(*args):  # the IK's end: the controller writes data.ctrl right after it (the gripper's, then the arm's)
        targets = solve(*args)
        solved.append(time.perf_counter())
        return targets
    env.ik.step = timed_solve

    def inject():
        rng = random.Random(seed)
        time.sleep(1.5)  # the session is running
        for i in range(inputs):
            time.sleep(rng.uniform(0.12, 0.3))  # random phase against the 50 ms control step
            value = (32767 if (i // 2) % 2 == 0 else -32767) if i % 2 == 0 else 0
            made.append(time.perf_counter())
            move(value)
        time.sleep(0.3)
        quit()

    thread = threading.Thread(target=inject, daemon=True)
    thread.start()
    session.run(1, seed=0)
    thread.join(timeout=10)
    if recorder is not None:
        recorder.close()
    fps = None
    if display is not None:
        display.texts.close()
        handle, frames, start = display.handle, 0, time.perf_counter()
        while time.perf_counter() - start < 2.0:
            handle.set_texts([(None, None, f"frame {frames}", "")])
            frames += 1
        fps = frames / (time.perf_counter() - start)
        display.close()
    device.close()
    samples = session.latency.samples
    rows = []
    for i, t in enumerate(made):
        end = made[i + 1] if i + 1 < len(made) else float("inf")
        match = next((s for s in samples if t <= s.stamp < end), None)
        if match is not None:
            last_read = max(r for r in reads if r <= match.ctrl)
            first_write = min(w for w in solved if w >= match.ctrl)
            rows.append((match.stamp - t, match.ctrl - t, match.frame - t, match.ctrl - last_read, match.frame - match.ctrl,
                         first_write - t))
    print(json.dumps({"rows": rows, "inputs": len(made), "fps": fps, "hud": session.status.latency}))
""")


def start_xvfb() -> tuple[subprocess.Popen, str]:
    """A fresh Xvfb server and its display name."""
    read_fd, write_fd = os.pipe()
    server = subprocess.Popen(["Xvfb", "-displayfd", str(write_fd), "-screen", "0", "1280x960x24", "-nolisten", "tcp"],
                              pass_fds=(write_fd,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write_fd)
    with os.fdopen(read_fd) as pipe:
        return server, f":{pipe.readline().strip()}"


def ms(values: list[float]) -> str:
    """p50 / p95 in ms."""
    import numpy as np

    p50, p95 = np.percentile(values, (50, 95))
    return f"{p50 * 1e3:.1f} / {p95 * 1e3:.1f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--inputs", type=int, default=60, help="input changes per run (half of them presses)")
    parser.add_argument("--devices", default="xbox,keyboard")
    parser.add_argument("--renders", default="none,native")
    parser.add_argument("--cameras", default="", help="record these cameras too, e.g. agentview,robot0_eye_in_hand")
    args = parser.parse_args()
    server, name = start_xvfb()
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "WAYLAND_DISPLAY")}
    env.update(DISPLAY=name, SDL_VIDEODRIVER="dummy", PYGAME_HIDE_SUPPORT_PROMPT="1")
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH", "")]))
    rows = []
    try:
        for device in args.devices.split(","):
            for render in args.renders.split(","):
                proc = subprocess.run([sys.executable, "-c", CHILD, str(ROOT), device, render, str(args.inputs), "0",
                                       args.cameras],
                                      env=env, capture_output=True, text=True, timeout=600)
                if proc.returncode != 0:
                    print(proc.stderr, file=sys.stderr)
                    continue
                result = json.loads(proc.stdout.strip().splitlines()[-1])
                got = result["rows"]
                label = f"{device}, render {render}" + (f", recording {args.cameras}" if args.cameras else "")
                seen, ctrl, frame, read_gap, drawn, written = (list(col) for col in zip(*got))
                rows.append((f"{label}: inputs timed", f"{len(got)} / {result['inputs']}"))
                rows.append((f"{label}: input -> device has it", ms(seen), "ms p50 / p95"))
                rows.append((f"{label}: input -> ctrl (control step)", ms(ctrl), "ms p50 / p95"))
                rows.append((f"{label}:   of which device read -> step", ms(read_gap), "ms p50 / p95"))
                rows.append((f"{label}: input -> first data.ctrl write", ms(written), "ms p50 / p95 (after the IK)"))
                if render == "native":
                    rows.append((f"{label}: input -> frame to viewer", ms(frame), "ms p50 / p95"))
                    rows.append((f"{label}:   of which step -> frame", ms(drawn), "ms p50 / p95 (IK, physics, render)"))
                    rows.append((f"{label}: viewer draws", f"{result['fps']:.1f}", "frames/s (Xvfb, llvmpipe)"))
                hud_value = result["hud"]
                if hud_value:
                    rows.append((f"{label}: HUD said", f"{hud_value[0] * 1e3:.0f} / {hud_value[1] * 1e3:.0f}",
                                 "ms p50 / p95 (device stamp on)"))
    finally:
        server.terminate()
        server.wait(timeout=10)
    print(f"load average: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f} (2 cores, shared)")
    print_table("latency (20 Hz Lift session, IK controller)", rows)


if __name__ == "__main__":
    main()
