"""Safe outputs: an exclusive lock per output, atomic replacement, no overwrite without force.

A file is written under a temporary name in its own folder and renamed onto its final
name only when it is complete, so ``--force`` never destroys a good file before the new
one exists, and a reader never sees half a file. While it is written, a lock file
``.<name>.lock`` next to it (``flock``, released by the kernel if the process dies)
keeps a second hav-sim process from writing the same output.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
from pathlib import Path

from hav_sim.errors import HavSimError
from hav_sim.validate import output_path


def check_target(path: str | Path, force: bool, what: str = "output", folder: bool = False) -> Path:
    """Refuse, before any work, an output that exists (without ``force``) or has the wrong kind."""
    path = output_path(what, path)
    if folder:
        if path.exists() and not path.is_dir():
            raise HavSimError(f"{what}: {path} is a file (allowed: a folder, new or existing)")
        return path
    if path.is_dir():
        raise HavSimError(f"{what}: {path} is a folder (allowed: a file name)")
    if path.exists() and not force:
        raise HavSimError(f"{what}: {path} exists; use --force to overwrite")
    if path.parent.exists() and not path.parent.is_dir():
        raise HavSimError(f"{what}: {path.parent} is a file, not a folder")
    return path


class OutputLock:
    """An exclusive, non-blocking lock on one output path, for as long as it is written."""

    def __init__(self, path: str | Path, what: str = "output"):
        self.path = Path(path)
        self.lock_path = self.path.parent / f".{self.path.name}.lock"
        self.what = what
        self._fd: int | None = None

    def acquire(self) -> OutputLock:
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise HavSimError(f"{self.what}: cannot create the folder {self.path.parent}: {exc.strerror}") from None
        while True:
            fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                holder = os.read(fd, 32).decode(errors="replace").strip() or "unknown"
                os.close(fd)
                if exc.errno not in (errno.EAGAIN, errno.EACCES):
                    raise
                raise HavSimError(
                    f"{self.what}: {self.path} is being written by another hav-sim process "
                    f"(pid {holder}); wait for it to finish or choose another output"
                ) from None
            # The holder before us may have removed the lock file after we opened it:
            # then our lock is on a file nobody else sees; take the one on disk instead.
            try:
                if os.fstat(fd).st_ino == os.stat(self.lock_path).st_ino:
                    break
            except FileNotFoundError:
                pass
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is None:
            return
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.lock_path)  # while still locked, so no one else holds this inode
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> OutputLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def temporary(path: Path) -> Path:
    """The temporary name of ``path`` while it is written: same folder, so the rename is atomic."""
    return path.parent / f".{path.name}.{os.getpid()}.tmp"


def commit(tmp: Path, path: Path, force: bool, what: str = "output") -> None:
    """Move a finished ``tmp`` onto ``path``; without ``force``, never over an existing file."""
    if force:
        os.replace(tmp, path)
        return
    try:
        os.link(tmp, path)  # fails if path exists, atomically
    except FileExistsError:
        os.unlink(tmp)
        raise HavSimError(f"{what}: {path} exists; use --force to overwrite") from None
    except OSError:
        if path.exists():  # a file system without hard links: check, then rename
            os.unlink(tmp)
            raise HavSimError(f"{what}: {path} exists; use --force to overwrite") from None
        os.replace(tmp, path)
        return
    os.unlink(tmp)


@contextlib.contextmanager
def atomic(path: str | Path, force: bool, what: str = "output"):
    """Yield a temporary path to write; on success it replaces ``path``, on failure it is removed."""
    path = check_target(path, force, what)
    with OutputLock(path, what):
        tmp = temporary(path)
        try:
            yield tmp
            commit(tmp, path, force, what)
        finally:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)


def write_text(path: str | Path, text: str, force: bool, what: str = "output") -> Path:
    """Write a text file atomically (UTF-8)."""
    with atomic(path, force, what) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def existing_outputs(folder: Path, names: tuple[str, ...]) -> list[str]:
    """Which of ``names`` already exist in ``folder``."""
    return [n for n in names if (folder / n).exists()]
