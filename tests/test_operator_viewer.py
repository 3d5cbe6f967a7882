"""The operator's tools in a real viewer window under Xvfb, driven by real key presses: review before
keeping, and the replay viewer you can scrub."""

from __future__ import annotations

import io
import queue
import re
import subprocess
import sys
import threading
import time

import h5py
import imageio.v3 as iio
import numpy as np
import pytest
from data_files import record
from test_display_native import Screen, reaped, xserver  # noqa: F401  (the fixture, shared)

from mjteleop.cli import main
from mjteleop.data.recorder import HDF5Recorder
from mjteleop.devices.scripted import ScriptedExpert
from mjteleop.env import TeleopEnv
from mjteleop.session import Session


@pytest.fixture
def screen(xserver, tmp_path):  # noqa: F811
    return Screen(xserver, tmp_path)


class Lines:
    """A subprocess's stdout, line by line, as it comes."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.seen: list[str] = []
        self._queue: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._pump, args=(proc,), daemon=True).start()

    def _pump(self, proc: subprocess.Popen) -> None:
        for line in proc.stdout:
            self._queue.put(line.rstrip("\n"))

    def wait_for(self, pattern: str, timeout: float = 90.0) -> str:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self._queue.get(timeout=0.5)
            except queue.Empty:
                continue
            self.seen.append(line)
            if re.search(pattern, line):
                return line
        raise AssertionError(f"no line matching {pattern!r} in:\n" + "\n".join(self.seen))


def _press(screen: Screen, window, key: str) -> None:
    wid, _, _, width, height = window
    screen.run("xdotool", "mousemove", "--window", str(wid), str(width // 2), str(height // 2))
    screen.run("xdotool", "key", key)


def test_review_keeps_one_episode_and_discards_the_next_with_real_keys(screen, tmp_path):
    out = tmp_path / "reviewed.hdf5"
    proc = subprocess.Popen(
        [sys.executable, "-m", "mjteleop", "lift", "--device", "scripted", "--review", "--episodes", "2",
         "--seed", "4", "--max-fr", "40", "--out", str(out)],
        env=screen.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    with reaped(proc):
        window = screen.wait_for_window(proc)
        lines = Lines(proc)
        lines.wait_for(r"^episode 0: review")
        time.sleep(0.5)
        shot = screen.shot(window)
        _press(screen, window, "Return")
        lines.wait_for(r"^episode 0: success in \d+ steps \(success, kept in review\)")
        lines.wait_for(r"^episode 1: review")
        _press(screen, window, "BackSpace")
        lines.wait_for(r"^episode 1: success in \d+ steps \(success, discarded in review\)")
        proc.wait(timeout=60)
        err = proc.stderr.read()
    assert proc.returncode == 0 and "Traceback" not in err, err
    with h5py.File(out, "r") as f:
        demos = sorted(f["data"].keys())
        assert demos == ["demo_1"]
        assert f["data/demo_1"].attrs["seed"] == 4  # the kept one is the first episode
    assert shot.std() > 20  # the held episode was on screen while waiting


@pytest.fixture(scope="module")
def two_demos(tmp_path_factory):
    path = tmp_path_factory.mktemp("scrub") / "two.hdf5"
    assert record(path, episodes=2, seed=0) == 0
    return path


def test_replay_viewer_pauses_steps_back_five_and_forward_five_and_changes_demo(screen, two_demos):
    proc = subprocess.Popen([sys.executable, "-m", "mjteleop", "replay", str(two_demos), "--render", "native"],
                            env=screen.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    with reaped(proc):
        window = screen.wait_for_window(proc)
        lines = Lines(proc)
        lines.wait_for(r"^demo_1: \d+ steps, max divergence 0 ")
        _press(screen, window, "Down")  # slower, twice: a loaded machine cannot miss the demo's end
        screen.run("xdotool", "key", "Down")
        lines.wait_for(r"^speed 0.25x$")
        screen.run("xdotool", "key", "space")
        paused, last = map(int, re.search(r"step (\d+) / (\d+) paused",
                                          lines.wait_for(r"^demo_1: step \d+ / \d+ paused")).groups())
        for _ in range(8):  # a few steps in, so that five back stays inside the demo
            screen.run("xdotool", "key", "Right")
        start = min(paused + 8, last)
        lines.wait_for(rf"^demo_1: step {start} / \d+ paused")
        time.sleep(1.0)
        at_start = screen.shot(window)
        for k in range(1, 6):
            screen.run("xdotool", "key", "Left")
            lines.wait_for(rf"^demo_1: step {start - k} / \d+ paused")
        time.sleep(1.0)
        back = screen.shot(window)
        for k in range(4, -1, -1):
            screen.run("xdotool", "key", "Right")
            lines.wait_for(rf"^demo_1: step {start - k} / \d+ paused")
        time.sleep(1.0)
        again = screen.shot(window)
        screen.run("xdotool", "key", "Up")  # faster
        lines.wait_for(r"^speed 0.5x$")
        screen.run("xdotool", "key", "Next")  # Page Down: the next demo, in a window of its own
        lines.wait_for(r"^demo_2: \d+ steps, max divergence 0 ")
        lines.wait_for(r"^showing demo_2 \(2 of 2\)$")
        window = screen.wait_for_window(proc)
        _press(screen, window, "1")  # demo_1 by its number
        screen.run("xdotool", "key", "Return")
        lines.wait_for(r"^showing demo_1 \(1 of 2\)$")
        window = screen.wait_for_window(proc)
        screen.close(window[0], proc)
        lines.wait_for(r"^max state divergence: 0$")
        err = proc.stderr.read()
    assert proc.returncode == 0 and "Traceback" not in err, err
    moved = (np.abs(back - at_start).max(axis=2) > 30).mean()
    same = (np.abs(again - at_start).max(axis=2) > 30).mean()
    print(f"\nscrub: {moved:.2%} of the window changed 5 steps back, {same:.3%} after 5 forward again")
    assert moved > 0.002  # five steps back shows another moment (arm and step text)
    assert same < 0.0005  # and five forward shows the very same one again


def test_video_overlay_shows_the_step_number_changing(tmp_path, capsys):
    path = tmp_path / "short.hdf5"
    env = TeleopEnv("lift")
    env.task.horizon = 8  # a short episode keeps the software-rendered video quick
    recorder = HDF5Recorder(path, env, device="scripted", keep_failed=True)
    try:
        Session(env, ScriptedExpert("lift", seed=2), max_fr=0, recorder=recorder, log=io.StringIO()).run(1, seed=2)
    finally:
        recorder.close()
    plain, marked = tmp_path / "plain.mp4", tmp_path / "marked.mp4"
    assert main(["replay", str(path), "--video", str(plain)]) == 0
    assert main(["replay", str(path), "--video", str(marked), "--overlay"]) == 0
    assert capsys.readouterr().out.strip().endswith("max state divergence: 0")
    with_text, without = iio.imread(marked).astype(int), iio.imread(plain).astype(int)
    assert len(with_text) == len(without) == 8
    box = (slice(0, 70), slice(0, 200))  # the overlay's top-left text box: task, demo and step, success
    step_row = (slice(28, 50), slice(0, 200))  # the "demo_1   step i / 8" line
    bright = lambda frame, region: int((frame[region].min(axis=2) > 180).sum())  # noqa: E731
    assert all(bright(f, box) > 100 for f in with_text)  # white text in every frame
    assert all(bright(f, box) == 0 for f in without)  # none without --overlay
    changes = [int((np.abs(a[step_row] - b[step_row]).max(axis=2) > 60).sum()) for a, b in zip(with_text, with_text[1:])]
    print(f"\noverlay: step-number pixels changed between frames: {changes}")
    assert all(c > 15 for c in changes)  # the step number changes on every frame
    task_row = (slice(0, 26), slice(0, 200))
    assert all(int((np.abs(a[task_row] - b[task_row]).max(axis=2) > 60).sum()) < 5 for a, b in zip(with_text, with_text[1:]))


@pytest.mark.parametrize("argv,message", [
    (["lift", "--device", "scripted", "--review", "--render", "none"], "--review holds each finished episode in the viewer"),
    (["replay", "missing.hdf5", "--overlay", "--render", "none"], "--overlay writes text into the --video frames"),
    (["replay", "missing.hdf5", "--video", "x.mp4", "--render", "native"], "--video renders offscreen"),
])
def test_operator_flag_mistakes_are_one_line_exit_2(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err


def test_the_overlay_says_rewound_and_asks_for_the_review():
    from mjteleop.devices.scripted import ScriptedExpert
    from mjteleop.display.overlay import help_columns, status_columns
    from mjteleop.session import LoopStatus

    status = LoopStatus(episode=2, step=64, note="rewound to 3.2 s", reviewing=True)
    labels, values = status_columns(status, ScriptedExpert("lift"), "Lift", 1000)
    rows = dict(zip(labels.splitlines(), values.splitlines()))
    assert rows["episode"] == "2   step 64 / 1000   rewound to 3.2 s"
    assert rows["REVIEW"] == "Enter or gripper button: keep   Backspace or reset button: discard"
    keys, effects = help_columns(ScriptedExpert("lift"))
    assert ("Enter / Backspace", "with --review: keep / discard the finished episode") in zip(keys.splitlines(), effects.splitlines())
