"""Paths the user names: a regular file or a clear one-line refusal, before anything opens or reads it.

Opening a FIFO for reading blocks until a writer comes, reading /dev/zero never ends, and a
device or socket is never a robot, mapping or demonstration file; ``os.stat`` says which is
which without opening anything.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from mjteleop.errors import MjteleopError

_KINDS = ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


class PathError(MjteleopError):
    """A path argument is missing or names something other than a regular file."""


def not_regular(mode: int) -> str:
    """What a non-regular file is, for a message ("a FIFO", "a folder", ...)."""
    if stat.S_ISDIR(mode):
        return "a folder"
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def regular_file(path: str | Path, error: type[MjteleopError] = PathError, label: str = "") -> Path:
    """``path`` when it is a regular file (or a link to one); else ``error`` saying what it is.

    "no such file" is said only when nothing is there; ``label`` (e.g. "--mapping ") starts the message.
    """
    path = Path(path)
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise error(f"{label}{path}: no such file") from None
    except OSError as exc:
        raise error(f"{label}{path}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(mode):
        raise error(f"{label}{path}: not a regular file ({not_regular(mode)})")
    return path


def read_limited(path: str | Path, limit: int, error: type[MjteleopError] = PathError, label: str = "") -> bytes:
    """The bytes of the regular file ``path``, refused beyond ``limit`` bytes (read no further than that)."""
    path = regular_file(path, error, label)
    try:
        with open(path, "rb") as handle:
            data = handle.read(limit + 1)
    except OSError as exc:
        raise error(f"{label}{path}: cannot read it ({exc.strerror or exc})") from None
    if len(data) > limit:
        raise error(f"{label}{path}: larger than {limit // 1024} KiB, too large for this kind of file")
    return data


def refuse_special(path: str | Path, error: type[MjteleopError] = PathError, label: str = "") -> None:
    """Raise ``error`` when ``path`` exists and is not a regular file (an output must not replace a device or FIFO)."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return  # missing (it will be created) or unreachable (the writer reports it)
    if not stat.S_ISREG(mode):
        raise error(f"{label}{path}: not a regular file ({not_regular(mode)})")
