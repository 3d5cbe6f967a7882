"""Keyboard device in a real X window under Xvfb, keys driven with xdotool key down / key up."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
import time

import pytest

from mjteleop.command import Event
from mjteleop.devices.device import DeviceError
from mjteleop.devices.gamepad_mapping import MappingError
from mjteleop.devices.keyboard import DEFAULT_BINDINGS, load_bindings

CONTROL_DT = 0.05  # one control step at the default 20 Hz
X, Y, Z, ROLL, PITCH, YAW = range(6)


def viewer_keys() -> set[str]:
    """Keys the MuJoCo viewer (simulate) acts on, as binding names.

    Render/visualisation flag shortcuts come from mujoco's own tables; the rest are simulate's
    key handler and UI shortcuts (mujoco simulate/simulate.cc): Space run/pause, Backspace
    reset (#259), Tab/Shift-Tab UI panels (#258), Esc free camera, Left/Right step, Page Up
    select parent, F1-F7 panels/frames/labels (#290-296), [ ] cameras, - = speed, 0-5 geom
    groups and Shift+0-5 site groups. Ctrl/Alt+letter shortcuts are covered by the letters.
    """
    mujoco = pytest.importorskip("mujoco")
    keys = {entry[2].lower() for entry in (*mujoco.mjVISSTRING, *mujoco.mjRNDSTRING) if entry[2]}
    keys |= {"space", "backspace", "tab", "esc", "left", "right", "page_up", "[", "]", "-", "="}
    keys |= {f"f{i}" for i in range(1, 8)} | {str(i) for i in range(6)}
    return keys | {f"shift+{k}" for k in ("tab", *map(str, range(6)))}


def test_default_bindings_avoid_every_viewer_key():
    taken = viewer_keys()
    assert set("abcdefghijklmnopqrstuvwxyz") <= taken  # the viewer really uses every letter
    used = {b.source for b in DEFAULT_BINDINGS.axes.values()}
    used |= {b.negative for b in DEFAULT_BINDINGS.axes.values()}
    used |= set(DEFAULT_BINDINGS.buttons.values()) - {""}
    assert len(used) == 18  # 12 motion keys (6 + shift), gripper, reset, pause, switch arm, quit, rewind
    assert used.isdisjoint(taken)
    assert {k.removeprefix("shift+") for k in used}.isdisjoint(taken)


def test_keyboard_mapping_file_errors_name_the_key(tmp_path):
    path = tmp_path / "keys.toml"
    path.write_text("[axes.x]\nsource = 'pageup'\n")
    with pytest.raises(MappingError, match=r"^keys\.toml: axes\.x\.source: unknown input 'pageup'$"):
        load_bindings(path)
    path.write_text("expo = 0.3\n")
    with pytest.raises(MappingError, match=r"^keys\.toml: unknown key expo \(expected one of axes, buttons\)$"):
        load_bindings(path)
    path.write_text("[buttons]\ngripper = 'shift+Q'\n")
    with pytest.raises(MappingError, match=r"^keys\.toml: buttons\.gripper: unknown button 'shift\+Q'$"):
        load_bindings(path)
    path.write_text("[axes.z]\nsource = 'shift+f9'\nnegative = 'f10'\n[buttons]\nreset = 'insert'\n")
    bindings = load_bindings(path)
    assert (bindings.axes["z"].source, bindings.axes["z"].negative) == ("shift+f9", "f10")
    assert bindings.buttons["reset"] == "insert" and bindings.buttons["gripper"] == "enter"


def test_missing_pynput_is_a_one_line_device_error(monkeypatch):
    from mjteleop.devices.keyboard import Keyboard

    monkeypatch.setitem(sys.modules, "pynput", None)
    with pytest.raises(DeviceError, match=r"^the keyboard needs pynput: pip install pynput$"):
        Keyboard()


def test_no_display_is_a_one_line_device_error():
    if sys.platform != "linux":
        pytest.skip("the X display requirement is Linux-only")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    script = textwrap.dedent("""
        from mjteleop.devices.device import DeviceError
        from mjteleop.devices.keyboard import Keyboard
        try:
            Keyboard()
        except DeviceError as error:
            print(error)
    """)
    result = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) == 1 and lines[0].startswith("keyboard input unavailable (pynput: ")


# -- real window under Xvfb --------------------------------------------------------------------


@pytest.fixture(scope="module")
def x_window():
    """An Xvfb server with one mapped, focused X window; yields the python-xlib display."""
    missing = [tool for tool in ("Xvfb", "xdotool") if shutil.which(tool) is None]
    if missing:
        pytest.skip(f"needs {' and '.join(missing)} (apt packages xvfb, xdotool) for a real X window")
    read_fd, write_fd = os.pipe()
    server = subprocess.Popen(["Xvfb", "-displayfd", str(write_fd), "-screen", "0", "320x240x24", "-nolisten", "tcp"],
                              pass_fds=(write_fd,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write_fd)
    with os.fdopen(read_fd) as pipe:
        number = pipe.readline().strip()
    old_display = os.environ.get("DISPLAY")
    os.environ["DISPLAY"] = f":{number}"
    from Xlib import X, display

    conn = display.Display(os.environ["DISPLAY"])
    screen = conn.screen()
    window = screen.root.create_window(0, 0, 200, 100, 0, screen.root_depth,
                                       event_mask=X.KeyPressMask | X.KeyReleaseMask)
    window.set_wm_name("mjteleop keyboard test")
    window.map()
    conn.sync()
    window.set_input_focus(X.RevertToParent, X.CurrentTime)
    conn.sync()
    yield conn, window
    # pynput's X11 listener leaves its RECORD wait only on the next key event: send one so the
    # stopped listeners end before the server goes away.
    subprocess.run(["xdotool", "key", "shift"], check=True, timeout=10)
    time.sleep(0.2)
    conn.close()
    server.terminate()
    server.wait(timeout=10)
    if old_display is None:
        os.environ.pop("DISPLAY", None)
    else:
        os.environ["DISPLAY"] = old_display


def xdotool(*args: str) -> None:
    subprocess.run(["xdotool", *args], check=True, timeout=10)


def window_key_events(conn) -> list[str]:
    """Key events the focused window itself received since the last call."""
    from Xlib import X

    conn.sync()
    kinds = []
    while conn.pending_events():
        event = conn.next_event()
        if event.type in (X.KeyPress, X.KeyRelease):
            kinds.append("press" if event.type == X.KeyPress else "release")
    return kinds


def read_until(device, predicate, timeout: float = 60.0) -> float:
    """Read every millisecond until ``predicate(command)``; returns the seconds it took (the timeout only bounds a
    failure: a loaded machine may deliver key events late, and latency is measured in benchmarks, not asserted here)."""
    start = time.perf_counter()
    while not predicate(device.read({})):
        if time.perf_counter() - start > timeout:
            raise AssertionError("condition not reached")
        time.sleep(0.001)
    return time.perf_counter() - start


@pytest.fixture
def keyboard(x_window):
    from mjteleop.devices.keyboard import Keyboard

    device = Keyboard()
    window_key_events(x_window[0])
    yield device
    device.close()


def test_held_key_moves_until_released(x_window, keyboard):
    conn, _ = x_window
    assert not keyboard.read({}).twist.any()

    xdotool("keydown", "Up")
    press_latency = read_until(keyboard, lambda c: c.twist[X] == 1.0)
    samples = []
    end = time.perf_counter() + 1.2  # past X's auto-repeat delay: repeats must not matter
    while time.perf_counter() < end:
        samples.append(keyboard.read({}).twist.copy())
        time.sleep(CONTROL_DT)
    xdotool("keyup", "Up")
    release_latency = read_until(keyboard, lambda c: not c.twist.any())  # the release stops the motion

    assert all(s[X] == 1.0 and not s[1:].any() for s in samples), samples
    print(f"keyboard latency: press {press_latency * 1e3:.1f} ms, release {release_latency * 1e3:.1f} ms")

    events = window_key_events(conn)  # the keys went to the focused window as well
    assert events[0] == "press" and events[-1] == "release"


def test_key_changes_are_stamped_when_the_listener_hears_them(x_window, keyboard):
    """Command.stamp: the arrival of the oldest key change not yet read, once (the latency's start)."""
    keyboard.read({})
    assert keyboard.read({}).stamp == 0.0
    before = time.perf_counter()
    xdotool("keydown", "Up")
    stamps: list[float] = []
    read_until(keyboard, lambda c: c.twist[X] == 1.0 and not stamps.append(c.stamp))
    stamp = next(s for s in stamps if s)
    print(f"key press stamped {1e3 * (stamp - before):.1f} ms after xdotool started")
    assert before < stamp <= time.perf_counter() and stamps[-1] == stamp  # the read that shows it carries it
    assert keyboard.read({}).stamp == 0.0  # held: nothing new
    before = time.perf_counter()
    xdotool("keyup", "Up")
    read_until(keyboard, lambda c: not c.twist.any() and not stamps.append(c.stamp))
    assert before < stamps[-1] <= time.perf_counter()


def test_each_default_motion_key(x_window, keyboard):
    expected = {
        "Down": (X, -1.0), "Delete": (Y, 1.0), "Next": (Y, -1.0), "Home": (Z, 1.0), "End": (Z, -1.0),
        "shift+Up": (ROLL, 1.0), "shift+Down": (ROLL, -1.0), "shift+Delete": (PITCH, 1.0),
        "shift+Next": (PITCH, -1.0), "shift+Home": (YAW, 1.0), "shift+End": (YAW, -1.0),
    }
    for key, (axis, value) in expected.items():
        xdotool("keydown", key)
        read_until(keyboard, lambda c: c.twist[axis] == value)
        twist = keyboard.read({}).twist.copy()
        xdotool("keyup", key)
        read_until(keyboard, lambda c: not c.twist.any())
        others = [i for i in range(6) if i != axis]
        assert not twist[others].any(), (key, twist)


def test_action_keys_fire_once_per_press_despite_auto_repeat(x_window, keyboard):
    xdotool("keydown", "Return")
    read_until(keyboard, lambda c: c.gripper == 1.0)
    time.sleep(0.8)  # held past X's auto-repeat delay (660 ms)
    assert keyboard.read({}).gripper == 1.0
    xdotool("keyup", "Return")
    time.sleep(CONTROL_DT)
    assert keyboard.read({}).gripper == 1.0
    xdotool("key", "Return")
    read_until(keyboard, lambda c: c.gripper == -1.0)

    for key, event in (("9", Event.RESET), ("8", Event.PAUSE), ("7", Event.SWITCH_ARM), ("F12", Event.QUIT)):
        xdotool("keydown", key)
        first: list[Event] = []
        read_until(keyboard, lambda c: c.events != Event.NONE and not first.append(c.events))  # the press arrived
        seen, fired = first[0], 1
        deadline = time.perf_counter() + 0.8
        while time.perf_counter() < deadline:  # held past the auto-repeat delay: still one event
            events = keyboard.read({}).events
            fired += events != Event.NONE
            seen |= events
            time.sleep(CONTROL_DT)
        xdotool("keyup", key)
        assert (seen, fired) == (event, 1), key


def test_mapping_file_rebinds_keys(x_window, tmp_path):
    from mjteleop.devices.keyboard import Keyboard

    path = tmp_path / "keys.json"
    path.write_text('{"axes": {"x": {"source": "i", "negative": "k", "gain": 0.5}}, "buttons": {"gripper": "g"}}')
    device = Keyboard(mapping_file=path)
    try:
        xdotool("keydown", "i")
        read_until(device, lambda c: c.twist[X] == 0.5)
        xdotool("keyup", "i")
        read_until(device, lambda c: not c.twist.any())
        xdotool("key", "g")
        read_until(device, lambda c: c.gripper == 1.0)
        xdotool("key", "Return")  # no longer the gripper key
        time.sleep(2 * CONTROL_DT)
        assert device.read({}).gripper == 1.0
    finally:
        device.close()


_VIEWER_SCRIPT = """
import json, os, subprocess, time
import mujoco, mujoco.viewer
from mjteleop.devices.keyboard import Keyboard

model = mujoco.MjModel.from_xml_string(
    "<mujoco><worldbody><light pos='0 0 2'/><geom size='.1'/><site size='.05'/></worldbody></mujoco>")
data = mujoco.MjData(model)
callbacks = []
viewer = mujoco.viewer.launch_passive(model, data, key_callback=callbacks.append)
time.sleep(1.0)
viewer.sync()
window = subprocess.run(["xdotool", "search", "--name", "MuJoCo"], capture_output=True, text=True).stdout.split()[-1]
subprocess.run(["xdotool", "windowfocus", "--sync", window], check=True)

def viewer_state():
    with viewer.lock():
        opt = viewer.opt
        return [opt.flags.tolist(), opt.geomgroup.tolist(), opt.sitegroup.tolist(), int(opt.frame),
                int(opt.label), int(viewer.cam.type)]

before = viewer_state()
device = Keyboard()
seen = {}
for key in ["Up", "Down", "Delete", "Next", "Home", "End", "shift+Up", "shift+Down", "shift+Delete",
            "shift+Next", "shift+Home", "shift+End", "Return", "9", "8", "7", "F12"]:
    subprocess.run(["xdotool", "keydown", key], check=True)
    time.sleep(0.1)
    viewer.sync()
    command = device.read({})
    seen[key] = [command.twist.tolist(), command.gripper, command.events.value]
    subprocess.run(["xdotool", "keyup", key], check=True)
    time.sleep(0.05)
    viewer.sync()
    seen[key].append(device.read({}).twist.tolist())
unchanged = viewer_state() == before
subprocess.run(["xdotool", "key", "j"], check=True)  # control: a viewer key (joint display) acts
time.sleep(0.2)
viewer.sync()
print(json.dumps({"unchanged": unchanged, "control_changed": viewer_state() != before,
                  "callbacks": len(callbacks), "seen": seen}))
os._exit(0)  # the passive viewer may keep the process alive after close (facts section 6)
"""


def test_works_in_the_focused_mujoco_viewer_without_touching_it(x_window):
    import json

    env = {**os.environ, "MUJOCO_GL": "glfw"}
    result = subprocess.run([sys.executable, "-c", _VIEWER_SCRIPT], env=env, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    report = json.loads(result.stdout.splitlines()[-1])
    assert report["callbacks"] >= 17  # the viewer window had focus and got every key
    assert report["unchanged"] and report["control_changed"]
    expected_axis = {"Up": (X, 1), "Down": (X, -1), "Delete": (Y, 1), "Next": (Y, -1), "Home": (Z, 1),
                     "End": (Z, -1), "shift+Up": (ROLL, 1), "shift+Down": (ROLL, -1),
                     "shift+Delete": (PITCH, 1), "shift+Next": (PITCH, -1), "shift+Home": (YAW, 1),
                     "shift+End": (YAW, -1)}
    for key, (axis, sign) in expected_axis.items():
        twist, _, _, released = report["seen"][key]
        assert twist == [float(sign) if i == axis else 0.0 for i in range(6)], key
        assert not any(released), key
    assert report["seen"]["Return"][1] == 1.0
    events = [report["seen"][k][2] for k in ("9", "8", "7", "F12")]
    assert events == [Event.RESET.value, Event.PAUSE.value, Event.SWITCH_ARM.value, Event.QUIT.value]


def test_rewind_key_fires_on_press_and_repeats_while_held(x_window, keyboard):
    from mjteleop.devices.device import REPEAT_DELAY, REPEAT_PERIOD

    xdotool("keydown", "6")
    start = time.perf_counter()
    fired = []
    while time.perf_counter() - start < REPEAT_DELAY + 2.5 * REPEAT_PERIOD:
        if keyboard.read({}).events & Event.REWIND:
            fired.append(time.perf_counter() - start)
        time.sleep(0.005)
    xdotool("keyup", "6")
    time.sleep(CONTROL_DT)
    keyboard.read({})
    time.sleep(REPEAT_DELAY)
    assert keyboard.read({}).events == Event.NONE  # released: it stops
    # the press, then X's own auto-repeat ignored and ours once per period after the delay (a
    # loaded machine may read late, never early)
    assert len(fired) in (3, 4) and fired[0] < 2 * CONTROL_DT, fired
    assert REPEAT_DELAY - 0.03 <= fired[1] < REPEAT_DELAY + 0.15, fired  # the press may land just before start
    assert all(b - a >= REPEAT_PERIOD - 0.01 for a, b in zip(fired[1:], fired[2:])), fired
