"""End to end: a video of the tool moving 10 cm drives a headless Lift episode (issue 7)."""

from __future__ import annotations

import io

import cv2
import numpy as np
import pytest
from marker_scene import Camera, render, tool

from mjteleop.devices.marker import MarkerDevice
from mjteleop.env import TeleopEnv
from mjteleop.session import Session

CAMERA = Camera()
START = np.array([0.0, 0.02, 0.45])  # camera frame
MOVE = np.array([0.06, -0.08, 0.0])  # 10 cm to the user's left and up: base +y and +z
STEPS = 40


@pytest.fixture(scope="module")
def video_and_calibration(tmp_path_factory):
    folder = tmp_path_factory.mktemp("marker")
    path = [START + MOVE * min(i, STEPS) / STEPS for i in range(STEPS + 1)] + [START + MOVE] * 30
    gaps = [0.09] * (len(path) - 15) + [0.035] * 15  # the jaws close at the end
    video = folder / "tool.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"FFV1"), 20.0, (CAMERA.width, CAMERA.height))
    for index, (position, gap) in enumerate(zip(path, gaps)):
        writer.write(render(CAMERA, tool(position, gap=gap), noise=2.0, seed=index, supersample=2))
    writer.release()
    calibration = folder / "camera.toml"
    calibration.write_text(
        f"[camera]\nwidth = {CAMERA.width}\nheight = {CAMERA.height}\nfx = {CAMERA.f}\nfy = {CAMERA.f}\n"
        f"cx = {(CAMERA.width - 1) / 2}\ncy = {(CAMERA.height - 1) / 2}\n"
    )
    return video, calibration, len(path)


def test_tool_moving_10_cm_moves_the_tcp_10_cm_the_same_way(video_and_calibration):
    video, calibration, frames = video_and_calibration
    env = TeleopEnv("lift")
    env.task.horizon = frames + 30  # the video's length and time to settle
    device = MarkerDevice.open(video=video, calibration=calibration)
    start = env.reset(0)["robot0_eef_pos"].copy()
    fingers_open = np.ptp(env.obs["robot0_gripper_qpos"])  # the gap: robosuite's finger qpos are +g/2 and -g/2

    session = Session(env, device, max_fr=0, log=io.StringIO())
    result = session.run_episode(0, seed=0)
    device.close()

    assert result.ended_by == "horizon" and result.steps == frames + 30
    assert device.status == "marker: video tool.avi ended"
    moved = env.obs["robot0_eef_pos"] - start
    expected = np.array([0.0, MOVE[0], -MOVE[1]])  # camera right -> base left (+y), camera up -> +z
    print(f"\nTCP moved {np.round(moved * 1000, 2)} mm, |moved| = {np.linalg.norm(moved) * 1000:.2f} mm")
    assert np.linalg.norm(moved) == pytest.approx(0.10, abs=0.01)
    direction = moved @ expected / (np.linalg.norm(moved) * np.linalg.norm(expected))
    assert direction > np.cos(np.radians(5.0))
    assert np.linalg.norm(moved - expected) < 0.01
    assert np.abs(device.tracking_error).max() < 0.005
    assert device.command.gripper == 1.0  # the jaws closed
    assert fingers_open > 0.07
    assert np.ptp(env.obs["robot0_gripper_qpos"]) < 0.5 * fingers_open


def test_cli_runs_the_marker_device_from_a_video(video_and_calibration, capsys):
    from mjteleop.cli import main

    video, calibration, frames = video_and_calibration
    argv = ["lift", "--device", "marker", "--marker-video", str(video), "--marker-calibration", str(calibration),
            "--render", "none", "--episodes", "1", "--max-fr", "0"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "episode 0: failure in 1000 steps (horizon)" in out  # the tool moved but lifted nothing
    assert "insert" in out.lower()  # the device's keys are listed at start
