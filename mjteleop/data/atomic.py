"""Edits an HDF5 file so that a crash at any moment leaves it with all of an edit or none of it.

HDF5 rewrites metadata in place (group B-trees, heaps, the superblock's end-of-file address), and a
process killed while that metadata is flushed leaves a file whose newest objects point past its
end: 3 of 300 SIGKILLs timed inside an append did that. So the file itself is never written to.
Each edit goes into a scratch copy beside it, which then atomically replaces the file (rename).
The previous version, kept through a hard link, becomes the next scratch copy once the same edit
has been applied to it too; each edit is thus written twice, and the file is only ever copied
once, when a session starts.
"""

from __future__ import annotations

import fcntl
import os
import shutil
from collections.abc import Callable
from pathlib import Path

import h5py

from mjteleop.data.layout import DataError

Edit = Callable[[h5py.File], None]


class AtomicFile:
    """One writer's handle on ``path``; ``create`` (re)makes the file, ``apply`` edits it.

    Holds an exclusive lock (``.<name>.lock``) for its lifetime, so two sessions never write the
    same file. ``close`` removes the scratch copy and the lock; after a crash they are left
    behind and the next session reuses them.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path).resolve()
        folder, name = self.path.parent, self.path.name
        self.scratch = folder / f".{name}.scratch"
        self._previous = folder / f".{name}.previous"
        self._lock_path = folder / f".{name}.lock"
        if not folder.is_dir():
            raise DataError(f"{path}: folder {folder} does not exist")
        try:
            self._lock = os.open(self._lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise DataError(f"{path}: cannot write in {folder} ({exc.strerror})") from exc
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(self._lock)
            raise DataError(f"{path}: another process is writing this file") from exc
        self._mirrored = False  # the scratch copy equals the file

    def create(self, edit: Edit) -> None:
        """Replace (or create) the file, atomically, with a new one holding what ``edit`` writes."""
        self._write(self.scratch, edit, mode="w")
        self._replace(self.scratch, self.path)
        self._mirrored = False

    def mirror(self) -> None:
        """Make the scratch copy (once per session; ``apply`` keeps it in step afterwards)."""
        if not self._mirrored:
            try:
                shutil.copyfile(self.path, self.scratch)
                shutil.copymode(self.path, self.scratch)
            except OSError as exc:
                raise DataError(f"{self.path}: cannot copy it to {self.scratch.name} ({exc.strerror or exc})") from exc
            self._mirrored = True

    def apply(self, edit: Edit) -> None:
        """Apply ``edit`` to the file: the whole edit lands at once, or (after a crash) none of it."""
        self.mirror()
        self._mirrored = False
        self._write(self.scratch, edit, mode="a")
        self._previous.unlink(missing_ok=True)
        try:
            os.link(self.path, self._previous)
        except OSError:  # no hard links on this filesystem: the next edit starts from a fresh copy
            self._replace(self.scratch, self.path)
            return
        self._replace(self.scratch, self.path)
        os.replace(self._previous, self.scratch)
        try:
            self._write(self.scratch, edit, mode="a")
        except DataError:
            return  # the file has the edit; the next one starts from a fresh copy
        self._mirrored = True

    def close(self) -> None:
        """Remove the scratch copy and release the lock; the file is complete. Safe to call twice."""
        if self._lock < 0:
            return
        self.scratch.unlink(missing_ok=True)
        self._previous.unlink(missing_ok=True)
        self._lock_path.unlink(missing_ok=True)
        os.close(self._lock)
        self._lock = -1

    def _write(self, target: Path, edit: Edit, mode: str) -> None:
        """Run ``edit`` on ``target`` (the scratch copy, which no reader opens) and fsync it."""
        try:
            with h5py.File(target, mode, locking=False) as f:
                edit(f)
            fd = os.open(target, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        except OSError as exc:
            raise DataError(f"{self.path}: cannot write ({exc.strerror or exc})") from exc

    def _replace(self, source: Path, target: Path) -> None:
        """Atomic rename, made durable by syncing the folder."""
        os.replace(source, target)
        fd = os.open(self.path.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
