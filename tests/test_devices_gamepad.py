"""Gamepad device through the real SDL stack, driven by virtual controllers (facts section 5)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import numpy as np
import pytest
from virtual_gamepad import VirtualGamepad

from mjteleop.command import Event
from mjteleop.devices.device import DeviceError
from mjteleop.devices.gamepad import Gamepad, list_controllers, radial_gain

TESTS = Path(__file__).parent
ROOT = TESTS.parent
X, Y, Z, ROLL, PITCH, YAW = range(6)


def stick(fraction: float) -> int:
    """Raw SDL stick value for a deflection fraction in [-1, 1]."""
    return round(fraction * 32767)


@pytest.fixture
def pads():
    """Factory for attached virtual pads; all are unplugged after the test."""
    made: list[VirtualGamepad] = []

    def make(**kwargs) -> VirtualGamepad:
        pad = VirtualGamepad(**kwargs).attach()
        made.append(pad)
        return pad

    yield make
    for pad in made:
        pad.detach()


@pytest.fixture
def devices():
    """Factory for Gamepad devices, closed after the test."""
    made: list[Gamepad] = []

    def make(**kwargs) -> Gamepad:
        device = Gamepad(**kwargs)
        made.append(device)
        return device

    yield make
    for device in made:
        device.close()


def test_no_controller_is_one_line_error_listing_what_sdl_sees(pads):
    with pytest.raises(DeviceError) as empty:
        Gamepad()
    assert str(empty.value) == "no game controller found; SDL sees no joysticks"
    pads(name="Acme flight stick", vendor_id=0x1234, product_id=0x5678, joystick_type=4)
    with pytest.raises(DeviceError) as unmapped:
        Gamepad()
    message = str(unmapped.value)
    assert "\n" not in message
    assert message.startswith("no game controller found; SDL sees 0: Acme flight stick (type virtual")
    assert message.endswith("no SDL mapping)")


def test_list_controllers_reports_index_name_type_guid_mapping(pads):
    pads(name="pad one")
    pads(name="pad two", vendor_id=0x054C, product_id=0x0CE6)
    pads(name="stick", vendor_id=0x1234, product_id=0x5678, joystick_type=4)
    infos = list_controllers()
    assert [(i.index, i.name, i.controller_type, i.has_mapping) for i in infos] == [
        (0, "pad one", "xbox360", True),
        (1, "pad two", "ps5", True),
        (2, "stick", "virtual", False),
    ]
    # SDL 2 GUID: 16 bytes hex; bytes 4-5 vendor and 8-9 product, little endian.
    assert [i.guid[8:12] + i.guid[16:20] for i in infos] == ["5e048e02", "4c05e60c", "34127856"]


def test_left_stick_is_xy_with_radial_deadzone_and_expo(pads, devices):
    pad = pads()
    device = devices()
    twist = device.command.twist

    pad.set_axis("lefty", stick(-1.0))
    device.read({})
    assert twist[X] == pytest.approx(1.0)  # full forward = +1 on x, nothing else
    assert np.abs(twist[1:]).max() == 0.0

    # 0.55 deflection: r = (0.55 - 0.1) / 0.9 = 0.5, expo 0.3: 0.7 * 0.5 + 0.3 * 0.125 = 0.3875
    pad.set_axis("lefty", stick(-0.55))
    device.read({})
    assert twist[X] == pytest.approx(0.3875, abs=1e-4)

    pad.set_axis("lefty", 0)
    pad.set_axis("leftx", stick(-0.55))  # stick left = +y (left)
    device.read({})
    assert twist[Y] == pytest.approx(0.3875, abs=1e-4)
    assert twist[X] == 0.0

    # Inside the circle (|v| = 0.099): nothing, although each axis alone is 0.07.
    pad.set_axis("leftx", stick(-0.07))
    pad.set_axis("lefty", stick(-0.07))
    device.read({})
    assert np.abs(twist).max() == 0.0

    # Diagonal 0.08/0.08 (|v| = 0.1131) passes a radial deadzone although each axis is below 0.1
    # (no square artefact), direction kept: each = 0.7 * 0.01460 * 0.7071 = 0.00723.
    pad.set_axis("leftx", stick(-0.08))
    pad.set_axis("lefty", stick(-0.08))
    device.read({})
    assert twist[X] == pytest.approx(0.00723, abs=5e-5)
    assert twist[Y] == pytest.approx(twist[X], abs=1e-9)

    # Continuous at the edge: just outside the deadzone the output is just above zero.
    pad.set_axis("leftx", 0)
    pad.set_axis("lefty", stick(-0.102))
    device.read({})
    assert 0.0 < twist[X] < 0.002

    # A full diagonal is clamped to the unit circle, not (1, 1).
    pad.set_axis("leftx", stick(-1.0))
    pad.set_axis("lefty", stick(-1.0))
    device.read({})
    assert np.hypot(twist[X], twist[Y]) == pytest.approx(1.0, abs=1e-4)
    assert twist[X] == pytest.approx(np.sqrt(0.5), abs=1e-4)


def test_radial_gain_curve_is_continuous_and_monotonic():
    magnitudes = np.linspace(0.0, 1.0, 2001)
    shaped = np.array([m * radial_gain(m, 0.1, 0.3) for m in magnitudes])
    assert shaped[magnitudes <= 0.1].max() == 0.0
    assert shaped[-1] == pytest.approx(1.0)
    steps = np.diff(shaped)
    assert steps.min() >= 0.0
    assert steps.max() < 0.002  # no jump anywhere, in particular not at the deadzone edge


def test_triggers_are_z_with_deadzone_curve_and_rest_handling(pads, devices):
    pad = pads()
    # A driver that reports the raw trigger axis as 0 until first touched: SDL maps that to
    # half travel. The device must treat it as released until the trigger moves.
    pad.set_axis("lefttrigger", 0)
    device = devices()
    twist = device.command.twist
    device.read({})
    assert twist[Z] == 0.0

    pad.set_trigger("righttrigger", 1.0)
    device.read({})
    assert twist[Z] == pytest.approx(1.0)  # RT = up

    # RT at 0.55 of travel (SDL value 18022 / 32767 = 0.55): r = (0.55 - 0.05) / 0.95 = 0.52632,
    # 0.7 r + 0.3 r^3 = 0.41216.
    pad.set_trigger("righttrigger", 0.55)
    device.read({})
    assert twist[Z] == pytest.approx(0.41216, abs=2e-4)

    pad.set_trigger("righttrigger", 0.0)
    pad.set_trigger("lefttrigger", 0.0)  # first touch of LT: now it is live
    device.read({})
    assert twist[Z] == 0.0
    pad.set_trigger("lefttrigger", 1.0)
    device.read({})
    assert twist[Z] == pytest.approx(-1.0)  # LT = down
    pad.set_trigger("righttrigger", 1.0)
    device.read({})
    assert twist[Z] == pytest.approx(0.0)  # both pulled cancel
    pad.set_trigger("lefttrigger", 0.03)  # inside the trigger deadzone (0.05)
    device.read({})
    assert twist[Z] == pytest.approx(1.0)


def test_right_stick_is_pitch_yaw_and_shoulders_roll(pads, devices):
    pad = pads()
    device = devices()
    twist = device.command.twist
    pad.set_axis("righty", stick(-1.0))  # forward tips the tool forward: +pitch
    device.read({})
    assert twist[PITCH] == pytest.approx(1.0)
    pad.set_axis("righty", 0)
    pad.set_axis("rightx", stick(1.0))  # right = clockwise from above: -yaw
    device.read({})
    assert twist[YAW] == pytest.approx(-1.0)
    assert twist[PITCH] == 0.0
    pad.set_axis("rightx", 0)
    pad.press("rightshoulder")
    device.read({})
    assert twist[ROLL] == 1.0
    pad.release("rightshoulder")
    pad.press("leftshoulder")
    device.read({})
    assert twist[ROLL] == -1.0
    assert np.abs(twist[[X, Y, Z, PITCH, YAW]]).max() == 0.0


def test_sensitivities_scale_and_clip(pads, devices):
    pad = pads()
    device = devices(pos_sensitivity=0.5, rot_sensitivity=2.0)
    pad.set_axis("lefty", stick(-1.0))
    pad.set_axis("rightx", stick(-0.55))
    device.read({})
    assert device.command.twist[X] == pytest.approx(0.5)
    assert device.command.twist[YAW] == pytest.approx(0.775, abs=2e-4)
    pad.set_axis("rightx", stick(-1.0))
    device.read({})
    assert device.command.twist[YAW] == 1.0  # 2.0 clipped


def test_buttons_are_edges_that_fire_once_per_press(pads, devices):
    pad = pads()
    device = devices()
    command = device.command
    assert command.gripper == -1.0

    pad.press("x")
    grips = [device.read({}).gripper for _ in range(5)]  # held for five steps
    pad.release("x")
    grips += [device.read({}).gripper for _ in range(2)]
    assert grips == [1.0] * 7

    pad.tap("x")  # a tap shorter than a control step: press and release between two reads
    assert device.read({}).gripper == -1.0
    assert device.read({}).gripper == -1.0

    pad.press("y")
    events = [device.read({}).events for _ in range(4)]
    pad.release("y")
    assert events == [Event.RESET, Event.NONE, Event.NONE, Event.NONE]

    for button, event in (("start", Event.PAUSE), ("back", Event.QUIT)):
        pad.press(button)
        assert device.read({}).events == event
        pad.release(button)
        assert device.read({}).events == Event.NONE

    pad.press("a")  # unbound in the default layout
    assert device.read({}).events == Event.NONE
    assert command.gripper == -1.0


def test_axis_change_reaches_the_command_on_the_next_read(pads, devices):
    pad = pads()
    device = devices()
    device.read({})
    reads_needed = []
    for value in (-1.0, -0.3, 0.0, 0.8, -0.55, 0.0):
        before = device.command.twist[X]
        pad.set_axis("lefty", stick(value))
        reads = 0
        while True:
            reads += 1
            device.read({})
            if device.command.twist[X] != before or reads == 5:
                break
        reads_needed.append(reads)
    assert reads_needed == [1] * 6


def test_unplug_zeroes_twist_at_once_and_replug_resumes(pads, devices):
    pad = pads()
    device = devices()
    pad.set_axis("lefty", stick(-1.0))
    pad.press("x")
    device.read({})
    assert device.command.twist[X] == 1.0 and device.command.gripper == 1.0
    assert device.connected and device.status == "xbox: mjteleop virtual pad"

    pad.detach()
    command = device.read({})
    assert np.abs(command.twist).max() == 0.0
    assert not device.connected
    assert "waiting" in device.status
    assert command.gripper == 1.0  # the episode goes on: grip held
    for _ in range(3):
        assert np.abs(device.read({}).twist).max() == 0.0

    replug = pads(name="replugged pad")
    replug.set_axis("leftx", stick(1.0))
    command = device.read({})
    assert device.connected and device.status == "xbox: replugged pad"
    assert command.twist[Y] == pytest.approx(-1.0)
    replug.press("x")
    assert device.read({}).gripper == -1.0


def test_second_pad_does_not_take_over(pads, devices):
    first = pads(name="first")
    device = devices()
    second = pads(name="second")
    second.set_axis("lefty", stick(-1.0))
    second.press("y")
    command = device.read({})
    assert command.twist[X] == 0.0 and command.events == Event.NONE
    first.set_axis("lefty", stick(-1.0))
    assert device.read({}).twist[X] == 1.0


def test_layout_by_controller_type_keeps_button_positions(pads, devices, tmp_path):
    pad = pads(name="Switch Pro", vendor_id=0x057E, product_id=0x2009)
    # SDL names Nintendo face buttons by label: the left button (gripper by position) is "y".
    device = devices(by_type=True)
    pad.press("y")
    assert device.read({}).gripper == 1.0
    pad.release("y")
    pad.press("x")  # top button: reset
    assert device.read({}).events == Event.RESET
    pad.release("x")
    assert ("Y", "toggle gripper") in device.bindings()
    assert ("ZR / ZL", "move up (+z) / down") in device.bindings()
    device.close()

    xbox = devices()  # --device xbox keeps SDL's names: "x" is the gripper on any pad
    pad.press("x")
    assert xbox.read({}).gripper == 1.0


def test_playstation_pad_uses_same_positions_and_its_labels(pads, devices):
    pad = pads(name="DualSense", vendor_id=0x054C, product_id=0x0CE6)
    device = devices(by_type=True)
    pad.press("x")  # Square, the left face button
    assert device.read({}).gripper == 1.0
    rows = dict(device.bindings())
    assert rows["Square"] == "toggle gripper"
    assert rows["Triangle"] == "reset episode"
    assert rows["R2 / L2"] == "move up (+z) / down"


def test_mapping_file_rebinds_axes_and_buttons(pads, devices, tmp_path):
    path = tmp_path / "pad.toml"
    path.write_text(textwrap.dedent("""
        deadzone = 0.2
        expo = 0.0
        [axes.z]
        source = "dpup"
        negative = "dpdown"
        gain = 0.5
        [axes.x]
        invert = false
        [buttons]
        gripper = "a"
        switch_arm = "x"
    """))
    pad = pads()
    device = devices(mapping_file=path)
    twist = device.command.twist
    pad.press("dpup")
    pad.set_axis("lefty", stick(-0.6))  # not inverted now: forward = -x; linear after 0.2 deadzone
    device.read({})
    assert twist[Z] == pytest.approx(0.5)
    assert twist[X] == pytest.approx(-0.5, abs=1e-4)  # (0.6 - 0.2) / 0.8
    pad.press("a")
    pad.press("x")
    command = device.read({})
    assert command.gripper == 1.0
    assert command.events == Event.SWITCH_ARM


def _run(script: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(TESTS)]), "SDL_VIDEODRIVER": "dummy"}
    env.pop("SDL_JOYSTICK_ALLOW_BACKGROUND_EVENTS", None)
    return subprocess.run([sys.executable, "-c", textwrap.dedent(script)], env=env,
                          capture_output=True, text=True, timeout=60)


_WINDOW = """
    import pygame
    from virtual_gamepad import VirtualGamepad
    pad = VirtualGamepad().attach()
    {setup}
    pygame.display.init()
    window = pygame.display.set_mode((64, 48))  # a window of this process, without focus
    pygame.event.get()
    assert not pygame.key.get_focused()
    pad.set_axis("lefty", -32767)
    {read}
"""


def test_background_window_drops_input_without_the_hint():
    # Control experiment: plain pygame, no hint; SDL discards the axis change.
    result = _run(_WINDOW.format(
        setup="import pygame._sdl2.controller as c; pygame.joystick.init(); c.init(); pc = c.Controller(0)",
        read="c.update(); print(pc.get_axis(1))",
    ))
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["0"]


def test_input_arrives_while_another_window_has_focus():
    result = _run(_WINDOW.format(
        setup="from mjteleop.devices.gamepad import Gamepad; device = Gamepad()",
        read="print(device.read({}).twist[0])",
    ))
    assert result.returncode == 0, result.stderr
    assert float(result.stdout.split()[-1]) == pytest.approx(1.0)


def test_sdl_leaves_sigterm_to_python():
    result = _run("""
        import os, signal, time
        from virtual_gamepad import VirtualGamepad
        from mjteleop.devices.gamepad import Gamepad
        pad = VirtualGamepad().attach()
        device = Gamepad()
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(2)
        print("SDL swallowed SIGTERM")
    """)
    assert result.returncode == -signal.SIGTERM, result.stdout + result.stderr


def test_cli_devices_lists_connected_controllers(pads, capsys):
    from mjteleop.cli import main

    assert main(["devices"]) == 0
    assert capsys.readouterr().out == "no game controllers or joysticks found\n"
    pads(name="Xbox pad")
    pads(name="Acme stick", vendor_id=0x1234, product_id=0x5678, joystick_type=4)
    assert main(["devices"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("0: Xbox pad (type xbox360, guid ff00") and lines[0].endswith(", mapped)")
    assert lines[1].startswith("1: Acme stick (type virtual, guid ") and lines[1].endswith(", no SDL mapping)")
