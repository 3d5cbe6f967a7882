"""Combines demonstration files of one task and layout (several sessions, operators or parallel
headless workers) into a new file: demos renumbered in order, total and masks rebuilt.

Every input must pass ``info --check`` and share the first one's header (task, settings) and
observation keys; the first mismatch is refused in one line and nothing is written. Demos are
copied object by object inside libhdf5 (memory stays flat), into a scratch file that replaces
the output only when complete.
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Sequence
from contextlib import ExitStack
from pathlib import Path

import h5py

from mjteleop.data.atomic import AtomicFile, DiskFullError
from mjteleop.data.check import file_problems
from mjteleop.data.layout import (
    DATA,
    DataError,
    Header,
    demo_name,
    demo_names,
    open_file,
    update_index,
)

RESTAMPED = ("date", "time", "total")  # /data attributes the merged file gets anew


class MergeError(DataError):
    """Files that cannot be combined: damaged, another task or layout, or an unusable output path."""


def merge(sources: Sequence[str | Path], out: str | Path) -> int:
    """Write the demos of ``sources``, in order, into the new file ``out``; returns how many."""
    out = Path(out)
    paths = [Path(p) for p in sources]
    if out.exists():
        raise MergeError(f"{out}: already exists (merge writes a new file)")
    if any(p.resolve() == out.resolve() for p in paths if p.exists()):
        raise MergeError(f"{out}: is also an input")
    with ExitStack() as stack:
        files = [stack.enter_context(open_file(p)) for p in paths]
        header, keys = _check_inputs(files)
        names = [demo_names(f) for f in files]
        writer = AtomicFile(out)
        try:
            needed = sum(p.stat().st_size for p in paths)
            if shutil.disk_usage(out.resolve().parent).free < needed + (16 << 20):
                raise DiskFullError(f"{out}: disk full (the merged file needs about {needed / 2**20:.0f} MB)")
            writer.create(lambda f: _write(f, files, names, header))
        finally:
            writer.close()
    return sum(len(n) for n in names)


def _check_inputs(files: list[h5py.File]) -> tuple[Header, list[str]]:
    """The shared header and observation keys, after every input passed the check and matched the first."""
    for f in files:
        problems = file_problems(f)
        if problems:
            more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
            raise MergeError(f"{problems[0]}{more}; nothing was merged")
    first = files[0]
    header = Header.read(first)
    keys = _obs_keys(first)
    for f in files:
        try:
            header.check(f)
        except DataError as exc:
            raise MergeError(f"{exc}, unlike {first.filename}; nothing was merged") from exc
        other = _obs_keys(f)
        if keys and other and other != keys:
            raise MergeError(f"{f.filename}: its demos observe {', '.join(other)}, those of {first.filename} "
                             f"{', '.join(keys)}; nothing was merged")
        keys = keys or other
    return header, keys


def _obs_keys(f: h5py.File) -> list[str]:
    names = demo_names(f)
    return sorted(f[DATA][names[0]].get("obs", {}).keys()) if names else []


def _write(out: h5py.File, files: list[h5py.File], names: list[list[str]], header: Header) -> None:
    now = time.localtime()
    header.write(out, f"{now.tm_mon}-{now.tm_mday}-{now.tm_year}", f"{now.tm_hour}:{now.tm_min}:{now.tm_sec}")
    data = out[DATA]
    for key, value in files[0][DATA].attrs.items():  # attributes other tools added travel along
        if key not in data.attrs and key not in RESTAMPED:
            data.attrs[key] = value
    index, steps = 0, 0
    for f, demos in zip(files, names, strict=True):
        for name in demos:
            index += 1
            f.copy(f[DATA][name], data, name=demo_name(index))
            steps += f[DATA][name]["actions"].shape[0]
    update_index(out, added=steps)
