"""Combines demonstration files of one task and layout (several sessions, operators or parallel
headless workers) into a new file: demos renumbered in order, total and masks rebuilt.

Every input must pass ``info --check`` and share the first one's header (task, settings) and
observation keys; the first mismatch is refused in one line and nothing is written. Demos are
copied object by object inside libhdf5 (memory stays flat), into a scratch file that replaces
the output only when complete.
"""

from __future__ import annotations

import hashlib
import shutil
import time
from collections.abc import Sequence
from contextlib import ExitStack
from pathlib import Path

import h5py
import numpy as np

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


def merge(sources: Sequence[str | Path], out: str | Path, allow_duplicates: bool = False) -> int:
    """Write the demos of ``sources``, in order, into the new file ``out``; returns how many.

    The same demonstration twice (one file given twice, under another name, as a hard or symbolic
    link or a copy, or one demo in two files) is refused unless ``allow_duplicates``: it would
    weigh twice in training and sit in both the train and the valid split.
    """
    out = Path(out)
    paths = [Path(p) for p in sources]
    if out.exists():
        raise MergeError(f"{out}: already exists (merge writes a new file)")
    if any(p.resolve() == out.resolve() for p in paths if p.exists()):
        raise MergeError(f"{out}: is also an input")
    if not allow_duplicates:
        _refuse_same_files(paths)
    with ExitStack() as stack:
        files = [stack.enter_context(open_file(p)) for p in paths]
        header, keys = _check_inputs(files)
        names = [demo_names(f) for f in files]
        if not allow_duplicates:
            _refuse_same_demos(files, names)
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
            header.check(f, other=str(first.filename))
        except DataError as exc:
            raise MergeError(f"{exc}, unlike {first.filename}; nothing was merged") from exc
        other = _obs_keys(f)
        if keys and other and other != keys:
            raise MergeError(f"{f.filename}: its demos observe {', '.join(other)}, those of {first.filename} "
                             f"{', '.join(keys)}; nothing was merged")
        keys = keys or other
    return header, keys


def _refuse_same_files(paths: list[Path]) -> None:
    """Refuse one file given twice, by any name (the same path, a hard or a symbolic link)."""
    seen: dict[tuple[int, int], Path] = {}
    for path in paths:
        try:
            stat = path.stat()
        except OSError:
            continue  # opening it says what is wrong
        key = (stat.st_dev, stat.st_ino)
        if key in seen:
            how = "is given twice" if path == seen[key] else f"is the same file as {seen[key]}"
            raise MergeError(f"{path}: {how}, so its demos would be merged twice (--allow-duplicates merges them anyway); "
                             "nothing was merged")
        seen[key] = path


def _refuse_same_demos(files: list[h5py.File], names: list[list[str]]) -> None:
    """Refuse any demo whose recorded content another one has (a copy of a file, a demo merged before)."""
    contents: dict[str, str] = {}
    for f, demos in zip(files, names, strict=True):
        for name in demos:
            where = f"{f.filename}: {DATA}/{name}"
            digest = _content_hash(f[DATA][name])
            if digest in contents:
                raise MergeError(f"{where} is the same demonstration as {contents[digest]} "
                                 "(--allow-duplicates merges it twice); nothing was merged")
            contents[digest] = where


def _content_hash(group: h5py.Group) -> str:
    """SHA-256 of what a demo recorded: its states, actions and physics state (attributes aside)."""
    digest = hashlib.sha256()
    for key in ("states", "actions", "physics_state"):
        if key in group:
            values = np.ascontiguousarray(group[key][()])
            digest.update(f"{key}{values.dtype.str}{values.shape}".encode())
            digest.update(values.tobytes())
    return digest.hexdigest()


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
