"""What a new user meets on the command line: one-line errors with a way out, exit code 2, examples."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from mjteleop.cli import main
from mjteleop.devices.device import Device
from mjteleop.display.overlay import help_columns, status_columns
from mjteleop.session import LoopStatus


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("mjteleop: error: ") and "Traceback" not in err, err
    return err


def test_no_display_suggests_offscreen_or_none():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-m", "mjteleop", "lift", "--device", "scripted"],
                          env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "no display" in proc.stderr and "--render offscreen --video OUT.mp4" in proc.stderr and "--render none" in proc.stderr


@pytest.mark.parametrize("render", [["--render", "none"], ["--video", "x.mp4"]])
def test_unknown_camera_lists_the_valid_ones(render, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["lift", "--device", "scripted", "--episodes", "1", "--camera", "eye", *render]) == 2
    err = one_line_error(capsys)
    assert "unknown camera 'eye'" in err
    for name in ("frontview", "agentview", "birdview", "sideview", "robot0_eye_in_hand"):
        assert name in err
    assert not (tmp_path / "x.mp4").exists()


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--render", "native", "--video", "x.mp4"], "--video records the offscreen renderer"),
        (["--render", "offscreen"], "add --video OUT.mp4"),
        (["--device", "mouse", "--render", "none"], "use --render native"),
        (["--video", "no/such/folder/x.mp4"], "does not exist"),
    ],
)
def test_render_choices_that_do_not_fit_are_one_line(argv, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["--device", "scripted", *argv] if "--device" not in argv else argv
    assert main(["lift", *argv]) == 2
    assert needle in one_line_error(capsys)


def test_help_shows_render_examples(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["lift", "--help"])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    for text in ("--render {native,offscreen,none}", "--camera NAME", "--video OUT.mp4", "--device mouse",
                 "--video lift.mp4", "F9"):
        assert text in out


class Unplugged(Device):
    name = "xbox"

    def read(self, observation):
        return self.command

    @property
    def connected(self) -> bool:
        return False

    def bindings(self):
        return [("X", "toggle gripper")]


def test_status_overlay_says_what_is_going_on():
    status = LoopStatus(episode=3, step=120, success=True, paused=True, recording=True, realtime_factor=0.987,
                        loop_time=0.0123, behind=True, episodes_kept=2)
    labels, values = status_columns(status, Unplugged(), "Lift", 1000)
    rows = dict(zip(labels.splitlines(), values.splitlines()))
    assert rows["device"] == "xbox: waiting for device"
    assert rows["recording"] == "on, 2 kept"
    assert rows["episode"] == "3   step 120 / 1000   PAUSED"
    assert rows["success"] == "yes"
    assert rows["speed"] == "0.99x real time, loop 12.3 ms, falling behind"
    keys, effects = help_columns(Unplugged())
    assert ("X", "toggle gripper") in zip(keys.splitlines(), effects.splitlines())
    assert "F9" in keys
