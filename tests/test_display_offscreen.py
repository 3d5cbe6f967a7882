"""The offscreen path: a real EGL renderer writes one video frame per control step, no display needed."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import imageio.v2 as imageio
import numpy as np

from mjteleop.devices.scripted import ScriptedExpert
from mjteleop.display.offscreen import OffscreenVideo
from mjteleop.env import TeleopEnv
from mjteleop.session import LoopStatus, Session


def test_cli_video_has_one_frame_per_step_without_a_display(tmp_path):
    video = tmp_path / "lift.mp4"
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL", "PYOPENGL_PLATFORM")}
    proc = subprocess.run(
        [sys.executable, "-m", "mjteleop", "lift", "--device", "scripted", "--episodes", "2", "--seed", "2",
         "--max-fr", "0", "--video", str(video), "--camera", "agentview"],
        env=env, capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    steps = [int(n) for n in re.findall(r"episode \d+: \w+ in (\d+) steps", proc.stdout)]
    assert len(steps) == 2

    reader = imageio.get_reader(video)
    fps = reader.get_meta_data()["fps"]
    frames = np.array([frame for frame in reader])
    reader.close()
    print(f"\noffscreen video: {len(frames)} frames of {frames.shape[2]}x{frames.shape[1]} at {fps:g} fps for {sum(steps)} steps")
    assert len(frames) == sum(steps)
    assert fps == 20.0 and frames.shape[1:] == (480, 640, 3)
    assert all(frame.std() > 20 for frame in frames)  # every frame shows the scene, none is blank
    moved = np.abs(frames[0].astype(int) - frames[steps[0] - 1].astype(int)).max(axis=2) > 30
    assert moved.mean() > 0.01  # the arm moved over the first episode


def test_a_paused_session_adds_no_frames(tmp_path):
    env = TeleopEnv("lift")
    display = OffscreenVideo(env, tmp_path / "paused.mp4")
    status = LoopStatus()
    try:
        Session(env, ScriptedExpert("lift", seed=1), max_fr=0, display=display).run_episode(0, seed=1)
        written = display.frames
        assert written == env.steps
        status.episode, status.step, status.paused = 0, env.steps, True
        for _ in range(5):
            display.render(status)
        assert display.frames == written
        status.episode, status.step = 1, 0  # a new episode's reset draws nothing either
        display.render(status)
        assert display.frames == written
    finally:
        display.close()
