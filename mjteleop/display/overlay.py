"""The status and help text a display shows over the scene, as (labels, values) columns."""

from __future__ import annotations

from mjteleop.devices.device import Device
from mjteleop.session import LoopStatus

HELP_KEY = "F9"  # not a MuJoCo viewer key, nor a default key of any device
KEEP_KEY, DISCARD_KEY = "Enter", "Backspace"  # the viewer's keys while an episode is held for review


def status_columns(status: LoopStatus, device: Device, task: str, horizon: int) -> tuple[str, str]:
    """Task, device, recording, episode and step, success, speed: one line each."""
    device_line = f"{device.status} (connected)" if device.connected else device.status
    recording = f"on, {status.episodes_kept} kept" if status.recording else "off"
    speed = f"{status.realtime_factor:.2f}x real time, loop {status.loop_time * 1e3:.1f} ms"
    if status.latency is not None:
        speed += f", latency {status.latency[0] * 1e3:.0f}/{status.latency[1] * 1e3:.0f} ms"
    if status.behind:
        speed += ", falling behind"
    episode = f"{status.episode}   step {status.step} / {horizon}" + ("   PAUSED" if status.paused else "")
    if status.note:
        episode += f"   {status.note}"
    rows = [
        ("task", task),
        ("device", device_line),
        ("recording", recording),
        ("episode", episode),
        ("success", "yes" if status.success else "no"),
        ("speed", speed),
        (HELP_KEY, "help"),
    ]
    if status.reviewing:
        rows.insert(4, ("REVIEW", f"{KEEP_KEY} or gripper button: keep   {DISCARD_KEY} or reset button: discard"))
    return "\n".join(r[0] for r in rows), "\n".join(r[1] for r in rows)


def help_columns(device: Device) -> tuple[str, str]:
    """The device's bindings and the session's own key."""
    rows = [
        *device.bindings(),
        (f"{KEEP_KEY} / {DISCARD_KEY}", "with --review: keep / discard the finished episode"),
        (HELP_KEY, "hide this help"),
        ("close the window", "end the session"),
    ]
    return "\n".join(r[0] for r in rows), "\n".join(r[1] for r in rows)
