"""MarkerDevice on synthetic image sequences: mapping, clutch, re-zero, rate limit, outliers, loss, jaws."""

from __future__ import annotations

import numpy as np
import pytest
from marker_scene import HELD, Camera, render, rotation, tool

from mjteleop.command import Event
from mjteleop.command import MAX_STEP_ROTATION as STEP_ROTATION
from mjteleop.command import MAX_STEP_TRANSLATION as STEP_POSITION
from mjteleop.devices.marker.device import MarkerDevice
from mjteleop.devices.marker.plot import LivePlot
from mjteleop.devices.marker.source import SequenceSource

CAMERA = Camera()
START = np.array([0.0, 0.02, 0.45])  # tool position in the camera frame, m


def frames(positions, turns=None, gaps=None, noise: float = 2.0) -> list[np.ndarray]:
    """One image per tool pose (``None`` as a position: the tool is out of view)."""
    images = []
    for index, position in enumerate(positions):
        markers = [] if position is None else tool(position, HELD if turns is None else turns[index], 0.09 if gaps is None else gaps[index])
        images.append(render(CAMERA, markers, noise=noise, seed=index, supersample=2))
    return images


def line(start, end, steps: int) -> list[np.ndarray]:
    return [start + (end - start) * i / steps for i in range(steps + 1)]


def device(images, **options) -> MarkerDevice:
    return MarkerDevice(SequenceSource(images), CAMERA.calibration(), **options)


def twists(marker: MarkerDevice, count: int, observation=None) -> np.ndarray:
    return np.array([marker.read(observation or {}).twist.copy() for _ in range(count)])


def travelled(steps: np.ndarray) -> np.ndarray:
    """Base-frame displacement (m) and rotation vector (rad) that a run of twists commands."""
    return np.concatenate([steps[:, :3].sum(axis=0) * STEP_POSITION, steps[:, 3:].sum(axis=0) * STEP_ROTATION])


@pytest.mark.parametrize(
    ("camera_move", "base_move"),
    [
        ([0.0, 0.0, -0.06], [0.06, 0.0, 0.0]),  # toward the camera: forward
        ([0.06, 0.0, 0.0], [0.0, 0.06, 0.0]),  # to the user's left (image right): left
        ([0.0, -0.06, 0.0], [0.0, 0.0, 0.06]),  # up: up
    ],
)
def test_tool_motion_maps_to_the_base_frame_one_to_one(camera_move, base_move):
    path = line(START, START + np.array(camera_move), 12) + [START + np.array(camera_move)] * 8
    marker = device(frames(path))
    moved = travelled(twists(marker, len(path)))
    np.testing.assert_allclose(moved[:3], base_move, atol=0.001)
    assert np.abs(moved[3:]).max() < np.radians(1.0)


def test_turning_the_tool_turns_the_gripper_about_the_same_base_axis():
    # 25 degrees about the camera's up axis (-y), i.e. about the base's z axis.
    turns = [rotation([0.0, -np.radians(25.0) * min(i, 10) / 10, 0.0]) @ HELD for i in range(18)]
    marker = device(frames([START] * 18, turns))
    moved = travelled(twists(marker, 18))
    np.testing.assert_allclose(moved[3:], [0.0, 0.0, np.radians(25.0)], atol=np.radians(0.5))
    assert np.abs(moved[:3]).max() < 0.002  # the marker centre turns in place


def test_clutch_lets_the_tool_be_repositioned():
    out, back = START + [0.0, 0.0, -0.05], START
    path = line(START, out, 10) + [out] * 6 + line(out, back, 10) + line(back, out, 10) + [out] * 6
    marker = device(frames(path))
    first = twists(marker, 17)
    assert marker.key_pressed("insert")  # release: move back freely
    released = twists(marker, 10)
    assert not marker.engaged and marker.status == "marker: clutch released (Insert to engage)"
    marker.key_pressed("insert")
    second = twists(marker, 17)
    assert np.abs(released).max() == 0.0
    np.testing.assert_allclose(travelled(np.vstack([first, released, second]))[:3], [0.10, 0.0, 0.0], atol=0.0015)


def test_rezero_takes_the_current_pose_as_origin():
    shifted = START + [0.03, 0.0, 0.0]  # the tool sits 3 cm to the side after the re-zero
    path = [START] * 5 + [shifted] * 5
    plain = travelled(twists(device(frames(path)), 10))
    rezeroed = device(frames(path))
    twists(rezeroed, 5)
    rezeroed.key_pressed("home")
    after = twists(rezeroed, 5)
    assert plain[1] == pytest.approx(0.03, abs=0.001)  # without it the arm follows the 3 cm
    assert np.abs(travelled(after)).max() < 0.0005  # with it only pose noise is left


def test_a_fast_jump_never_exceeds_the_per_step_maximum_and_arrives_whole():
    jumped = START + [0.0, 0.0, -0.08]  # 8 cm toward the camera between two frames
    path = [START] * 3 + [jumped] * 12
    steps = twists(device(frames(path)), len(path))
    assert np.abs(steps).max() <= 1.0
    assert steps[:, 0].max() == pytest.approx(1.0)  # the limit was reached, not just the filter
    assert travelled(steps)[0] == pytest.approx(0.08, abs=0.001)


def test_sensitivity_scales_the_motion_and_the_limit_still_holds():
    end = START + [0.0, 0.0, -0.05]
    path = line(START, end, 5) + [end] * 10
    steps = twists(device(frames(path), pos_sensitivity=3.0), len(path))
    assert np.abs(steps).max() <= 1.0
    assert travelled(steps)[0] == pytest.approx(0.15, abs=0.003)


def test_a_misdetection_far_away_is_dropped():
    end = START + [0.0, 0.0, -0.04]
    path = line(START, end, 10) + [end] * 8
    glitched = list(path)
    glitched[6] = path[6] + [0.12, -0.08, 0.0]  # one frame sees the tool 14 cm away
    marker = device(frames(glitched))
    steps = twists(marker, len(path))
    assert marker.rejected == 1
    assert np.abs(steps[:, :3]).max() < 0.2  # no spike: 4 cm over 10 steps is 0.08 per step
    assert travelled(steps)[0] == pytest.approx(0.04, abs=0.0015)


def test_losing_the_tool_holds_still_and_shows_it_then_resumes_without_a_jump():
    here, there = START, START + [0.0, -0.04, 0.0]  # moved 4 cm up while out of view
    path = [here] * 4 + [None] * 8 + [there] * 4 + line(there, there + [0.0, 0.0, -0.03], 6) + [there + [0.0, 0.0, -0.03]] * 6
    marker = device(frames(path))
    before = twists(marker, 4)
    assert marker.connected and marker.status == "marker: tracking"
    lost = twists(marker, 8)
    assert not marker.connected
    assert marker.status == "marker: tool marker 0 not visible, holding still"
    back = twists(marker, len(path) - 12)
    assert marker.connected
    assert np.abs(np.vstack([before, lost])).max() < 0.02 and np.abs(lost).max() == 0.0
    moved = travelled(back)
    assert moved[2] == pytest.approx(0.0, abs=0.001)  # the 4 cm made while unseen is not replayed
    assert moved[0] == pytest.approx(0.03, abs=0.001)  # the motion after it is


def test_a_single_dropped_frame_loses_no_motion():
    end = START + [0.0, 0.0, -0.05]
    path = line(START, end, 10) + [end] * 8
    images = frames(path)
    images[5] = render(CAMERA, [], seed=5, supersample=2)
    assert travelled(twists(device(images), len(path)))[0] == pytest.approx(0.05, abs=0.001)


def test_gripper_follows_the_jaws_and_the_key_overrides_until_they_move():
    gaps = [0.09] * 3 + [0.035] * 3 + [0.09] * 3 + [0.09] * 3 + [0.035] * 2
    marker = device(frames([START] * len(gaps), gaps=gaps, noise=6.0))
    grips = [marker.read({}).gripper for _ in range(9)]
    assert grips == [-1.0] * 3 + [1.0] * 3 + [-1.0] * 3
    assert marker.key_pressed("enter")
    assert [marker.read({}).gripper for _ in range(3)] == [1.0] * 3  # jaws still open: key holds
    assert [marker.read({}).gripper for _ in range(2)] == [1.0] * 2  # jaws close: agrees


def test_reset_opens_the_gripper_then_syncs_it_with_the_jaws():
    marker = device(frames([START] * 4, gaps=[0.035] * 4))
    assert marker.read({}).gripper == 1.0
    marker.reset()
    assert marker.command.gripper == -1.0 and marker.command.events == Event.NONE
    assert marker.read({}).gripper == 1.0


def test_end_of_video_holds_still():
    marker = device(frames([START] * 2))
    twists(marker, 2)
    assert marker.connected
    assert np.abs(twists(marker, 3)).max() == 0.0
    assert not marker.connected and marker.status == "marker: frames ended"


def test_tracking_error_is_where_the_commands_put_the_tcp_minus_where_it_is():
    end = START + [0.0, 0.0, -0.05]
    path = line(START, end, 10) + [end] * 10
    marker = device(frames(path))
    still = {"robot0_eef_pos": np.array([0.1, 0.0, 1.0])}
    for _ in range(len(path)):
        marker.read(still)
    # A TCP that never moved is behind by everything commanded but the last step.
    commanded = marker._goal - still["robot0_eef_pos"]
    assert commanded[0] == pytest.approx(0.05, abs=0.001)
    np.testing.assert_allclose(marker.tracking_error, commanded - marker.command.twist[:3] * STEP_POSITION)


def test_plot_receives_the_commanded_twist_and_the_error():
    path = line(START, START + [0.0, 0.0, -0.03], 6)
    plot = LivePlot(history=20, redraw_interval=0.0, show=False)
    marker = device(frames(path), plot=plot)
    tcp = {"robot0_eef_pos": np.zeros(3)}
    for _ in range(len(path)):
        marker.read(tcp)
        np.testing.assert_array_equal(plot.commanded[-1], marker.command.twist[:3])
        np.testing.assert_allclose(plot.error[-1], marker.tracking_error * 1000.0)
    assert plot.commanded[:, 0].sum() * STEP_POSITION == pytest.approx(0.03 - 0.0, abs=0.01)
    marker.close()


def test_episode_keys_become_events_once_and_bindings_list_every_key():
    marker = device(frames([START] * 4))
    assert not marker.key_pressed("space") and not marker.key_pressed("z")  # the viewer's keys stay the viewer's
    marker.key_pressed("9")
    marker.key_pressed("8")
    assert marker.read({}).events == Event.RESET | Event.PAUSE
    assert marker.read({}).events == Event.NONE
    marker.key_pressed("f12")
    assert marker.read({}).events == Event.QUIT
    names = [control for control, _ in marker.bindings()]
    assert {"insert", "home", "enter", "9", "8", "f12", "close / open the jaws"} <= set(names)
