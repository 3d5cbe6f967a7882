"""The command line: headless episodes, exit codes, one-line errors."""

import re
import subprocess
import sys

import pytest

from mjteleop.cli import main


def test_headless_lift_episodes_print_success_and_length(capsys):
    assert main(["lift", "--device", "scripted", "--render", "none", "--episodes", "3", "--seed", "5", "--max-fr", "0"]) == 0
    out = capsys.readouterr().out
    episodes = re.findall(r"episode (\d+): (success|failure) in (\d+) steps", out)
    assert [int(e[0]) for e in episodes] == [0, 1, 2]
    assert all(e[1] == "success" and 10 < int(e[2]) < 1000 for e in episodes)
    assert "success rate 100%" in out


def test_same_seed_gives_the_same_episodes(capsys):
    args = ["stack", "--device", "scripted", "--render", "none", "--episodes", "2", "--seed", "8", "--max-fr", "0"]
    main(args)
    first = capsys.readouterr().out
    main(args)
    assert capsys.readouterr().out == first


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["lfit"], "invalid choice: 'lfit'"),
        (["lift", "--device", "joystick"], "invalid choice: 'joystick'"),
        (["lift", "--episodes", "many"], "expected a positive integer, not 'many'"),
        ([], "required"),
    ],
)
def test_bad_command_lines_give_one_line_and_exit_2(argv, needle, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("mjteleop: error:") and needle in err
    assert "Traceback" not in err


def test_console_entry_point_runs_as_a_module():
    proc = subprocess.run(
        [sys.executable, "-m", "mjteleop", "lift", "--device", "scripted", "--render", "none", "--episodes", "1", "--max-fr", "0"],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert "episode 0: success" in proc.stdout


def test_help_shows_examples(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["lift", "--help"])
    assert exit_info.value.code == 0
    assert "examples:" in capsys.readouterr().out
