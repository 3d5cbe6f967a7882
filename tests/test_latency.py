"""Latency instrumentation: device stamps, the session's meter, the HUD's speed line (numbers in benchmarks/bench_latency.py)."""

from __future__ import annotations

import re
import time

import numpy as np
import pytest
from virtual_gamepad import VirtualGamepad

from mjteleop.devices.gamepad import Gamepad
from mjteleop.devices.scripted import ScriptedExpert
from mjteleop.display.overlay import status_columns
from mjteleop.env import TeleopEnv
from mjteleop.latency import LatencyMeter, percentiles
from mjteleop.session import LoopStatus, Session

HUD = re.compile(r"latency (\d+)/(\d+) ms")


def test_percentiles_of_known_inputs_over_the_recent_window():
    assert percentiles([0.010, 0.020, 0.030, 0.040]) == pytest.approx((0.025, 0.0385))
    meter = LatencyMeter(window=100)
    assert meter.summary() is None
    meter.stepped(0.0, 5.0)  # no new input: nothing to time
    meter.drawn(5.1)
    assert meter.summary() is None and not meter.to_ctrl
    for i in range(1, 201):  # input i arrives at 10 i s; its step begins i/2 ms later, its frame i ms later
        meter.stepped(10.0 * i, 10.0 * i + i * 0.5e-3)
        meter.drawn(10.0 * i + i * 1e-3)
    p50, p95 = meter.summary()  # the frames of the last 100 inputs: 101 .. 200 ms
    print(f"known inputs 101..200 ms: p50 {p50 * 1e3:.2f} ms, p95 {p95 * 1e3:.2f} ms")
    assert (p50, p95) == pytest.approx((0.1505, 0.19505), abs=1e-9)
    assert percentiles(meter.to_ctrl) == pytest.approx((0.07525, 0.097525), abs=1e-9)
    ctrl_only = LatencyMeter()
    for i in range(1, 11):
        ctrl_only.stepped(float(i), i + i * 1e-3)  # no display: the summary is input to ctrl
    assert ctrl_only.summary() == pytest.approx((0.0055, 0.00955), abs=1e-9)


def test_hud_speed_line_shows_p50_and_p95_once_there_is_input():
    device = ScriptedExpert("lift", seed=0)
    status = LoopStatus(realtime_factor=1.0, loop_time=0.004)
    _, values = status_columns(status, device, "lift", 1000)
    speed = values.splitlines()[-2]
    assert speed == "1.00x real time, loop 4.0 ms"
    status.latency = (0.0382, 0.0614)
    speed = status_columns(status, device, "lift", 1000)[1].splitlines()[-2]
    print(speed)
    assert speed == "1.00x real time, loop 4.0 ms, latency 38/61 ms"


def test_gamepad_stamps_input_when_it_is_taken_from_sdl(xbox):
    pad, device = xbox
    device.reset()
    device.read({})
    assert device.read({}).stamp == 0.0  # nothing new
    pad.set_axis("leftx", 32767)
    before = time.perf_counter()
    device.poll()  # between control steps
    after = time.perf_counter()
    time.sleep(0.01)
    pad.press("a")  # more input before the read: the command keeps the oldest stamp
    command = device.read({})
    print(f"stamp {1e3 * (command.stamp - before):.3f} ms after the poll began")
    assert before <= command.stamp <= after
    assert command.twist[1] == pytest.approx(-1.0)  # left stick right: -y
    assert device.read({}).stamp == 0.0
    pad.release("a")
    before = time.perf_counter()
    command = device.read({})  # no poll in between: the read itself takes it
    assert before <= command.stamp <= time.perf_counter()


class StickMover:
    """The session's live display: moves the virtual stick every few steps and keeps the HUD's speed line."""

    live = True

    def __init__(self, pad: VirtualGamepad, device: Gamepad, every: int = 3, moves: int = 8) -> None:
        self.pad, self.device, self.every, self.moves = pad, device, every, moves
        self.renders = 0
        self.moved: list[float] = []  # when each move was made
        self.lines: list[str] = []

    def render(self, status: LoopStatus) -> bool:
        self.lines.append(status_columns(status, self.device, "lift", 1000)[1].splitlines()[-2])
        self.renders += 1
        if self.renders % self.every == 0:
            if len(self.moved) < self.moves:
                self.moved.append(time.perf_counter())
                self.pad.set_axis("leftx", 32767 if len(self.moved) % 2 else 0)
            else:
                self.pad.tap("y")  # reset: the episode ends
        return True


def test_session_times_each_stick_move_to_its_control_step_and_frame(xbox):
    pad, device = xbox
    env = TeleopEnv("lift")
    display = StickMover(pad, device)
    session = Session(env, device, max_fr=20, display=display)  # paced: the pad is polled between steps
    session.latency = LatencyMeter(keep=True)
    result = session.run_episode(0, seed=0)
    samples = session.latency.samples
    print(f"{result.steps} steps, {len(display.moved)} stick moves, {len(samples)} timed; HUD: {display.lines[-1]}")
    assert result.ended_by == "reset" and len(samples) == len(display.moved) == 8
    for moved, sample in zip(display.moved, samples):
        assert moved <= sample.stamp <= sample.ctrl <= sample.frame  # taken after it was made, then stepped, then drawn
    assert not HUD.search(display.lines[0])  # before any input
    numbers = [tuple(map(int, m.groups())) for line in display.lines if (m := HUD.search(line))]
    assert numbers and all(p50 <= p95 for p50, p95 in numbers)
    frames = np.array([s.frame - s.stamp for s in samples])
    assert numbers[-1] == tuple(round(v * 1e3) for v in np.percentile(frames, (50, 95)))  # the last line: all 8 moves


class LoggedRecorder:
    """The real HDF5 recorder, each call noted in a log the display writes to as well."""

    def __init__(self, recorder, log: list[str]) -> None:
        self.recorder, self.log = recorder, log

    def __getattr__(self, name):
        method = getattr(self.recorder, name)

        def logged(*args, **kwargs):
            self.log.append(name)
            return method(*args, **kwargs)
        return logged


class LoggedDisplay:
    live = True

    def __init__(self, log: list[str]) -> None:
        self.log = log

    def render(self, status: LoopStatus) -> bool:
        self.log.append("render")
        return True


def test_the_display_has_the_frame_before_the_recorder_renders_its_cameras(tmp_path):
    """Recording cameras costs ~15 ms a step: the frame goes out first, and the file is still the one recorded."""
    from mjteleop.data.recorder import HDF5Recorder
    from mjteleop.data.replay import Replayer

    env = TeleopEnv("lift")
    log: list[str] = []
    recorder = HDF5Recorder(tmp_path / "demo.hdf5", env, device="scripted", cameras=["agentview"])
    session = Session(env, ScriptedExpert("lift", seed=1), max_fr=0, recorder=LoggedRecorder(recorder, log),
                      display=LoggedDisplay(log))
    (result,) = session.run(1, seed=1)
    recorder.close()
    steps = [entry for entry in log if entry in ("record", "render", "observe")]
    assert result.success and steps[:6] == ["record", "render", "observe"] * 2
    assert steps.count("observe") == steps.count("record") == result.steps  # every step observed, after its frame
    replayer = Replayer(tmp_path / "demo.hdf5", mode="actions")
    try:
        (replayed,) = replayer.run(log=None)
    finally:
        replayer.close()
    print(f"{result.steps} steps recorded with a camera, frame first; replay divergence {replayed.divergence:g}")
    assert replayed.steps == result.steps and replayed.divergence == 0.0
