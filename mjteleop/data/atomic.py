"""Edits an HDF5 file so that readers never see it change and a crash loses at most the edit in flight.

HDF5 rewrites metadata in place (B-trees, heaps, the superblock's end-of-file address): a reader
with the file open would see it change underneath, and a writer killed while that metadata is
flushed leaves a file whose newest objects point past its end. So a version of the file that has
a name readers may open is never written to again while anyone has it open:

- each edit goes into a scratch copy (``.<name>.scratch``), is synced, and the copy atomically
  replaces the file (rename); readers that had the previous version open keep reading it;
- the previous version, kept through a hard link, becomes the next scratch copy after the same
  edit is applied to it too, but only if no reader holds it (HDF5 readers take a shared lock on the
  file while it is open; the writer probes it) and it has no other name (a user's hard link, which
  thus keeps the version it was made of); otherwise it is left alone and the next edit starts
  from a fresh copy. Each edit is thus written twice and the file is copied once per
  session plus once per version a reader still held when it was superseded.

Platforms differ only inside :class:`FileSystem`: how a held version is seen (POSIX: the HDF5
lock probe; Windows: HDF5 takes no lock there, but Windows refuses to replace a file another
program has open, and the edit then waits in the scratch copy, see :class:`WindowsFileSystem`),
whether the folder can be synced and whether space can be reserved before HDF5 writes. The writer's own lock is the
``filelock`` package's, which the OS releases when the process dies, on every platform.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import filelock
import h5py

from mjteleop.data.layout import DataError

Edit = Callable[[h5py.File], None]
SPACE_MARGIN = 16 * 2**20  # bytes kept free beyond what an edit is estimated to need
LATE_READER_GRACE = 0.05  # s between a replace and probing the previous version: a reader that resolved the name just before opens and locks it within this


class DiskFullError(DataError):
    """Not enough free space for the next edit; the file still holds every earlier one."""


class ReaderHoldsFile(DataError):
    """Another program holds the file open and the platform refuses to replace it (Windows)."""


class FileSystem:
    """POSIX semantics: rename over an open file is allowed, folders can be synced, HDF5 readers lock."""

    def replace(self, source: Path, target: Path) -> None:
        """Atomic rename of ``source`` over ``target``, made durable by syncing the folder."""
        os.replace(source, target)
        self.sync_folder(target.parent)

    def sync_folder(self, folder: Path) -> None:
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)

    def reserve(self, path: Path, size: int, name: Path) -> None:
        """Allocate ``size`` bytes past the end of ``path``, or raise :class:`DiskFullError`."""
        if not hasattr(os, "posix_fallocate"):
            return
        fd = os.open(path, os.O_RDWR)
        try:
            end = os.fstat(fd).st_size
            try:
                os.posix_fallocate(fd, end, size)
            except OSError as exc:
                os.ftruncate(fd, end)
                if exc.errno == errno.ENOSPC:
                    raise DiskFullError(f"{name}: disk full ({size / 2**20:.1f} MB more needed)") from exc
                if exc.errno not in (errno.EOPNOTSUPP, errno.EINVAL):  # filesystems without fallocate
                    raise DataError(f"{name}: cannot write ({exc.strerror})") from exc
        finally:
            os.close(fd)

    def link(self, source: Path, target: Path) -> None:
        """A second name for ``source``; raises OSError where the filesystem has no hard links (FAT)."""
        os.link(source, target)

    def held(self, path: Path) -> bool:
        """Whether a reader holds ``path`` open (HDF5's shared lock; readers that disable it are not seen)."""
        import fcntl  # POSIX only: imported here so the module imports on Windows

        try:
            fd = os.open(path, os.O_RDONLY)
        except FileNotFoundError:
            return False
        except OSError:
            return True  # cannot even look: leave it alone
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return True
        finally:
            os.close(fd)  # closing releases the probe's lock
        return False


class WindowsFileSystem(FileSystem):
    """Windows semantics: replacing a file some program has open fails, folders cannot be synced.

    HDF5 takes no file lock on Windows, so a reader is seen only as a refused replace
    (``PermissionError``): the edit stays in the scratch copy, which is ahead of the file, until a
    later replace succeeds (the session retries at every edit and, for a while, when it closes).
    A replace that succeeded proves no reader had the previous version open, so it can be reused.
    """

    def replace(self, source: Path, target: Path) -> None:
        try:
            os.replace(source, target)
        except PermissionError as exc:
            raise ReaderHoldsFile(f"{target}: another program has it open") from exc

    def sync_folder(self, folder: Path) -> None:
        pass  # NTFS journals the rename itself; Windows cannot open a folder to flush it

    def reserve(self, path: Path, size: int, name: Path) -> None:
        pass  # no posix_fallocate: the free-space check before each edit is the only guard

    def held(self, path: Path) -> bool:
        return False


def native_file_system() -> FileSystem:
    """This platform's semantics."""
    return WindowsFileSystem() if sys.platform == "win32" else FileSystem()


class AtomicFile:
    """One writer's handle on ``path``; ``create`` (re)makes the file, ``apply`` edits it.

    Holds an exclusive lock (``.<name>.lock``) for its lifetime, so two sessions never write the
    same file; everything that reads the file to decide what to write happens after the lock is
    taken. ``close`` removes the scratch copy and the lock file. A crash leaves them behind: the
    next writer discards an unfinished scratch copy, or, when a marker says it holds finished
    edits a reader kept from landing (Windows), makes it the file.
    """

    def __init__(self, path: str | Path, fs: FileSystem | None = None) -> None:
        self.path = Path(path).resolve()
        self.fs = fs or native_file_system()
        folder, name = self.path.parent, self.path.name
        self.scratch = folder / f".{name}.scratch"
        self._previous = folder / f".{name}.previous"
        self._pending = folder / f".{name}.pending"  # the scratch copy holds edits the file lacks
        self._lock_path = folder / f".{name}.lock"
        if not folder.is_dir():
            raise DataError(f"{path}: folder {folder} does not exist")
        self._lock = filelock.FileLock(self._lock_path, timeout=0)
        try:
            self._lock.acquire()
        except filelock.Timeout as exc:
            raise DataError(f"{path}: another process is writing this file") from exc
        except OSError as exc:
            raise DataError(f"{path}: cannot write in {folder} ({exc.strerror or exc})") from exc
        self._mirrored = False  # the scratch copy equals the file
        self._ahead = 0  # edits in the scratch copy that a refused replace kept from the file
        self.copies = 0  # whole-file copies made by this writer (one per session, plus one per held version)
        self._copier: threading.Thread | None = None
        self._copy_error: BaseException | None = None
        try:
            self._recover()
        except BaseException:
            self._lock.release()
            raise

    # -- public ---------------------------------------------------------------------------
    def create(self, edit: Edit) -> None:
        """Replace (or create) the file, atomically, with a new one holding what ``edit`` writes."""
        self._join_copier()
        self._write(self.scratch, edit, mode="w")
        self._land(0)
        self._mirrored = False

    def mirror(self, background: bool = False) -> None:
        """Make the scratch copy (once per session; ``apply`` keeps it in step afterwards).

        In the background, the copy of a large file overlaps the first episode; ``apply`` waits for it.
        """
        if self._mirrored or self._copier is not None:
            return
        if not background:
            self._copy()
            return
        self._copier = threading.Thread(target=self._copy_guarded, name="mjteleop-mirror", daemon=True)
        self._copier.start()

    def check_space(self, needed: int) -> None:
        """Raise :class:`DiskFullError` unless the folder has room for an edit of ``needed`` bytes."""
        free = shutil.disk_usage(self.path.parent).free
        want = 2 * needed + SPACE_MARGIN  # the scratch copy, then the previous version
        if not self._mirrored and self._copier is None and self.path.exists():
            want += self.path.stat().st_size
        if free < want:
            raise DiskFullError(f"{self.path}: disk full ({free / 2**20:.1f} MB free, {want / 2**20:.1f} MB needed)")

    def apply(self, edit: Edit, size: int) -> None:
        """Apply ``edit``, which adds about ``size`` bytes, to the file: the whole edit lands at once,
        or (after a crash) none of it."""
        self._join_copier()
        self.check_space(size)
        self.mirror()
        self.fs.reserve(self.scratch, size, self.path)  # a full disk stops here, the scratch copy untouched
        self._mirrored = False
        self._pending.unlink(missing_ok=True)  # the scratch copy is being extended: not whole until synced
        try:
            self._write(self.scratch, edit, mode="a")
        except DataError:
            self._discard_scratch()
            raise
        behind = self._ahead + 1  # edits the previous version lacks
        try:
            if self._link_previous():
                self._land(behind)
            else:
                self._land_moving_aside()
        except ReaderHoldsFile:
            self._previous.unlink(missing_ok=True)
            self._ahead += 1
            self._mirrored = True  # the scratch copy is ahead, which is what the next edit extends
            return
        self._ahead = 0
        if behind > 1 or self._previous.stat().st_nlink > 1 or not self._settled():
            # left to its readers (or to another name a user gave it); the next edit copies afresh
            self._previous.unlink(missing_ok=True)
            return
        os.replace(self._previous, self.scratch)
        try:
            self._write(self.scratch, edit, mode="a", size=size)
        except DataError:
            self._discard_scratch()  # the file has the edit; the next one starts from a fresh copy
            return
        self._mirrored = True

    def rewrite(self, edit: Edit, size: int, check: Callable[[Path], None] | None = None) -> None:
        """Apply ``edit`` (about ``size`` new bytes) to a fresh copy, run ``check`` on it, and land it:
        for a writer with one edit (export-images). Failed or interrupted, the file is as it was and
        the copy is removed; nothing is written twice, since no next edit needs the previous version."""
        self._join_copier()
        free = shutil.disk_usage(self.path.parent).free
        want = size + SPACE_MARGIN + (0 if self._mirrored else self.path.stat().st_size)
        if free < want:
            raise DiskFullError(f"{self.path}: disk full ({free / 2**20:.1f} MB free, {want / 2**20:.1f} MB needed)")
        try:
            self.mirror()
            self.fs.reserve(self.scratch, size, self.path)  # a full disk stops here, before HDF5 writes
            self._mirrored = False
            self._write(self.scratch, edit, mode="a")
            if check is not None:
                check(self.scratch)
            self.fs.replace(self.scratch, self.path)
        except ReaderHoldsFile as exc:
            raise DataError(f"{exc}; close it and export again") from exc
        finally:
            self._discard_scratch()

    def close(self, wait: float = 10.0) -> None:
        """Land edits a reader held back (retrying for ``wait`` s), remove the scratch copy, unlock."""
        if not self._lock.is_locked:
            return
        try:
            self._join_copier()
        except DataError:
            pass
        deadline = time.monotonic() + wait
        while self._ahead:
            try:
                self._land(self._ahead)
                self._ahead = 0
            except ReaderHoldsFile as exc:
                if time.monotonic() > deadline:
                    self._lock.release()
                    raise DataError(
                        f"{self.path}: another program kept it open; {self._ahead} episodes wait in {self.scratch.name} "
                        "and land when this file is next recorded to"
                    ) from exc
                time.sleep(0.2)
        self._discard_scratch()
        try:
            self._lock_path.unlink(missing_ok=True)  # while still locked: a writer starting now makes a fresh lock file
        except PermissionError:
            pass  # Windows removes no open file; filelock deletes its lock file there on release
        self._lock.release()

    @property
    def ahead(self) -> int:
        """Edits waiting in the scratch copy for a reader to let go of the file (Windows)."""
        return self._ahead

    # -- steps ----------------------------------------------------------------------------
    def _recover(self) -> None:
        """Clean up after a crashed writer, landing finished edits it left waiting (Windows)."""
        if not self.path.exists() and self._previous.exists():
            os.replace(self._previous, self.path)  # killed between moving the file aside and landing
        self._previous.unlink(missing_ok=True)
        if self._pending.exists() and self.scratch.exists():
            try:
                self._ahead = int(json.loads(self._pending.read_text())["edits"])
            except (OSError, ValueError, KeyError, TypeError):
                self._ahead = 0
            if self._ahead:
                try:
                    self._land(self._ahead)
                    self._ahead = 0
                except ReaderHoldsFile:
                    self._mirrored = True
                    return
        self._discard_scratch()

    def _copy(self) -> None:
        try:
            shutil.copyfile(self.path, self.scratch)
            self._keep_ownership(self.scratch)
            self.copies += 1
        except OSError as exc:
            self.scratch.unlink(missing_ok=True)
            if exc.errno == errno.ENOSPC:
                raise DiskFullError(f"{self.path}: disk full: no room for the scratch copy ({self.scratch.name})") from exc
            raise DataError(f"{self.path}: cannot copy it to {self.scratch.name} ({exc.strerror or exc})") from exc
        self._mirrored = True

    def _copy_guarded(self) -> None:
        try:
            self._copy()
        except BaseException as exc:  # re-raised in the main thread by _join_copier
            self._copy_error = exc

    def _join_copier(self) -> None:
        if self._copier is None:
            return
        self._copier.join()
        self._copier = None
        error, self._copy_error = self._copy_error, None
        if error is not None:
            raise error

    def _keep_ownership(self, target: Path) -> None:
        """Give a new version the file's mode, owner and group (an append must not change them)."""
        stat = self.path.stat()
        shutil.copymode(self.path, target)
        if hasattr(os, "getuid") and (stat.st_uid, stat.st_gid) != (os.getuid(), os.getgid()):
            try:
                os.chown(target, stat.st_uid, stat.st_gid)
            except PermissionError:
                try:
                    os.chown(target, -1, stat.st_gid)  # a member of the group may keep at least that
                except PermissionError:
                    pass

    def _link_previous(self) -> bool:
        """Keep the current version under a second name; False where the filesystem has no hard links."""
        self._previous.unlink(missing_ok=True)
        if not self.path.exists():
            return False
        try:
            self.fs.link(self.path, self._previous)
        except OSError:
            return False
        return True

    def _land_moving_aside(self) -> None:
        """Without hard links: move the file aside, then land. For the microseconds in between the
        name is missing (a reader opening then gets "no such file"); a crash there is undone by
        the next writer, which moves the previous version back."""
        self.fs.replace(self.path, self._previous)
        try:
            self._land(self._ahead + 1)
        except BaseException:
            os.replace(self._previous, self.path)
            raise

    def _land(self, waiting: int) -> None:
        """Make the scratch copy the file; a refused replace (Windows) leaves a marker saying that
        the scratch copy holds ``waiting`` finished edits the file lacks."""
        try:
            self.fs.replace(self.scratch, self.path)
        except ReaderHoldsFile:
            self._pending.write_text(json.dumps({"edits": waiting}))
            raise
        self._pending.unlink(missing_ok=True)

    def _settled(self) -> bool:
        """Give a reader that opened the previous version just before the replace time to lock it."""
        time.sleep(LATE_READER_GRACE)
        return not self.fs.held(self._previous)

    def _discard_scratch(self) -> None:
        self.scratch.unlink(missing_ok=True)
        self._pending.unlink(missing_ok=True)
        self._mirrored = False
        self._ahead = 0

    def _write(self, target: Path, edit: Edit, mode: str, size: int = 0) -> None:
        """Run ``edit`` on ``target`` (a version no reader has open) and fsync it.

        The ``size`` bytes the edit needs are allocated first: libhdf5 crashes the process when a
        write fails for want of space (exit 139), so that has to fail here, before HDF5 writes.
        HDF5 truncates the file to its own end when it closes, so no space stays reserved.
        """
        if size:
            self.fs.reserve(target, size, self.path)
        try:
            with h5py.File(target, mode, locking=False) as f:
                edit(f)
            fd = os.open(target, os.O_RDWR)  # Windows flushes (FlushFileBuffers) only a handle open for writing
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        except OSError as exc:
            if exc.errno == errno.ENOSPC or "No space left" in str(exc):
                raise DiskFullError(f"{self.path}: disk full while writing it") from exc
            raise DataError(f"{self.path}: cannot write ({exc.strerror or exc})") from exc
