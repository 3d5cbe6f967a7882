"""The platform paths that can run on Linux: macOS's mjpython re-run, Wayland and a keyboard without pynput.

The mjpython tests inject the platform ("darwin" for ``sys.platform``) and the executable's
location, and really ``exec`` a stub ``mjpython`` that records its argv and exits with a known
code. The keyboard fallback runs pynput for real where it has no backend (no X display in a
Wayland session; a backend name it does not have), and its press-to-nudge, like hold-to-move
through XWayland, drives a real viewer window under Xvfb with xdotool.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from test_display_native import Screen, reaped, screen, xserver  # noqa: F401 (fixtures)

from mjteleop.cli import _render_mode, build_parser
from mjteleop.command import MAX_STEP_ROTATION, MAX_STEP_TRANSLATION
from mjteleop.display import viewer_window_system
from mjteleop.display.mjpython import RELAUNCHED, MjpythonError, mjpython_command

STUB = """#!/bin/sh
# a stand-in for MuJoCo's mjpython: record how it was called, exit with a known code
{ printf '%s\\n' "$0" "$@"; printf 'marker=%s\\n' "$MJTELEOP_UNDER_MJPYTHON"; } > "$MJPYTHON_RECORD"
exit 7
"""


def stub_mjpython(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "mjpython"
    path.write_text(STUB)
    path.chmod(0o755)
    return path


# -- macOS: mjpython --------------------------------------------------------------------------


def test_mjpython_command_beside_python_then_path_else_one_line(tmp_path, monkeypatch):
    args = ["lift", "--device", "xbox", "--out", "my demos.hdf5"]
    python = str(tmp_path / "venv" / "bin" / "python")
    elsewhere = tmp_path / "elsewhere"
    env = {"PATH": str(elsewhere)}
    for platform in ("linux", "win32"):
        assert mjpython_command(args, platform=platform, executable=python, environ=env) is None

    with pytest.raises(MjpythonError) as error:  # nowhere: one line that says how to run it
        mjpython_command(args, platform="darwin", executable=python, environ=env)
    message = str(error.value)
    assert "\n" not in message and "run: mjpython -m mjteleop lift --device xbox --out 'my demos.hdf5' " in message
    assert "--render offscreen --video OUT.mp4, or --render none" in message

    on_path = stub_mjpython(elsewhere)
    assert mjpython_command(args, platform="darwin", executable=python, environ=env) == [
        str(on_path), "-m", "mjteleop", *args]
    not_executable = tmp_path / "venv" / "bin" / "mjpython"
    not_executable.parent.mkdir(parents=True)
    not_executable.write_text("")
    assert mjpython_command(args, platform="darwin", executable=python, environ=env)[0] == str(on_path)
    beside = stub_mjpython(not_executable.parent)  # the same environment's comes first
    assert mjpython_command(args, platform="darwin", executable=python, environ=env)[0] == str(beside)

    with pytest.raises(MjpythonError, match="still is not under mjpython"):  # never re-run twice
        mjpython_command(args, platform="darwin", executable=python, environ={**env, RELAUNCHED: "1"})

    import mujoco.viewer

    monkeypatch.setattr(mujoco.viewer, "_MJPYTHON", object(), raising=False)  # what mjpython's launcher sets
    assert mjpython_command(args, platform="darwin", executable=python, environ=env) is None


@pytest.mark.parametrize(("argv", "mode"), [
    (["lift"], "native"),
    (["stack", "--device", "xbox", "--out", "d.hdf5"], "native"),
    (["lift", "--video", "x.mp4"], "offscreen"),
    (["lift", "--render", "none"], "none"),
    (["replay", "d.hdf5"], "native"),
    (["replay", "d.hdf5", "--video", "x.mp4"], "offscreen"),
    (["info", "d.hdf5"], None),
    (["devices"], None),
])
def test_only_the_native_viewer_asks_for_mjpython(argv, mode):
    assert _render_mode(build_parser().parse_args(argv)) == mode


DARWIN_DRIVER = textwrap.dedent("""
    import functools, sys
    import mjteleop.display.mjpython as mjpython

    # injected: macOS and where the Python executable is; the rest is the real entry point
    mjpython.relaunch_under_mjpython = functools.partial(mjpython.relaunch_under_mjpython, platform="darwin",
                                                         executable={executable!r})
    sys.argv = ["mjteleop", *{args!r}]
    from mjteleop.cli import main
    raise SystemExit(main())
""")


def run_as_darwin(executable: Path, args: list[str], record: Path, path: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "MJPYTHON_RECORD": str(record), "PATH": path}
    env.pop(RELAUNCHED, None)
    script = DARWIN_DRIVER.format(executable=str(executable), args=args)
    return subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True,
                          timeout=120, cwd=record.parent)


def test_real_reexec_under_a_stub_mjpython_keeps_arguments_and_exit_code(tmp_path):
    stub = stub_mjpython(tmp_path / "venv" / "bin")
    record = tmp_path / "argv.txt"
    args = ["lift", "--device", "xbox", "--out", "my demos.hdf5"]
    proc = run_as_darwin(stub.parent / "python", args, record, os.environ["PATH"])
    assert proc.returncode == 7, proc.stderr  # the exit code is mjpython's own
    assert proc.stdout == "" and proc.stderr == ""  # transparent
    assert record.read_text().splitlines() == [str(stub), "-m", "mjteleop", *args, "marker=1"]

    record.unlink()  # headless: no re-run, the session itself runs
    proc = run_as_darwin(stub.parent / "python", ["lift", "--device", "scripted", "--render", "none",
                                                  "--episodes", "1", "--max-fr", "0"], record, os.environ["PATH"])
    assert proc.returncode == 0, proc.stderr
    assert "1 episodes, success rate 100%" in proc.stdout and not record.exists()


def test_no_mjpython_on_darwin_is_one_line_and_exit_2(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    proc = run_as_darwin(tmp_path / "venv" / "bin" / "python", ["stack", "--device", "keyboard"],
                         tmp_path / "argv.txt", str(empty))
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.startswith("mjteleop: error: on macOS the MuJoCo viewer runs only under mjpython")
    assert "run: mjpython -m mjteleop stack --device keyboard " in proc.stderr


# -- Wayland and a keyboard whose releases cannot be observed ---------------------------------


@pytest.mark.parametrize(("environ", "system"), [
    ({"DISPLAY": ":0"}, "x11"),
    ({"WAYLAND_DISPLAY": "wayland-0", "DISPLAY": ":0", "XDG_SESSION_TYPE": "wayland"}, "x11"),  # XWayland
    ({"WAYLAND_DISPLAY": "wayland-0", "XDG_SESSION_TYPE": "wayland"}, "wayland"),
    ({"WAYLAND_DISPLAY": "wayland-0", "DISPLAY": ":0", "PYGLFW_LIBRARY_VARIANT": "wayland"}, "wayland"),
    ({}, "x11"),
])
def test_viewer_window_system(environ, system):
    assert viewer_window_system(environ, "linux") == system
    assert viewer_window_system(environ, "darwin") == "cocoa"
    assert viewer_window_system(environ, "win32") == "win32"


NO_DISPLAY_KEYBOARD = textwrap.dedent("""
    import json, warnings
    from mjteleop.command import Event
    from mjteleop.devices import make_device
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        keyboard = make_device("keyboard", viewer="wayland")
    keyboard.reset()
    for key in ["up", "up", "shift", "end", "delete", "page_up", "enter", "9"]:
        keyboard.key_pressed(key)
    first = keyboard.read({})
    report = {"presses_only": keyboard.presses_only, "warnings": [str(w.message) for w in caught],
              "categories": [w.category.__name__ for w in caught], "status": keyboard.status,
              "twist": first.twist.tolist(),
              "gripper": first.gripper, "reset": bool(first.events & Event.RESET),
              "next": keyboard.read({}).twist.tolist()}
    keyboard.reset()
    keyboard.key_pressed("shift")
    keyboard.reset()  # a pending Shift does not outlive the episode
    keyboard.key_pressed("up")
    report["after_reset"] = keyboard.read({}).twist.tolist()
    print(json.dumps(report))
""")


def test_wayland_without_xwayland_chooses_press_to_nudge_with_one_note():
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env["WAYLAND_DISPLAY"] = "wayland-mjteleop-test"
    proc = subprocess.run([sys.executable, "-c", NO_DISPLAY_KEYBOARD], env=env, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["presses_only"] and report["categories"] == ["KeyboardFallbackWarning"]
    assert report["status"] == "keyboard: press-to-nudge"
    note = report["warnings"][0]
    assert "\n" not in note and note.startswith("keyboard input unavailable (pynput: ")  # pynput's real failure
    assert "press-to-nudge instead of hold-to-move" in note and "2 cm or 0.2 rad" in note
    # two Up presses, Shift then End (yaw -), Delete (+y); Page Up is the viewer's, not ours
    assert report["twist"] == pytest.approx([0.8, 0.4, 0.0, 0.0, 0.0, -0.4])
    assert report["gripper"] == 1.0 and report["reset"]
    assert report["next"] == [0.0] * 6  # a nudge is one step, not a held key
    assert report["after_reset"] == pytest.approx([0.4, 0, 0, 0, 0, 0])


def test_the_cli_says_so_in_one_line_and_still_fails_cleanly_without_a_compositor(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "PYGLFW_LIBRARY_VARIANT")}
    env.update(WAYLAND_DISPLAY="wayland-mjteleop-test", XDG_RUNTIME_DIR=str(tmp_path))
    proc = subprocess.run([sys.executable, "-m", "mjteleop", "lift", "--device", "keyboard"], env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    note, error = proc.stderr.splitlines()
    assert note.startswith("mjteleop: warning: keyboard input unavailable (pynput: ") and "press-to-nudge" in note
    socket = tmp_path / "wayland-mjteleop-test"
    assert error == (f"mjteleop: error: no display for the viewer window (Wayland: no compositor socket at {socket}); "
                     "use --render offscreen --video OUT.mp4, or --render none")

    proc = subprocess.run([sys.executable, "-m", "mjteleop", "lift", "--device", "keyboard", "--render", "none"],
                          env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr  # no viewer: nothing to fall back to
    assert proc.stderr.startswith("mjteleop: error: keyboard input unavailable (pynput: ")


# A Wayland session with XWayland, as a desktop has it; no compositor here, so only XWayland's
# X server (Xvfb) can show the window: the viewer appears only if it is made an X11 window.
XWAYLAND_SESSION = {"WAYLAND_DISPLAY": "wayland-mjteleop-test", "XDG_SESSION_TYPE": "wayland"}


def keyboard_session(screen, env: dict[str, str], out: Path, press) -> tuple[str, dict]:
    """``mjteleop lift --device keyboard`` in a real viewer window; ``press(run)`` sends the keys, F12 ends it.

    Returns stderr and the recorded episode's actions, TCP positions and quaternions."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "mjteleop", "lift", "--device", "keyboard", "--out", str(out), "--keep-failed",
         "--episodes", "1", "--camera", "frontview"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    with reaped(proc):
        wid = screen.wait_for_window(proc)[0]
        time.sleep(1.0)
        screen.run("xdotool", "windowfocus", "--sync", str(wid))
        press(lambda *args: screen.run("xdotool", *args))
        time.sleep(1.5)  # the arm settles on its target
        screen.run("xdotool", "key", "F12")
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0 and "Traceback" not in err, err
    with h5py.File(out) as f:
        demo = f["data/demo_1"]
        assert demo.attrs["ended_by"] == "quit"
        episode = {k: demo[k][:] for k in ("actions", "obs/robot0_eef_pos", "obs/robot0_eef_quat")}
    return err, episode


def test_press_to_nudge_in_a_real_viewer_window(screen, tmp_path):
    """XWayland is there, but pynput has no working backend (it has none for Wayland)."""
    def press(xdotool):
        # Presses of one key are spread out: on a busy machine a few presses may share a control step, and three
        # Up nudges of 0.4 in one step would be clipped to the unit action.
        for key in ["Up", "Home", "Up", "shift+End", "Home", "Up", "Return"]:
            xdotool("key", key)
            time.sleep(0.3)  # a few control steps apart: one nudge per step
        xdotool("keydown", "Delete")
        time.sleep(1.2)  # held past X's auto-repeat delay: still one nudge
        xdotool("keyup", "Delete")

    env = {**screen.env, **XWAYLAND_SESSION, "PYNPUT_BACKEND": "wayland"}
    err, episode = keyboard_session(screen, env, tmp_path / "demos.hdf5", press)
    notes = [line for line in err.splitlines() if "press-to-nudge" in line]
    assert len(notes) == 1 and notes[0].startswith("mjteleop: warning: keyboard input unavailable (pynput: ")
    actions, eef, quat = episode["actions"], episode["obs/robot0_eef_pos"], episode["obs/robot0_eef_quat"]
    moving = actions[np.abs(actions[:, :6]).sum(axis=1) > 0, :6]
    moved = (eef[-1] - eef[0]) * 1e3
    turned = np.degrees(2 * np.arccos(min(1.0, abs(float(quat[0] @ quat[-1])))))
    print(f"\npress-to-nudge: {len(moving)} nudged steps of {len(actions)}; TCP moved {np.round(moved, 1)} mm, "
          f"turned {turned:.1f} deg")
    # each press one nudge of 0.4 (two presses may share a step on a busy machine); holding Delete: one
    assert np.allclose(actions[:, :6].sum(axis=0), [3 * 0.4, 0.4, 2 * 0.4, 0, 0, -0.4]), moving
    assert np.allclose(moving / 0.4, np.round(moving / 0.4)) and len(moving) >= 5, moving
    assert actions[-1, 6] == 1.0  # Return closed the gripper
    nudge_mm = 0.4 * MAX_STEP_TRANSLATION * 1e3
    assert np.allclose(moved, [3 * nudge_mm, nudge_mm, 2 * nudge_mm], atol=3.0), moved
    assert abs(turned - np.degrees(0.4 * MAX_STEP_ROTATION)) < 2.0, turned  # Shift + End turned the hand once


def test_xwayland_viewer_keeps_hold_to_move(screen, tmp_path):
    """pynput works: the viewer is made an XWayland window, so its hook hears the viewer's keys."""
    def press(xdotool):
        xdotool("keydown", "Home")
        time.sleep(1.0)
        xdotool("keyup", "Home")

    err, episode = keyboard_session(screen, {**screen.env, **XWAYLAND_SESSION}, tmp_path / "demos.hdf5", press)
    assert "press-to-nudge" not in err and "warning" not in err, err
    up = episode["actions"][:, 2]
    moved = (episode["obs/robot0_eef_pos"][-1] - episode["obs/robot0_eef_pos"][0]) * 1e3
    held = int((up == 1.0).sum())
    print(f"\nXWayland hold-to-move: Home held 1 s -> {held} steps at +z, TCP rose {moved[2]:.0f} mm")
    assert 10 <= held <= 30 and set(np.unique(up)) <= {0.0, 1.0}  # about 20 steps of 50 ms, full speed
    assert np.ptp(np.flatnonzero(up)) == held - 1  # one run of steps: held, then released
    assert moved[2] > 100 and abs(moved[0]) < 10 and abs(moved[1]) < 10, moved


def test_a_working_pynput_cannot_hear_a_native_wayland_viewer(xserver):
    """pynput's X11 hook runs (a real X display), but the viewer would be a native Wayland window."""
    env = {**xserver, "WAYLAND_DISPLAY": "wayland-mjteleop-test", "PYGLFW_LIBRARY_VARIANT": "wayland"}
    script = textwrap.dedent("""
        import json, os, warnings
        from mjteleop.devices import make_device
        from mjteleop.display import viewer_window_system
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            keyboard = make_device("keyboard", viewer=viewer_window_system())
        print(json.dumps({"presses_only": keyboard.presses_only, "warnings": [str(w.message) for w in caught]}))
        os._exit(0)  # pynput's stopped X11 listener leaves only at the next key event
    """)
    proc = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["presses_only"] and len(report["warnings"]) == 1
    assert report["warnings"][0].startswith(
        "keyboard input unavailable: pynput cannot hear the viewer, a native Wayland window; ")
