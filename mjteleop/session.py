"""The episode loop: device -> command -> IK -> simulation -> recorder, paced and displayed."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from typing import Protocol, TextIO, runtime_checkable

import numpy as np
from loop_rate_limiters import RateLimiter

from mjteleop.command import Event
from mjteleop.devices.device import Device
from mjteleop.env import TeleopEnv
from mjteleop.feedback import FeedbackSensor
from mjteleop.latency import LatencyMeter
from mjteleop.rewind import Rewinder

NOTE_SECONDS = 2.0  # how long a notice such as "rewound to 3.2 s" stays on screen
STEPS_AFTER_SUCCESS = 10  # robosuite's collector ends an episode once success has held this many more steps
POLL_PERIOD = 0.004  # s between polls of a queued device (a gamepad) while the loop waits for the next step


@dataclass
class EpisodeResult:
    """What one episode did."""

    index: int
    seed: int | None
    success: bool  # the task succeeded at the episode's last step
    steps: int
    wall_time: float
    ended_by: str  # "success", "horizon", "reset", "quit"
    review: str = ""  # with review: "kept" or "discarded" by the operator


@dataclass
class LoopStatus:
    """What the display shows about the running session."""

    episode: int = 0
    step: int = 0
    success: bool = False
    paused: bool = False
    recording: bool = False
    realtime_factor: float = 0.0  # simulated time / wall time in this episode
    loop_time: float = 0.0  # s of work per control step (device, IK, physics, display), smoothed
    behind: bool = False  # the last 20 steps were each late
    latency: tuple[float, float] | None = None  # s from device input to frame (p50, p95), see mjteleop.latency
    episodes_kept: int = 0
    messages: list[str] = field(default_factory=list)
    reviewing: bool = False  # the episode has ended and waits to be kept or discarded
    note: str = ""  # a short notice, e.g. "rewound to 3.2 s"


class Recorder(Protocol):
    """Receives every step of every episode; decides what is kept (see mjteleop.data)."""

    def begin(self, env: TeleopEnv, seed: int | None) -> None: ...
    def record(self, action: np.ndarray) -> None: ...
    def observe(self) -> None: ...
    def rewind(self, steps: int) -> None: ...  # drop every step from ``steps`` on
    def end(self, result: EpisodeResult) -> bool: ...


class Display(Protocol):
    """Shows the simulation; ``render`` returns False when the user closed it. A display whose
    ``live`` attribute is True has the frame in hand when ``render`` returns (the HUD's latency)."""

    def render(self, status: LoopStatus) -> bool: ...


@runtime_checkable
class Reviewer(Protocol):
    """A display that also takes the keep/discard decision of a reviewed episode (the viewer's keys)."""

    def decision(self) -> bool | None: ...  # True keep, False discard, None not yet; asking consumes it


class Session:
    """Runs episodes of ``env`` driven by ``device``, like robosuite's demonstration collector.

    Each episode: reset, teleoperate, and once the task succeeds run ``STEPS_AFTER_SUCCESS``
    more steps. The device's RESET ends an episode early, QUIT ends the session (finished
    episodes are kept), PAUSE freezes the simulation while input is still read, REWIND goes
    back one second (see :mod:`mjteleop.rewind`). With ``review`` a finished episode is held
    until the operator keeps it (gripper button, or Enter in the viewer) or discards it (reset
    button, Backspace); rewinding from there takes the episode up again. ``rumble`` sends the
    device the events of :mod:`mjteleop.feedback` each step.
    """

    def __init__(
        self,
        env: TeleopEnv,
        device: Device,
        max_fr: float = 20.0,
        recorder: Recorder | None = None,
        display: Display | None = None,
        log: TextIO | None = None,
        review: bool = False,
        rumble: bool = True,
    ) -> None:
        self.env = env
        self.device = device
        self.max_fr = max_fr
        self.recorder = recorder
        self.display = display
        self.log = log  # None: whatever sys.stdout is when a line is printed
        self.status = LoopStatus(recording=recorder is not None)
        self.quit = False
        self._said_behind = False
        self._action = np.zeros(7)
        self.review = review
        self.rewinder = Rewinder(env, device)
        feels = type(device).feedback is not Device.feedback  # only devices with haptics get events
        self.sensor = FeedbackSensor(env) if rumble and feels else None
        self.latency = LatencyMeter()
        self._polls = type(device).poll is not Device.poll
        self._live = bool(getattr(display, "live", False))  # shows each frame as rendered (not a video written later)

    def run(self, episodes: int | None, seed: int | None = 0) -> list[EpisodeResult]:
        """Run ``episodes`` episodes (None: until quit) with seeds ``seed``, ``seed + 1``, ..."""
        results: list[EpisodeResult] = []
        index = 0
        while not self.quit and (episodes is None or index < episodes):
            episode_seed = None if seed is None else seed + index
            result = self.run_episode(index, episode_seed)
            if result.ended_by == "quit" and result.steps == 0:
                break
            results.append(result)
            discarded = result.review == "discarded"  # by the operator: never written
            kept = self.recorder.end(result) if self.recorder is not None and not discarded else False
            self.status.episodes_kept += int(kept)
            note = ", kept" if kept else (", discarded" if self.recorder is not None or discarded else "")
            note += " in review" if result.review else ""
            print(
                f"episode {index}: {'success' if result.success else 'failure'} in {result.steps} steps "
                f"({result.ended_by}{note})",
                file=self.log or sys.stdout,
                flush=True,
            )
            index += 1
        return results

    def run_episode(self, index: int, seed: int | None) -> EpisodeResult:
        """One episode: until the task has held success for ``STEPS_AFTER_SUCCESS`` more steps, the
        horizon, a reset or quit."""
        env, device, status, action = self.env, self.device, self.status, self._action
        rewinder, sensor, latency = self.rewinder, self.sensor, self.latency
        obs = env.reset(seed)
        device.reset()
        rewinder.begin()
        if sensor is not None:
            sensor.begin()
        if self.recorder is not None:
            self.recorder.begin(env, seed)
        status.episode, status.step, status.success, status.paused = index, 0, False, False
        status.note = ""
        limiter = RateLimiter(self.max_fr, warn=False) if self.max_fr > 0 else None
        start = time.perf_counter()
        held, ended_by, late_steps, review, note_time = 0, "horizon", 0, "", 0.0
        while True:
            tick = time.perf_counter()
            observe = False  # the recorder takes this step's observation once the display has the frame
            rewinder.capture(held)
            if env.steps >= env.task.horizon or held > STEPS_AFTER_SUCCESS:
                ended_by = "success" if held > STEPS_AFTER_SUCCESS else "horizon"
                if not self.review:
                    break
                review = self._review()
                if review != "rewind":
                    break
                review, command, events = "", device.command, Event.REWIND  # taken up again: back 1 s
            else:
                command = device.read(obs)
                events = command.events
            if events & Event.QUIT:
                self.quit, ended_by = True, "quit"
                break
            if events & Event.RESET:
                ended_by = "reset"
                break
            if events & Event.PAUSE:
                status.paused = not status.paused
            if events & Event.REWIND:
                held = rewinder.rewind().held
                obs = env.obs
                if self.recorder is not None:
                    self.recorder.rewind(env.steps)
                if sensor is not None:
                    sensor.sense(held > 0)  # the restored moment's conditions are not new events
                status.step, status.success = env.steps, held > 0
                status.note, note_time = f"rewound to {env.steps * env.control_dt:.1f} s", time.monotonic()
            elif not status.paused:
                env.command_action(command, action)  # absolute targets become the delta that brings the arm there
                if self.recorder is not None:
                    self.recorder.record(action)
                latency.stepped(command.stamp, time.perf_counter())
                obs = env.step(action)
                observe = self.recorder is not None
                status.step = env.steps
                held = held + 1 if env.success() else 0  # like robosuite: success must hold, not blink
                status.success = held > 0
                if sensor is not None:
                    device.feedback(sensor.sense(status.success))
            if status.note and time.monotonic() - note_time > NOTE_SECONDS:
                status.note = ""
            shown = True
            if self.display is not None:
                shown = self.display.render(status)  # before the recorder, which may render its cameras
                if shown and self._live:
                    latency.drawn(time.perf_counter())
            if observe:
                self.recorder.observe()
            if not shown:
                self.quit, ended_by = True, "quit"
                break
            status.latency = latency.summary()
            work = time.perf_counter() - tick
            status.loop_time = work if status.loop_time == 0.0 else status.loop_time + 0.1 * (work - status.loop_time)
            if limiter is not None:
                self._wait(limiter)
                late_steps = late_steps + 1 if limiter.slack < -0.1 * limiter.period else 0
                status.behind = late_steps >= 20
                if status.behind and not self._said_behind:
                    self._said_behind = True
                    print(f"note: each step takes {status.loop_time * 1e3:.0f} ms, more than the "
                          f"{limiter.period * 1e3:.0f} ms of real time at --max-fr {self.max_fr:g}; "
                          "running slower than real time (said once)", file=sys.stderr, flush=True)
            elapsed = time.perf_counter() - start
            status.realtime_factor = env.steps * env.control_dt / elapsed if elapsed > 0 else 0.0
        return EpisodeResult(index, seed, status.success, env.steps, time.perf_counter() - start, ended_by, review)

    def _wait(self, limiter: RateLimiter) -> None:
        """Until the next step; a device whose input waits in a queue is polled meanwhile, to time it."""
        if self._polls:
            while limiter.remaining() > POLL_PERIOD:
                time.sleep(POLL_PERIOD)
                self.device.poll()
        limiter.sleep()

    def _review(self) -> str:
        """Hold the finished episode until the operator decides: "kept", "discarded" or "rewind".

        The device's gripper button keeps, its reset button discards, its rewind button takes the
        episode up again; the viewer's Enter and Backspace keep and discard. Quitting keeps nothing.
        """
        device, status, display = self.device, self.status, self.display
        status.reviewing = True
        gripper = device.command.gripper
        limiter = RateLimiter(20.0, warn=False)
        asked = False
        if isinstance(display, Reviewer):
            display.decision()  # a key pressed before this review does not decide it
        try:
            while True:
                if display is not None and not display.render(status):
                    self.quit = True
                    return "discarded"
                if not asked:  # once the display shows the question
                    print(f"episode {status.episode}: review: keep (gripper button, Enter) or discard "
                          "(reset button, Backspace)", file=self.log or sys.stdout, flush=True)
                    asked = True
                command = device.read(self.env.obs)
                if command.events & (Event.QUIT | Event.RESET):
                    self.quit = bool(command.events & Event.QUIT)
                    return "discarded"
                if command.events & Event.REWIND:
                    return "rewind"
                if command.gripper != gripper:
                    command.gripper = gripper  # the button press decided; the episode's gripper stays
                    return "kept"
                decision = display.decision() if isinstance(display, Reviewer) else None  # Enter / Backspace
                if decision is not None:
                    return "kept" if decision else "discarded"
                limiter.sleep()
        finally:
            status.reviewing = False

