"""Gamepad mapping files: TOML/JSON loading, overrides, and one-line errors naming the bad key."""

from __future__ import annotations

import json

import pytest

from mjteleop.devices.device import DeviceError
from mjteleop.devices.gamepad_mapping import AxisBinding, GamepadMapping, MappingError

OVERRIDES = {
    "deadzone": 0.15,
    "trigger_deadzone": 0.0,
    "expo": 0.6,
    "axes": {
        "z": {"source": "dpup", "negative": "dpdown", "gain": 0.5},
        "yaw": {"invert": False},
        "roll": {"negative": ""},
    },
    "buttons": {"gripper": "a", "reset": "b", "switch_arm": "rightstick", "quit": ""},
}
TOML = """
deadzone = 0.15
trigger_deadzone = 0
expo = 0.6
[axes.z]
source = "dpup"
negative = "dpdown"
gain = 0.5
[axes.yaw]
invert = false
[axes.roll]
negative = ""
[buttons]
gripper = "a"
reset = "b"
switch_arm = "rightstick"
quit = ""
"""


def test_toml_and_json_give_the_same_mapping(tmp_path):
    (tmp_path / "m.toml").write_text(TOML)
    (tmp_path / "m.json").write_text(json.dumps(OVERRIDES))
    base = GamepadMapping.xbox()
    from_toml = base.with_file(tmp_path / "m.toml")
    from_json = base.with_file(tmp_path / "m.json")
    assert from_toml == from_json
    assert (from_toml.deadzone, from_toml.trigger_deadzone, from_toml.expo) == (0.15, 0.0, 0.6)
    axes = from_toml.bindings.axes
    assert axes["z"] == AxisBinding("dpup", negative="dpdown", gain=0.5)
    assert axes["yaw"] == AxisBinding("rightx", invert=False)  # only the given field changed
    assert axes["roll"] == AxisBinding("rightshoulder")
    assert axes["x"] == base.bindings.axes["x"]
    assert dict(from_toml.bindings.buttons) == {
        "gripper": "a", "reset": "b", "pause": "start", "quit": "", "switch_arm": "rightstick", "rewind": "dpleft", "takeover": ""}


def test_defaults_match_the_documented_xbox_layout():
    mapping = GamepadMapping.xbox()
    assert (mapping.deadzone, mapping.trigger_deadzone, mapping.expo) == (0.1, 0.05, 0.3)
    axes = mapping.bindings.axes
    assert axes["x"] == AxisBinding("lefty", invert=True)
    assert axes["y"] == AxisBinding("leftx", invert=True)
    assert axes["z"] == AxisBinding("righttrigger", negative="lefttrigger")
    assert axes["roll"] == AxisBinding("rightshoulder", negative="leftshoulder")
    assert axes["pitch"] == AxisBinding("righty", invert=True)
    assert axes["yaw"] == AxisBinding("rightx", invert=True)
    assert dict(mapping.bindings.buttons) == {
        "gripper": "x", "reset": "y", "pause": "start", "quit": "back", "switch_arm": "", "rewind": "dpleft", "takeover": ""}


@pytest.mark.parametrize("controller_type", ["switchpro", "joyconpair", "joyconleft", "joyconright"])
def test_nintendo_pads_get_face_buttons_by_position(controller_type):
    buttons = GamepadMapping.for_controller_type(controller_type).bindings.buttons
    assert (buttons["gripper"], buttons["reset"]) == ("y", "x")
    assert (buttons["pause"], buttons["quit"]) == ("start", "back")


@pytest.mark.parametrize("controller_type", ["xbox360", "xboxone", "ps4", "ps5", "unknown", "virtual"])
def test_other_pads_use_sdl_positions_as_is(controller_type):
    assert GamepadMapping.for_controller_type(controller_type) == GamepadMapping.xbox()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("deadzon = 0.2", "m.toml: unknown key deadzon (expected one of axes, buttons, deadzone, expo, rumble, trigger_deadzone)"),
        ("[axes.forward]\nsource = 'lefty'", "m.toml: unknown key axes.forward (expected one of pitch, roll, x, y, yaw, z)"),
        ("[axes.x]\nsign = -1", "m.toml: unknown key axes.x.sign (expected one of gain, invert, negative, source)"),
        ("[axes.x]\nsource = 'leftz'", "m.toml: axes.x.source: unknown input 'leftz'"),
        ("[axes.z]\nnegative = 'LT'", "m.toml: axes.z.negative: unknown input 'LT'"),
        ("[axes.x]\nsource = 3", "m.toml: axes.x.source: must be a string"),
        ("[axes.x]\ninvert = 'yes'", "m.toml: axes.x.invert: must be true or false"),
        ("[axes.x]\ngain = 'fast'", "m.toml: axes.x.gain: must be a finite number"),
        ("[axes.x]\ngain = nan", "m.toml: axes.x.gain: must be a finite number"),
        ("[axes.x]\ngain = true", "m.toml: axes.x.gain: must be a finite number"),
        ("axes = 3", "m.toml: axes: must be a table"),
        ("axes = {x = 'lefty'}", "m.toml: axes.x: must be a table"),
        ("deadzone = 1.5", "m.toml: deadzone: 1.5 is outside [0.0, 0.95]"),
        ("expo = -0.1", "m.toml: expo: -0.1 is outside [0.0, 1.0]"),
        ("[buttons]\ngrip = 'x'", "m.toml: unknown key buttons.grip (expected one of gripper, pause, quit, reset, rewind, switch_arm, takeover)"),
        ("[buttons]\nreset = 'leftx'", "m.toml: buttons.reset: unknown button 'leftx'"),
        ("[buttons]\nreset = 'x'", "m.toml: buttons.reset: 'x' is already bound to gripper"),
        ("[buttons]\npause = ['start']", "m.toml: buttons.pause: must be a string"),
        ("deadzone = \n", "m.toml: not valid TOML: Invalid value (at line 1, column 12)"),
    ],
)
def test_bad_file_is_one_line_naming_the_key(tmp_path, text, message):
    path = tmp_path / "m.toml"
    path.write_text(text)
    with pytest.raises(MappingError) as error:
        GamepadMapping.xbox().with_file(path)
    assert str(error.value) == message


def test_bad_json_and_wrong_suffix_and_missing_file(tmp_path):
    bad = tmp_path / "m.json"
    bad.write_text('{"axes": {"x": {"gain": 2,}}}')
    with pytest.raises(MappingError, match=r"^m\.json: not valid JSON: Expecting property name"):
        GamepadMapping.xbox().with_file(bad)
    listed = tmp_path / "l.json"
    listed.write_text("[1, 2]")
    with pytest.raises(MappingError, match=r"^l\.json: the top level must be a table$"):
        GamepadMapping.xbox().with_file(listed)
    yaml = tmp_path / "m.yaml"
    yaml.write_text("expo: 1")
    with pytest.raises(MappingError, match=r"^m\.yaml: mapping files must end in \.toml or \.json$"):
        GamepadMapping.xbox().with_file(yaml)
    with pytest.raises(MappingError, match=r"^cannot read mapping file .*nope\.toml: No such file or directory$"):
        GamepadMapping.xbox().with_file(tmp_path / "nope.toml")


def test_mapping_error_is_a_device_error():
    assert issubclass(MappingError, DeviceError)
