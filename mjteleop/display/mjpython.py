"""macOS: re-run the command under ``mjpython`` when the native viewer is asked for.

MuJoCo's passive viewer needs the macOS main thread for Cocoa, so on macOS it runs only under
``mjpython``, the launcher in MuJoCo's macOS wheel (installed beside the Python executable).
The entry point replaces itself with ``mjpython -m mjteleop <same arguments>`` before anything
heavy is imported; the exit code is then mjpython's own. Headless and offscreen modes never
need it, and nothing changes on Linux or Windows.
"""

from __future__ import annotations

import os
import shlex
import shutil
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

from mjteleop.display import DisplayError

RELAUNCHED = "MJTELEOP_UNDER_MJPYTHON"  # set in the environment of the re-run: never re-run twice


class MjpythonError(DisplayError):
    """The native viewer on macOS needs mjpython, and it cannot be found or did not take effect."""


def under_mjpython() -> bool:
    """True inside mjpython: its launcher sets up ``mujoco.viewer`` before the script runs."""
    viewer = sys.modules.get("mujoco.viewer")
    return getattr(viewer, "_MJPYTHON", None) is not None


def find_mjpython(executable: str, path: str | None) -> str | None:
    """``mjpython`` beside ``executable`` (the same environment), else the first one on ``path``."""
    beside = Path(executable).parent / "mjpython"
    if beside.is_file() and os.access(beside, os.X_OK):
        return str(beside)
    return shutil.which("mjpython", path=path)


def mjpython_command(
    args: Sequence[str],
    *,
    platform: str | None = None,
    executable: str | None = None,
    environ: Mapping[str, str] | None = None,
) -> list[str] | None:
    """The command that re-runs ``mjteleop args`` under mjpython, or None where it is not needed."""
    platform = sys.platform if platform is None else platform
    executable = sys.executable if executable is None else executable
    environ = os.environ if environ is None else environ
    if platform != "darwin" or under_mjpython():
        return None
    how = f"run: {shlex.join(['mjpython', '-m', 'mjteleop', *args])}"
    if environ.get(RELAUNCHED):
        raise MjpythonError(f"the viewer still is not under mjpython after re-running under it; {how}")
    mjpython = find_mjpython(executable, environ.get("PATH"))
    if mjpython is None:
        raise MjpythonError(
            f"on macOS the MuJoCo viewer runs only under mjpython (from MuJoCo's macOS wheel), "
            f"found neither beside {executable} nor on PATH; {how} "
            "(or use --render offscreen --video OUT.mp4, or --render none)"
        )
    return [mjpython, "-m", "mjteleop", *args]


def relaunch_under_mjpython(
    args: Sequence[str],
    *,
    platform: str | None = None,
    executable: str | None = None,
) -> None:
    """Replace this process with ``mjpython -m mjteleop args`` where the viewer needs it; else return."""
    command = mjpython_command(args, platform=platform, executable=executable)
    if command is None:
        return
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(command[0], command, {**os.environ, RELAUNCHED: "1"})
