"""The on-disk cache of compiled tool kernels, which heals itself.

numba compiles the kernel (a few seconds) and caches the machine code next to the source
file it compiled, so each MuJoCo build's kernel is a Python file in a cache folder named
by a hash of its text and the MuJoCo version. A cache on disk can be damaged (a disk
filled mid-write, a crash, a hand edit) and must never decide a result, so every load:

- compares the file's text with the text it must hold and rewrites it if they differ (an
  edited offset is gone before import);
- compares numba's cache files with the digests recorded after the last good load, and
  drops them if any differs, so numba recompiles rather than unpickling damaged bytes;
- on any error while importing, drops every cached file of that kernel, rewrites the
  source and imports once more.

All of it runs under an exclusive lock per kernel, since a sweep's workers start together.
A folder that cannot be written (read-only, a file in its place) gives way to a private
per-user folder in the temporary directory (mode 0700, owned by this user, else refused),
and that to a private folder for this process alone, with one warning line.
"""

from __future__ import annotations

import atexit
import contextlib
import fcntl
import hashlib
import importlib.util
import json
import os
import shutil
import stat
import sys
import tempfile
import warnings
from functools import lru_cache
from pathlib import Path

from hav_sim.errors import HavSimWarning

#: Environment variable naming the cache root (else ``$XDG_CACHE_HOME``, else ``~/.cache``).
CACHE_ENV = "HAV_SIM_CACHE"


def load(text: str, version: str):
    """Import the kernel whose source is ``text``, compiled for MuJoCo ``version``, from the cache.

    Parameters
    ----------
    text : str
        The kernel's complete source (the template with this build's offsets).
    version : str
        The MuJoCo version it is compiled for; part of the key, as numba's machine code
        calls into nothing of MuJoCo's but is specific to the offsets in ``text``.

    Returns
    -------
    module
        The imported kernel module.
    """
    name = "hav_sim_kernel_" + hashlib.sha256(f"{version}\n{text}".encode()).hexdigest()[:16]
    folder = folder_in_use()
    with _locked(folder / f"{name}.lock"):
        path = folder / f"{name}.py"
        if not _holds(path, text):
            _drop(folder, name)
            _write(path, text.encode())
        if _digests(folder, name) != _recorded(folder, name):
            _drop(folder, name, keep_source=True)
        try:
            module = _import(path, name)
        except Exception:
            _drop(folder, name)
            _write(path, text.encode())
            module = _import(path, name)
        _write(_manifest(folder, name), json.dumps(_digests(folder, name), sort_keys=True).encode())
    return module


@lru_cache(maxsize=1)
def folder_in_use() -> Path:
    """The first usable cache folder: the user's, a private per-user one, or one for this process.

    Returns
    -------
    pathlib.Path
        A folder this process can write, that no other user can write.
    """
    root = os.environ.get(CACHE_ENV) or os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    user = Path(root) / "hav-sim" / "kernels"
    reason = _unusable(user, private=False)
    if reason is None:
        return user
    shared = Path(tempfile.gettempdir()) / f"hav-sim-kernels-{os.getuid()}"
    fallback_reason = _unusable(shared, private=True)
    if fallback_reason is None:
        chosen = shared
    else:
        chosen = Path(tempfile.mkdtemp(prefix="hav-sim-kernels-"))
        atexit.register(shutil.rmtree, chosen, True)
        reason = f"{reason}; {shared}: {fallback_reason}"
    warnings.warn(f"kernel cache {user} is not usable ({reason}); compiling into {chosen}", HavSimWarning, stacklevel=2)
    return chosen


def _unusable(folder: Path, private: bool) -> str | None:
    """Why ``folder`` cannot hold kernels, or None; ``private`` folders must be this user's alone."""
    try:
        if private:
            with contextlib.suppress(FileExistsError):
                folder.mkdir(mode=0o700)
            info = folder.lstat()
            if not stat.S_ISDIR(info.st_mode) or info.st_uid != os.getuid() or info.st_mode & 0o077:
                return "not a folder of mode 0700 owned by this user"
        else:
            folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
        (folder / "__pycache__").mkdir(exist_ok=True)
    except OSError as exc:
        return exc.strerror or type(exc).__name__
    return None


@contextlib.contextmanager
def _locked(path: Path):
    with open(path, "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def _holds(path: Path, text: str) -> bool:
    try:
        return path.read_bytes() == text.encode()
    except OSError:
        return False


def _write(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _compiled(folder: Path, name: str) -> list[Path]:
    """Python's and numba's cache files of kernel ``name``."""
    return sorted((folder / "__pycache__").glob(f"{name}.*"))


def _manifest(folder: Path, name: str) -> Path:
    return folder / f"{name}.files"


def _digests(folder: Path, name: str) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in _compiled(folder, name)}


def _recorded(folder: Path, name: str) -> dict[str, str] | None:
    try:
        recorded = json.loads(_manifest(folder, name).read_bytes())
    except (OSError, ValueError):
        return None
    return recorded if isinstance(recorded, dict) else None


def _drop(folder: Path, name: str, keep_source: bool = False) -> None:
    doomed = [*_compiled(folder, name), _manifest(folder, name)]
    if not keep_source:
        doomed.append(folder / f"{name}.py")
    for path in doomed:
        path.unlink(missing_ok=True)


def _import(path: Path, name: str):
    sys.modules.pop(name, None)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    # numba warns, naming its internals, when it cannot read or write a cache file; the
    # digests above have already dropped damaged files, and a kernel that cannot be cached
    # is only slower to start.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            spec.loader.exec_module(module)
        except BaseException:
            sys.modules.pop(name, None)
            raise
    return module
