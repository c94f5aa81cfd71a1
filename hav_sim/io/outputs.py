"""Safe outputs: an exclusive lock per output, atomic replacement, no overwrite without force.

A file is written under a temporary name in its own folder and renamed onto its final
name only when it is complete, so ``--force`` never destroys a good file before the new
one exists, and a reader never sees half a file. While it is written, a lock file
``.<name>.lock`` next to it (``flock``, released by the kernel if the process dies)
keeps a second hav-sim process from writing the same output.

No write lands on a name the run did not create, and a failure leaves nothing behind:

* Before any work, :func:`check_target` creates and removes a probe file where the
  output goes, so a read-only or virtual file system (``/proc``, ``/sys``) or a folder
  without write permission is refused at once. A dangling symbolic link is refused too
  (writing through a link would land on a name elsewhere).
* The lock file is opened without following links and only if it is empty or holds a
  pid (a lock of an earlier run); a folder or another file under its name is refused.
* Temporary names carry the writer's pid, ``.<name>.<pid>.tmp``. A run killed with
  ``kill -9`` cannot remove its own; the next writer of the same output, holding the
  lock, removes those whose process is gone (:func:`remove_stale`).
* Any OSError while writing (a full disk, an I/O error) becomes one line,
  ``<field>: cannot write <path>: <reason>`` (:class:`OutputError`), and the temporary
  file, the lock and the folders this run created are removed.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import shutil
import stat
from collections.abc import Callable, Iterable
from pathlib import Path

from hav_sim.errors import HavSimError
from hav_sim.validate import output_path


class OutputError(HavSimError):
    """An output that cannot be written (a read-only or full file system, something in the way)."""


def reason(exc: OSError) -> str:
    """An OSError in words: its strerror, without the errno and repr Python prints.

    Parameters
    ----------
    exc : OSError
        The error.

    Returns
    -------
    str
        E.g. ``"No space left on device"``.

    Examples
    --------
    >>> import errno
    >>> reason(OSError(errno.ENOSPC, "No space left on device"))
    'No space left on device'
    """
    if exc.strerror:
        return exc.strerror
    if exc.errno:
        return os.strerror(exc.errno)
    return str(exc) or type(exc).__name__


def cannot_write(what: str, path: str | Path, why: OSError | str) -> OutputError:
    """The one-line error ``<what>: cannot write <path>: <reason>``.

    Parameters
    ----------
    what : str
        The option or field the output came from, e.g. ``"output"`` or ``"--report"``.
    path : str or Path
        The output.
    why : OSError or str
        The cause, as an error (put in words by :func:`reason`) or in words.

    Returns
    -------
    OutputError
        The error, to raise.

    Examples
    --------
    >>> str(cannot_write("output", "a.mcap", "disk full"))
    'output: cannot write a.mcap: disk full'
    """
    return OutputError(f"{what}: cannot write {path}: {why if isinstance(why, str) else reason(why)}")


def check_target(path: str | Path, force: bool, what: str = "output", folder: bool = False) -> Path:
    """Refuse, before any work, an output that exists (without ``force``), has the wrong kind,
    is a dangling link, or lies where no file can be created.

    Parameters
    ----------
    path : str or Path
        The output file (or folder, with ``folder``).
    force : bool
        Whether an existing file may be replaced.
    what : str
        The option or field the output came from, for the error.
    folder : bool
        Whether the output is a folder (new or existing) rather than a file.

    Returns
    -------
    Path
        The checked path.

    Raises
    ------
    HavSimError
        One line naming ``what`` and the path (:class:`OutputError` where no file can be
        created there).
    """
    path = output_path(what, path)
    if path.is_symlink() and not path.exists():
        raise HavSimError(
            f"{what}: {path} is a symbolic link to {os.readlink(path)}, which does not exist "
            "(allowed: a new name, or an existing file with --force); remove the link or choose another name"
        )
    if folder:
        if path.exists() and not path.is_dir():
            raise HavSimError(f"{what}: {path} is a file (allowed: a folder, new or existing)")
        probe(path, what, path)
        return path
    if path.is_dir():
        raise HavSimError(f"{what}: {path} is a folder (allowed: a file name)")
    if path.exists() and not force:
        raise HavSimError(f"{what}: {path} exists; use --force to overwrite")
    if path.parent.exists() and not path.parent.is_dir():
        raise HavSimError(f"{what}: {path.parent} is a file, not a folder")
    probe(path, what, path.parent)
    return path


def probe(path: Path, what: str, folder: Path) -> None:
    """Create and remove a file in ``folder`` (or its nearest existing parent), or refuse ``path``.

    A read-only file system, ``/proc`` or ``/sys`` refuse new files even to root, for whom
    permission bits (and ``os.access``) say nothing: only trying tells, and it costs a
    file creation, not the minutes of work before the output is written.

    Parameters
    ----------
    path : Path
        The output, named in the error.
    what : str
        The option or field the output came from, for the error.
    folder : Path
        Where the output's first new name will be created.

    Raises
    ------
    OutputError
        If no file can be created there.
    """
    while not folder.is_dir() and folder != folder.parent:
        folder = folder.parent  # the first new name (a folder or the file) is made here
    name = folder / f".hav-sim-probe.{os.getpid()}.tmp"
    try:
        os.close(os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600))
    except FileExistsError:  # left by a killed process that had our pid: the folder takes files
        with contextlib.suppress(OSError):
            os.unlink(name)
        return
    except OSError as exc:
        why = reason(exc)
        if exc.errno == errno.ENOENT:  # the folder is there, yet "no such file": a virtual file system
            why = f"{folder} does not accept new files ({why})"
        raise cannot_write(what, path, why) from None
    os.unlink(name)


class OutputLock:
    """An exclusive, non-blocking lock on one output path, for as long as it is written.

    Parameters
    ----------
    path : str or Path
        The output; the lock file is ``.<name>.lock`` beside it.
    what : str
        The option or field the output came from, for the errors.

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> with OutputLock(folder / "a.txt") as lock:
    ...     lock.lock_path.name
    '.a.txt.lock'
    >>> (folder / ".a.txt.lock").exists()
    False
    """

    def __init__(self, path: str | Path, what: str = "output"):
        self.path = Path(path)
        self.lock_path = self.path.parent / f".{self.path.name}.lock"
        self.what = what
        self._fd: int | None = None
        self._made: list[Path] = []  # folders acquire() created

    def acquire(self) -> OutputLock:
        """Create the folder, take the lock and remove what dead writers of this output left.

        Returns
        -------
        OutputLock
            The lock itself, held.

        Raises
        ------
        HavSimError
            If another process holds the lock, or the folder or lock file cannot be made.
        """
        self._made = _make_folder(self.path.parent, self.what, self.path)
        try:
            self._fd = self._lock()
        except BaseException:
            _remove_folders(self._made)
            raise
        remove_stale(self.path)
        return self

    def _lock(self) -> int:
        """The locked lock file's descriptor, holding our pid."""
        while True:
            fd = self._open_lock_file()
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                holder = os.read(fd, 32).decode(errors="replace").strip() or "unknown"
                os.close(fd)
                if exc.errno not in (errno.EAGAIN, errno.EACCES):
                    raise self._error(f"cannot lock {self.lock_path}: {reason(exc)}") from None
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
        try:
            self._check_ours(fd)
            os.ftruncate(fd, 0)
            os.write(fd, str(os.getpid()).encode())
        except BaseException as exc:
            os.close(fd)
            if isinstance(exc, OSError):  # e.g. a full disk: the lock file is ours to remove
                with contextlib.suppress(OSError):
                    os.unlink(self.lock_path)
                raise self._error(f"cannot write its lock file {self.lock_path}: {reason(exc)}") from None
            raise
        return fd

    def _open_lock_file(self) -> int:
        """Open or create the lock file, never through a symbolic link."""
        try:
            return os.open(self.lock_path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        except OSError as exc:
            kind = {errno.EISDIR: "a folder", errno.ELOOP: "a symbolic link"}.get(exc.errno)
            if kind:
                raise self._error(f"its lock file {self.lock_path} is {kind}; remove it") from None
            raise self._error(f"cannot create its lock file {self.lock_path}: {reason(exc)}") from None

    def _check_ours(self, fd: int) -> None:
        """Refuse a lock file that is not one: a user's file under that name is never truncated."""
        info = os.fstat(fd)
        text = os.pread(fd, 64, 0) if stat.S_ISREG(info.st_mode) else b"?"
        if text and not (text.isdigit() and len(text) < 16):
            raise self._error(
                f"{self.lock_path} is not a hav-sim lock file (it holds other data); "
                "move it away or choose another name"
            )

    def _error(self, why: str) -> OutputError:
        """The one-line error of this output."""
        return cannot_write(self.what, self.path, why)

    def release(self, failed: bool = False) -> None:
        """Unlock; after a failure, also remove the folders :meth:`acquire` created, if empty.

        Parameters
        ----------
        failed : bool
            Whether the output failed (then its new folders go too). Releasing a lock
            that is not held does nothing.
        """
        if self._fd is None:
            return
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.lock_path)  # while still locked, so no one else holds this inode
        os.close(self._fd)
        self._fd = None
        if failed:
            _remove_folders(self._made)

    def __enter__(self) -> OutputLock:
        """Take the lock (:meth:`acquire`).

        Returns
        -------
        OutputLock
            The lock itself, held.
        """
        return self.acquire()

    def __exit__(self, exc_type, *exc) -> None:
        """Release the lock; on an exception, as failed.

        Parameters
        ----------
        exc_type : type or None
            The exception leaving the ``with`` block, if any.
        *exc
            Its value and traceback.
        """
        self.release(failed=exc_type is not None)


def _make_folder(folder: Path, what: str, path: Path) -> list[Path]:
    """Create ``folder`` and its parents; the ones made, deepest first (to remove after a failure)."""
    missing, f = [], folder
    while not os.path.lexists(f) and f != f.parent:
        missing.append(f)
        f = f.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        _remove_folders(missing)
        raise cannot_write(what, path, f"cannot create the folder {folder}: {reason(exc)}") from None
    return missing


def _remove_folders(folders: list[Path]) -> None:
    """Remove ``folders`` (deepest first) where empty: a failed output leaves no trace."""
    for f in folders:
        try:
            f.rmdir()
        except OSError:
            return  # not empty (another writer uses it) or gone: leave it and its parents


def _alive(pid: int) -> bool:
    """Whether a process ``pid`` exists (one we may not signal exists too)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


def remove_stale(path: Path) -> list[Path]:
    """Remove the temporary files and folders of ``path`` whose writer process is gone.

    Call with the output's lock held, so no live writer of ``path`` can be using one. A
    name of our own pid is stale too (a dead process that had our pid): ours is made only
    after this. One whose pid is alive is kept, to be safe: a reused pid, or a writer in
    another pid namespace sharing the folder, costs a file left over, never a lost one.

    Parameters
    ----------
    path : Path
        The output whose temporary names are looked for.

    Returns
    -------
    list of Path
        What was removed.
    """
    prefix, removed = f".{path.name}.", []
    with contextlib.suppress(OSError), os.scandir(path.parent) as entries:
        for entry in entries:
            pid = entry.name[len(prefix) : -len(".tmp")]
            if not (entry.name.startswith(prefix) and entry.name.endswith(".tmp") and pid.isascii() and pid.isdigit()):
                continue
            if int(pid) != os.getpid() and _alive(int(pid)):
                continue
            with contextlib.suppress(OSError):
                if entry.is_dir(follow_symlinks=False):
                    shutil.rmtree(entry.path)
                else:
                    os.unlink(entry.path)
                removed.append(Path(entry.path))
    return removed


def temporary(path: Path) -> Path:
    """The temporary name of ``path`` while it is written: same folder, so the rename is atomic.

    Parameters
    ----------
    path : Path
        The output.

    Returns
    -------
    Path
        ``.<name>.<pid>.tmp`` beside it.
    """
    return path.parent / f".{path.name}.{os.getpid()}.tmp"


def commit(tmp: Path, path: Path, force: bool, what: str = "output") -> None:
    """Move a finished ``tmp`` onto ``path``; without ``force``, never over an existing file.

    Parameters
    ----------
    tmp : Path
        The finished file, in the same folder.
    path : Path
        Its final name.
    force : bool
        Whether an existing file may be replaced.
    what : str
        The option or field the output came from, for the error.

    Raises
    ------
    HavSimError
        Without ``force``, if ``path`` exists (``tmp`` is removed).
    OSError
        If the file system refuses the rename.
    """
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


def claim(tmp: Path, names: Iterable[Path]) -> Path:
    """Move ``tmp`` onto the first of ``names`` that does not exist (as a file, folder or link).

    A hard link claims a name atomically and never replaces anything, so a file that
    appears under a name meanwhile is not overwritten either.

    Parameters
    ----------
    tmp : Path
        The finished file.
    names : iterable of Path
        The names to try, in order, in the same file system.

    Returns
    -------
    Path
        The name claimed.

    Raises
    ------
    OSError
        If every name is taken, or the file system refuses.
    """
    for name in names:
        try:
            os.link(tmp, name)
        except FileExistsError:
            continue
        except OSError:
            if os.path.lexists(name):  # a file system without hard links: check, then rename
                continue
            os.replace(tmp, name)
            return name
        os.unlink(tmp)
        return name
    raise FileExistsError(errno.EEXIST, "every free name is taken")


@contextlib.contextmanager
def atomic(path: str | Path, force: bool, what: str = "output"):
    """Yield a temporary path to write; on success it replaces ``path``, on failure it is removed.

    Parameters
    ----------
    path : str or Path
        The output.
    force : bool
        Whether an existing file may be replaced.
    what : str
        The option or field the output came from, for the errors.

    Yields
    ------
    Path
        The temporary file to write, in the output's folder.

    Raises
    ------
    HavSimError
        If the output is refused (:func:`check_target`), is locked by another process,
        or exists without ``force`` when it is committed.
    OutputError
        If writing fails (a full disk, an I/O error): one line; the temporary file and
        the lock are gone.
    """
    path = check_target(path, force, what)
    lock = OutputLock(path, what).acquire()
    tmp, failed = temporary(path), True
    try:
        yield tmp
        commit(tmp, path, force, what)
        failed = False
    except OSError as exc:
        raise cannot_write(what, path, exc) from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        lock.release(failed)


def publish(folder: Path, write: Callable[[Path], object], what: str = "--report") -> None:
    """Run ``write(tmp)`` into a hidden folder inside ``folder``, then move each file in.

    Each file replaces its old version by one rename, so a failure part-way leaves the
    previous report's files whole, and a second writer of the same folder is refused.
    The hidden folder is ``.report.<pid>.tmp``: a killed run's is removed by the next.

    Parameters
    ----------
    folder : Path
        The report folder (it exists).
    write : callable
        ``write(tmp)`` writes the report's files into the folder ``tmp``.
    what : str
        The option the folder came from, for the errors.

    Raises
    ------
    HavSimError
        If another process is writing a report into ``folder``.
    OutputError
        If a file cannot be written or moved in; the hidden folder is removed.
    """
    with OutputLock(folder / "report", what):
        tmp = temporary(folder / "report")
        try:
            tmp.mkdir()
            write(tmp)
            for f in sorted(tmp.iterdir()):
                os.replace(f, folder / f.name)
        except OSError as exc:
            raise cannot_write(what, folder, exc) from None
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


def write_text(path: str | Path, text: str, force: bool, what: str = "output") -> Path:
    """Write a text file atomically (UTF-8).

    Parameters
    ----------
    path : str or Path
        The output.
    text : str
        Its contents.
    force : bool
        Whether an existing file may be replaced.
    what : str
        The option or field the output came from, for the errors.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    HavSimError
        If the output is refused (:func:`check_target`) or locked by another process.
    OutputError
        If it cannot be written.
    """
    with atomic(path, force, what) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def existing_outputs(folder: Path, names: tuple[str, ...]) -> list[str]:
    """Which of ``names`` already exist in ``folder``.

    Parameters
    ----------
    folder : Path
        Where to look.
    names : tuple of str
        File names.

    Returns
    -------
    list of str
        The names that exist, in the order given.
    """
    return [n for n in names if (folder / n).exists()]
