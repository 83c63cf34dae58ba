"""The one output contract: a command's products, written as a set or not at all.

Every command that writes goes through :class:`OutputSet`:

1. it refuses to replace any of its products without ``force`` (before any work);
2. it refuses a folder another lightsim command is writing into (an advisory ``flock`` on
   ``FOLDER/.lightsim.lock``, released by the kernel even when the holder is killed);
3. the command writes into a staging folder inside the output folder (same file system), and
   only when it has finished are the products renamed into place, one ``rename`` each;
4. on failure or interruption the staging folder is removed, and an output folder the command
   created is removed again if it holds nothing else, so a failed run leaves no trace.

State a long command keeps to resume (a render's checkpoint, photometric stereo's finished
bands) lives in the output folder itself under hidden names, written while the lock is held.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import shutil
import tempfile
from pathlib import Path

from lightsim.errors import OutputExistsError, OutputError

__all__ = ["OutputSet", "LOCK_NAME", "check_output_folder", "final_name"]

LOCK_NAME = ".lightsim.lock"

_HELD: dict[str, int] = {}
"""Folders this process holds the lock of, with how many sets nest in each (a capture session
locks its folder; its stages' sets write into sub-folders and the same folder)."""


def final_name(path: str) -> str:
    """``path`` as a user knows it: a staging folder's or a temporary file's name taken out
    (``OUT/.staging-x1y2/.a.exr.z3.exr`` is ``OUT/a.exr``), for messages."""
    import re

    path = re.sub(r"/\.staging-[^/]+", "", str(path))
    return re.sub(r"/\.([^/]+?)\.[A-Za-z0-9_]{8}(\.[^/.]+)?$", r"/\1", path)


def check_output_folder(folder: str | os.PathLike, what: str = "--out") -> Path:
    """``folder`` as a Path, refused (:class:`OutputError`) when it cannot be an output folder:
    an existing file, or a place no folder can be made (under ``/proc``, read-only, no parent
    permission). Nothing is created."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"{what} {folder} is a file, not a folder; give a folder")
    probe = folder
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise OutputError(f"{what} {folder}: {probe} is a file; give a folder")
    if not os.access(probe, os.W_OK | os.X_OK) or _read_only(probe):
        raise OutputError(f"{what} {folder}: {probe} is not writable; choose another place")
    return folder


def _read_only(path: Path) -> bool:
    try:
        return bool(os.statvfs(path).f_flag & os.ST_RDONLY) or str(path.resolve()).startswith(
            ("/proc", "/sys"))
    except OSError:
        return True


class OutputSet:
    """A command's products in ``folder``, written through a staging folder under a lock.

    Parameters
    ----------
    folder : path-like
        The output folder (created on entry if needed).
    products : iterable of str
        Names (files or folders directly in ``folder``) the command writes. An existing one is
        refused unless ``force``. On success every entry of the staging folder is renamed into
        place, replacing what has its name.
    force : bool
        Replace existing products.
    what : str
        How the folder is named in messages (the CLI option).

    Examples
    --------
    >>> with OutputSet(out, ["render.exr", "render.json"], force) as stage:  # doctest: +SKIP
    ...     write(stage / "render.exr"); write(stage / "render.json")
    """

    def __init__(self, folder, products, force: bool = False, what: str = "--out"):
        self.folder = check_output_folder(folder, what)
        self.what = what
        existing = [self.folder / p for p in dict.fromkeys(str(p) for p in products)
                    if (self.folder / p).exists()]
        if existing and not force:
            raise OutputExistsError(
                f"{', '.join(str(p) for p in existing)} exist{'s' if len(existing) == 1 else ''}"
                "; pass --force to replace, or choose another output")
        self._created: list[Path] = []
        self._lock_fd: int | None = None
        self._nested: str | None = None
        self.staging: Path | None = None

    @classmethod
    def for_files(cls, paths, force: bool = False, what: str = "--out") -> "OutputSet":
        """The set of files ``paths`` (all in one folder); write them as ``stage / path.name``."""
        paths = [Path(p) for p in paths]
        folders = {p.parent for p in paths}
        if len(folders) != 1:
            raise ValueError(f"an output set lives in one folder, got {sorted(folders)}")
        for path in paths:
            if path.is_dir():
                raise OutputError(f"{what} {path} is a folder; give a file name")
        return cls(folders.pop(), [p.name for p in paths], force, what)

    # -- the lock ----------------------------------------------------------------------------
    def _acquire(self) -> None:
        key = str(self.folder.resolve())
        if key in _HELD:                # a set nested in one this process writes (a stage)
            _HELD[key] += 1
            self._nested = key
            return
        path = self.folder / LOCK_NAME
        while True:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "?"
                os.close(fd)
                raise OutputError(f"{self.what} {self.folder}: another lightsim command "
                                  f"(pid {holder}) is writing into this folder; wait for it or "
                                  "choose another output") from None
            try:                        # the holder before us may have unlinked the file
                if os.fstat(fd).st_ino == os.stat(path).st_ino:
                    break
            except FileNotFoundError:
                pass
            os.close(fd)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._lock_fd = fd
        _HELD[key] = 1
        self._nested = key

    def _release(self) -> None:
        if self._nested is not None:
            _HELD[self._nested] -= 1
            if _HELD[self._nested] == 0:
                del _HELD[self._nested]
            self._nested = None
        if self._lock_fd is None:
            return
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.folder / LOCK_NAME)
        os.close(self._lock_fd)
        self._lock_fd = None

    # -- the set -----------------------------------------------------------------------------
    def __enter__(self) -> Path:
        missing = []
        probe = self.folder
        while not probe.exists():
            missing.append(probe)
            probe = probe.parent
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise OutputError(f"{self.what} {self.folder}: {error.strerror}; choose another "
                              "place") from None
        self._created = missing          # deepest first: removed in this order on failure
        self._acquire()
        if self._lock_fd is not None:   # the lock is ours: a staging folder left is a killed run's
            for left in self.folder.glob(".staging-*"):
                shutil.rmtree(left, ignore_errors=True)
        self.staging = Path(tempfile.mkdtemp(prefix=".staging-", dir=self.folder))
        return self.staging

    def __exit__(self, kind, error, trace) -> bool:
        try:
            if kind is None:
                self._commit()
        finally:
            if self.staging is not None:
                shutil.rmtree(self.staging, ignore_errors=True)
            self._release()
            if kind is not None:
                self._remove_created()
        return False

    def _commit(self) -> None:
        """Rename every entry of the staging folder into place (the declared products and any
        the command added, such as per-case maps)."""
        for source in sorted(self.staging.iterdir()):
            target = self.folder / source.name
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            try:
                os.replace(source, target)
            except OSError as error:
                if error.errno != errno.EXDEV:
                    raise
                shutil.move(str(source), str(target))

    def _remove_created(self) -> None:
        for folder in self._created:
            with contextlib.suppress(OSError):
                folder.rmdir()          # only when empty: resume state stays
