"""What a sweep case reads: the content (SHA-256) of every file behind it that hav-sim does not
ship, which its identity (:func:`hav_sim.studies.sweep.case_identity`) covers.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from hav_sim import scenario as scenario_mod
from hav_sim import validate
from hav_sim.errors import HavSimError
from hav_sim.model import registry

#: Files of one model (an MJCF, its includes and assets) whose content a case identity covers.
MAX_MODEL_FILES = 1000
_CHUNK = 2**20


def case_files(scn: scenario_mod.Scenario, cache: dict | None = None) -> dict[str, str]:
    """The content (SHA-256) of every file a case reads that hav-sim does not ship.

    By role: ``model.hand_arm`` and ``tool.model`` (a user MJCF with its ``<include>``
    files, recursively, the other files its elements name, and its ``params/`` folder),
    ``model.params``, ``tool.params``, and each ``[excitation]`` value naming a file (a
    ``record``'s ``path``, a PSD file). Shipped models are covered by the hav-sim
    version. ``cache`` (a dict) saves re-reading a file many cases share.

    Parameters
    ----------
    scn : Scenario
        The case's scenario (:func:`hav_sim.studies.sweep.scenario_for`).
    cache : dict, optional
        Digests already computed, shared between cases; filled in.

    Returns
    -------
    dict
        Role (``model.hand_arm``, ``tool.params``, ``excitation.path``, ...) -> SHA-256, or
        ``"missing"`` / ``"not a file"`` / ``"unreadable: ..."`` for a file that cannot be read.
    """
    cache = {} if cache is None else cache
    mc, files = scn.model, {}
    if mc.hand_arm is not None and mc.hand_arm not in registry.HAND_ARM_MODELS:
        files["model.hand_arm"] = _model_digest(Path(mc.hand_arm), cache)
    if mc.params:
        files["model.params"] = _params_digest(Path(mc.params), cache)
    if scn.tool is not None:
        if scn.tool.model not in registry.TOOL_MODELS:
            files["tool.model"] = _model_digest(Path(scn.tool.model), cache)
        if scn.tool.params:
            files["tool.params"] = _params_digest(Path(scn.tool.params), cache)
    folder = scn.path.parent if scn.path is not None else Path.cwd()
    for key, value in sorted(scn.excitation.items()):
        if key != "type" and isinstance(value, str) and value:
            path = Path(value) if Path(value).is_absolute() else folder / value
            if path.is_file():
                files[f"excitation.{key}"] = _file_digest(path, cache)
    return files


def _file_digest(path: Path, cache: dict) -> str:
    """SHA-256 of a regular file's content ("missing" if there is none), read in chunks."""
    try:
        info = path.stat()
    except OSError:
        return "missing"
    if not path.is_file():
        return "not a file"
    key = (str(path.resolve()), info.st_size, info.st_mtime_ns, info.st_ino)
    if key not in cache:
        h = hashlib.sha256()
        try:
            with open(path, "rb") as f:
                while chunk := f.read(_CHUNK):
                    h.update(chunk)
            cache[key] = h.hexdigest()
        except OSError as exc:
            cache[key] = f"unreadable: {exc.strerror}"
    return cache[key]


def _params_digest(path: Path, cache: dict) -> str:
    """One digest of a parameter file and the files it inherits from (``selection.inherits``)."""
    h, seen, here = hashlib.sha256(), set(), path.resolve()
    while here is not None and here not in seen and len(seen) < MAX_MODEL_FILES:
        seen.add(here)
        h.update(f"{here.name}\0{_file_digest(here, cache)}\n".encode())
        here = _inherited(here)
    return h.hexdigest()


def _inherited(path: Path) -> Path | None:
    """The file a parameter file inherits from, or None (also if it cannot be read)."""
    import tomllib

    try:
        selection = tomllib.loads(validate.read_text(path, "parameter file")).get("selection", {})
    except (HavSimError, ValueError):
        return None
    name = selection.get("inherits") if isinstance(selection, dict) else None
    return (path.parent / name).resolve() if isinstance(name, str) and name else None


def _model_digest(path: Path, cache: dict) -> str:
    """One digest of a model file, the files it names and its ``params/`` folder."""
    h = hashlib.sha256()
    for tag, file in _model_files(path):
        h.update(f"{tag}\0{_file_digest(file, cache)}\n".encode())
    folder = registry.params_dir(path)
    for file in sorted(folder.glob("*.toml"))[:MAX_MODEL_FILES] if folder.is_dir() else []:
        h.update(f"params/{file.name}\0{_params_digest(file, cache)}\n".encode())
    return h.hexdigest()


def _model_files(main: Path) -> list[tuple[str, Path]]:
    """(tag, path) of an MJCF and of every file its ``file`` attributes name, includes recursively.

    A name is looked up where MuJoCo may resolve it (the including file's folder, the main
    file's folder, the compiler's assetdir, meshdir, texturedir, and the working folder, as
    the model is compiled from its text): each existing candidate counts, so whichever
    MuJoCo reads is covered.
    """
    import xml.etree.ElementTree as ET

    out, seen, todo = [("", main)], {main.resolve()}, [main]
    dirs: list[Path] = []
    while todo and len(out) < MAX_MODEL_FILES:
        current = todo.pop(0)
        try:
            root = ET.parse(current).getroot()
        except (ET.ParseError, OSError, ValueError):
            continue  # hashed as bytes; MuJoCo will report what is wrong with it
        if current == main:
            compiler = root.find("compiler")
            extra = [compiler.get(a) for a in ("assetdir", "meshdir", "texturedir")] if compiler is not None else []
            dirs = [main.parent / d for d in extra if d]
        for el in root.iter():
            name = el.get("file")
            if not name:
                continue
            for k, folder in enumerate(dict.fromkeys([current.parent, main.parent, *dirs, Path.cwd()])):
                file = (folder / name).resolve()
                if file.is_file() and file not in seen:
                    seen.add(file)
                    out.append((f"{el.tag}:{name}:{k}", file))
                    if el.tag == "include":
                        todo.append(file)
    return out
