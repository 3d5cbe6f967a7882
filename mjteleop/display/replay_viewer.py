"""The replay viewer you can scrub (``mjteleop replay FILE --render native``).

Each demonstration is replayed headless first (its divergence is reported as usual), keeping
every step's full state; the window then shows any step of it: play and pause, one control step
forward or back, 0.25x to 8x, the next or previous demo, or a demo by number. Space, the arrows
and the page keys are the ones people expect from a player; in this passive viewer MuJoCo's own
meaning of them does not touch what is shown, and the digits' geom-group toggles are undone.
"""

from __future__ import annotations

import queue
import threading
import time
from typing import TYPE_CHECKING, TextIO

import mujoco
import mujoco.viewer

from mjteleop.display.native import DEFAULT_VIEW, _key_names, _TextFeed, check_display

if TYPE_CHECKING:
    from mjteleop.data.replay import Replayer, ReplayResult, Trajectory

SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)
FRAME_PERIOD = 0.02  # s between looks at the keys and the clock
KEYS = (
    ("Space", "pause / play"),
    ("Right / Left", "one control step forward / back (pauses)"),
    ("Up / Down", "faster / slower (0.25x .. 8x)"),
    ("Page Down / Page Up", "next / previous demo"),
    ("digits, Enter", "jump to demo_<digits>"),
    ("close the window", "end the replay"),
)


class ReplayViewer:
    """Shows the replayed demonstrations ``names`` of ``replayer``, one window per demo."""

    def __init__(self, replayer: Replayer, names: list[str], log: TextIO | None = None) -> None:
        check_display()
        self.replayer = replayer
        self.playlist = names  # played through in order; the keys reach every demo of the file
        self.names = replayer.names
        self.log = log
        self.dt = 1.0 / replayer.control_freq
        self.speed = 1.0
        self.paused = False
        self._keys: queue.Queue[str] = queue.Queue()
        self._key_names = _key_names()
        self._digits = ""
        self._results: dict[str, ReplayResult] = {}

    def run(self) -> list[ReplayResult]:
        """Show demos until the last one of the playlist has played out or the window is closed."""
        name: str | None = self.playlist[0]
        while name is not None:
            trajectory = self.replayer.trajectory(name)
            if name not in self._results:
                result = self._results[name] = trajectory.result
                self._say(f"{name}: {result.steps} steps, max divergence {result.divergence:g} ({result.seconds:.2f} s)")
            name = self._show(name, trajectory)
        return list(self._results.values())

    # -- one demo in one window ------------------------------------------------------------
    def _show(self, name: str, trajectory: Trajectory) -> str | None:
        """Show ``trajectory`` until the operator moves to another demo (its name) or it ends (None)."""
        model = trajectory.model
        data = mujoco.MjData(model)
        last = len(trajectory.states) - 1
        before = set(threading.enumerate())
        handle = mujoco.viewer.launch_passive(model, data, key_callback=self._on_key, show_left_ui=False,
                                              show_right_ui=False)
        thread = next((t for t in threading.enumerate() if t not in before), None)
        texts = _TextFeed(handle)
        self._say(f"showing {name} ({self.names.index(name) + 1} of {len(self.names)})")
        with handle.lock():
            for key, value in DEFAULT_VIEW.items():
                setattr(handle.cam, key, value)
            geomgroup = handle.opt.geomgroup.copy()
        step, position, clock, shown = 0, 0.0, time.perf_counter(), -1
        try:
            while handle.is_running():
                target = self._keys_to_action(name, step, last)
                if isinstance(target, str):
                    return target
                if target is not None:
                    step, position = target, float(target)
                now = time.perf_counter()
                if not self.paused:
                    position = min(position + (now - clock) / self.dt * self.speed, last)
                    step = int(position)
                    if step == last:
                        following = self._following(name)
                        if following is not None or shown == last:
                            return following
                clock = now
                if step != shown:
                    with handle.lock():
                        mujoco.mj_setState(model, data, trajectory.states[step], trajectory.flags)
                        mujoco.mj_forward(model, data)
                        handle.opt.geomgroup[:] = geomgroup  # the digits keys are ours here
                    texts.put(self._texts(name, step, last, bool(trajectory.success[step])))
                    handle.sync()
                    shown = step
                else:
                    with handle.lock():
                        handle.opt.geomgroup[:] = geomgroup
                    handle.sync()
                time.sleep(FRAME_PERIOD)
            return None
        finally:
            texts.close()
            handle.close()
            if thread is not None:  # a viewer thread left running hangs the interpreter's exit
                thread.join(timeout=10.0)

    def _following(self, name: str) -> str | None:
        """The playlist's demo after ``name``, if any."""
        if name in self.playlist:
            at = self.playlist.index(name)
            if at + 1 < len(self.playlist):
                return self.playlist[at + 1]
        return None

    def _keys_to_action(self, name: str, step: int, last: int) -> int | str | None:
        """Apply the queued keys: a new step, another demo's name, or None (nothing to move)."""
        moved: int | None = None
        while True:
            try:
                key = self._keys.get_nowait()
            except queue.Empty:
                return moved
            at = moved if moved is not None else step
            if key == "space":
                self.paused = not self.paused
                if not self.paused and at == last:  # play at the end: from the start again
                    moved = at = 0
                self._say(f"{name}: step {at} / {last} {'paused' if self.paused else 'playing'}")
            elif key in ("right", "left"):
                self.paused = True
                moved = min(last, at + 1) if key == "right" else max(0, at - 1)
                self._say(f"{name}: step {moved} / {last} paused")
            elif key in ("up", "down"):
                index = SPEEDS.index(self.speed) + (1 if key == "up" else -1)
                self.speed = SPEEDS[min(max(index, 0), len(SPEEDS) - 1)]
                self._say(f"speed {self.speed:g}x")
            elif key in ("page_down", "page_up"):
                index = self.names.index(name) + (1 if key == "page_down" else -1)
                if 0 <= index < len(self.names):
                    return self.names[index]
            elif len(key) == 1 and key.isdigit():
                self._digits += key
            elif key == "enter" and self._digits:
                wanted, self._digits = f"demo_{int(self._digits)}", ""
                if wanted in self.names:
                    return wanted
                self._say(f"no {wanted} in the file")

    def _texts(self, name: str, step: int, last: int, success: bool) -> list:
        font, grid = mujoco.mjtFontScale.mjFONTSCALE_150, mujoco.mjtGridPos
        state = "PAUSED" if self.paused else "playing"
        status = (
            "demo\nstep\ntime\nspeed\nsuccess",
            f"{name}  ({self.names.index(name) + 1} of {len(self.names)})\n{step} / {last}\n"
            f"{step * self.dt:.2f} s\n{self.speed:g}x  {state}\n{'yes' if success else 'no'}",
        )
        keys = ("\n".join(k for k, _ in KEYS), "\n".join(e for _, e in KEYS))
        return [(font, grid.mjGRID_TOPLEFT, *status), (font, grid.mjGRID_BOTTOMLEFT, *keys)]

    def _on_key(self, code: int) -> None:
        """Runs on the viewer's thread: hand the key to the control loop."""
        name = self._key_names.get(code)
        if name is not None:
            self._keys.put(name)

    def _say(self, line: str) -> None:
        print(line, file=self.log, flush=True)

