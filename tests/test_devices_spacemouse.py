"""SpaceMouse: HID report decoding on byte strings, and the device behind a fake HID handle.

Only the HID handle is fake (no such hardware here); it has hidapi's ``read``/``close`` interface
and replays reports as the real devices send them.
"""

from __future__ import annotations

import struct
import sys

import numpy as np
import pytest

from mjteleop.command import Event
from mjteleop.devices.device import DeviceError
from mjteleop.devices.spacemouse import (
    FULL_SCALE,
    PRODUCTS,
    HidReport,
    SpaceMouse,
    decode_report,
    open_spacemouse,
)

SPLIT = {  # translation in report 1, rotation in report 2 (7 bytes each)
    "SpaceNavigator": (0x046D, 0xC626),
    "SpaceMouse Compact": (0x256F, 0xC635),
    "SpaceMouse Pro": (0x046D, 0xC62B),
}
SINGLE = {  # all six axes in one 13-byte report 1
    "SpaceMouse Wireless": (0x256F, 0xC62F),
    "SpaceMouse Pro Wireless": (0x256F, 0xC632),
    "3Dconnexion Universal Receiver": (0x256F, 0xC652),
}


def split_reports(t: tuple[int, int, int], r: tuple[int, int, int]) -> list[bytes]:
    return [struct.pack("<B3h", 1, *t), struct.pack("<B3h", 2, *r)]


def single_report(t: tuple[int, int, int], r: tuple[int, int, int]) -> bytes:
    return struct.pack("<B6h", 1, *t, *r)


def buttons_report(mask: int, width: int = 1) -> bytes:
    return bytes([3]) + mask.to_bytes(width, "little")


class FakeHid:
    """Replays queued reports through hidapi's non-blocking ``read``; unplugs on request."""

    def __init__(self) -> None:
        self.queue: list[bytes] = []
        self.unplugged = False
        self.closed = 0

    def read(self, max_length: int, timeout_ms: int = 0) -> list[int]:
        if self.unplugged:
            raise OSError("read error")
        return list(self.queue.pop(0)[:max_length]) if self.queue else []

    def close(self) -> None:
        self.closed += 1


@pytest.mark.parametrize("product", sorted(SPLIT))
def test_decode_split_reports(product):
    assert product in PRODUCTS.values() and PRODUCTS[SPLIT[product]] == product
    translation, rotation = split_reports((120, -350, 7), (-1, 32767, -32768))
    assert translation == bytes.fromhex("01 7800 a2fe 0700".replace(" ", ""))
    assert decode_report(translation) == HidReport(translation=(120, -350, 7))
    assert decode_report(rotation) == HidReport(rotation=(-1, 32767, -32768))


@pytest.mark.parametrize("product", sorted(SINGLE))
def test_decode_single_report(product):
    assert PRODUCTS[SINGLE[product]] == product
    data = bytes.fromhex("01" "0a00" "f6ff" "5e01" "a2fe" "0000" "ff7f")
    assert decode_report(data) == HidReport(translation=(10, -10, 350), rotation=(-350, 0, 32767))
    assert decode_report(list(data)) == decode_report(data)  # hidapi hands out lists of ints


def test_decode_buttons_and_other_reports():
    assert decode_report(buttons_report(0b01)) == HidReport(buttons=1)
    assert decode_report(buttons_report(0b10)) == HidReport(buttons=2)
    assert decode_report(bytes.fromhex("03 00 01 00 00".replace(" ", ""))) == HidReport(buttons=256)
    assert decode_report(bytes([0x17, 100])) == HidReport()  # battery level: ignored
    assert decode_report(b"") == HidReport()
    assert decode_report(bytes([1, 0, 0])) == HidReport()  # truncated


def test_split_device_motion_maps_to_robot_twist():
    hid = FakeHid()
    mouse = SpaceMouse(hid_device=hid, product_name="SpaceNavigator")
    # Push forward (-y_hid) 175, push left (-x_hid) 350, pull up (-z_hid) 70.
    # Tilt right, tilt forward, twist counter-clockwise: -ry, -rx, -rz in the HID frame.
    hid.queue += split_reports((-350, -175, -70), (-35, -105, -700))
    twist = mouse.read({}).twist
    np.testing.assert_allclose(twist, [0.5, 1.0, 0.2, 0.3, 0.1, 1.0], atol=1e-12)
    assert mouse.status == "spacemouse: SpaceNavigator"

    hid.queue += split_reports((0, 0, 0), (0, 0, 0))[:1]  # translation released, rotation held
    np.testing.assert_allclose(mouse.read({}).twist, [0, 0, 0, 0.3, 0.1, 1.0], atol=1e-12)


def test_single_report_device_and_sensitivity():
    hid = FakeHid()
    mouse = SpaceMouse(0.5, 2.0, hid_device=hid, product_name="SpaceMouse Wireless")
    hid.queue.append(single_report((35, 70, -175), (0, 0, 35)))
    twist = mouse.read({}).twist
    expected = np.array([-70, -35, 175, 0, 0, -35]) / FULL_SCALE * np.array([0.5] * 3 + [2.0] * 3)
    np.testing.assert_allclose(twist, expected, atol=1e-12)


def test_all_pending_reports_drained_latest_wins():
    hid = FakeHid()
    mouse = SpaceMouse(hid_device=hid)
    hid.queue += [single_report((0, -35 * k, 0), (0, 0, 0)) for k in range(1, 6)]
    assert mouse.read({}).twist[0] == pytest.approx(175 / FULL_SCALE)
    assert hid.queue == []
    assert mouse.read({}).twist[0] == pytest.approx(175 / FULL_SCALE)  # no report: state holds


def test_buttons_toggle_grip_and_reset_once_per_press():
    hid = FakeHid()
    mouse = SpaceMouse(hid_device=hid)
    hid.queue.append(buttons_report(LEFT := 0b01))
    command = mouse.read({})
    assert command.gripper == 1.0 and command.events == Event.NONE
    hid.queue.append(buttons_report(LEFT))  # still held (repeated report)
    assert mouse.read({}).gripper == 1.0
    hid.queue += [buttons_report(0), buttons_report(LEFT), buttons_report(0)]  # tap within a step
    assert mouse.read({}).gripper == -1.0
    hid.queue.append(buttons_report(0b10))
    assert mouse.read({}).events == Event.RESET
    hid.queue.append(buttons_report(0b10))
    assert mouse.read({}).events == Event.NONE
    assert mouse.read({}).gripper == -1.0


def test_unplug_zeroes_twist_and_reports_disconnected():
    hid = FakeHid()
    mouse = SpaceMouse(hid_device=hid, product_name="SpaceMouse Compact")
    hid.queue += split_reports((0, -350, 0), (0, 0, 0))
    assert mouse.read({}).twist[0] == 1.0
    hid.unplugged = True
    command = mouse.read({})
    assert np.abs(command.twist).max() == 0.0
    assert not mouse.connected and "unplugged" in mouse.status
    assert np.abs(mouse.read({}).twist).max() == 0.0
    mouse.close()
    assert hid.closed == 0  # the failed handle is already gone


def test_missing_hidapi_is_a_one_line_device_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "hid", None)
    with pytest.raises(DeviceError, match=r"^the SpaceMouse needs hidapi: pip install 'mjteleop\[spacemouse\]'$"):
        open_spacemouse()


def test_no_device_is_a_one_line_device_error():
    hid = pytest.importorskip("hid", reason="hidapi (extra 'spacemouse') not installed")
    present = [e for e in hid.enumerate() if (e["vendor_id"], e["product_id"]) in PRODUCTS]
    if present:
        pytest.skip("a real 3Dconnexion device is attached")
    with pytest.raises(DeviceError, match=r"^no 3Dconnexion SpaceMouse found \(hidapi sees \d+ HID devices\)$"):
        SpaceMouse()
