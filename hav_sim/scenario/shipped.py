"""The shipped example scenarios: where they are, their names, and a name as a file.

``scenarios/`` is the top-level folder of the checkout; an installed wheel carries it as the
package data ``hav_sim/scenarios`` (pyproject ``[tool.setuptools.package-dir]``), the way the
models travel as ``hav_sim/models_mjcf``. ``hav-sim run shaker_bent_arm`` and
``hav_sim.run("shaker_bent_arm")`` find a scenario here by its name; ``hav-sim examples``
lists and copies them.
"""

from __future__ import annotations

import os
import shutil
import tomllib
from importlib import resources
from pathlib import Path

from hav_sim import validate
from hav_sim.errors import HavSimError

__all__ = ["folder", "names", "find", "resolve", "describe", "referenced_files", "copy"]


def folder() -> Path:
    """The folder of the shipped scenarios: the installed package's copy, else the checkout's.

    Returns
    -------
    Path
        ``hav_sim/scenarios`` of an installed wheel, or ``scenarios/`` of the checkout.
    """
    packaged = resources.files("hav_sim") / "scenarios"
    # the scenarios name files beside them (a sweep its base scenario): only a folder on disk will do
    if isinstance(packaged, Path) and packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parents[2] / "scenarios"


def names() -> list[str]:
    """The names of the shipped scenarios (their file names without ``.toml``), sorted.

    Returns
    -------
    list of str
        E.g. ``["chipping_hammer_coupled_high_speed_118N", ..., "shaker_bent_arm", ...]``.

    Examples
    --------
    >>> "shaker_bent_arm" in names()
    True
    """
    return sorted(p.stem for p in folder().glob("*.toml"))


def find(name: str) -> Path:
    """The file of a shipped scenario.

    Parameters
    ----------
    name : str
        A shipped scenario's name, e.g. ``"shaker_bent_arm"`` (``.toml`` may be added).

    Returns
    -------
    Path
        The scenario file.

    Raises
    ------
    HavSimError
        If no shipped scenario has that name; the message lists them.

    Examples
    --------
    >>> find("shaker_bent_arm").name
    'shaker_bent_arm.toml'
    >>> find("no_such")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    hav_sim.errors.HavSimError: scenario: 'no_such' is neither a file nor a shipped scenario; ...
    """
    stem = name[: -len(".toml")] if name.endswith(".toml") else name
    path = folder() / f"{stem}.toml"
    if stem and "/" not in stem and os.sep not in stem and path.is_file():
        return path
    raise HavSimError(
        f"scenario: {name!r} is neither a file nor a shipped scenario; shipped: {', '.join(names())} "
        "(hav-sim examples lists them)"
    )


def resolve(scenario: str | os.PathLike) -> Path:
    """A scenario argument as a file: an existing file as it is, a bare name as the shipped scenario.

    Parameters
    ----------
    scenario : str or path-like
        A scenario file, or the name of a shipped scenario: no folder, no ``.toml``.

    Returns
    -------
    Path
        The file to load.

    Raises
    ------
    HavSimError
        If a bare name is neither an existing file nor a shipped scenario. A path or a
        ``.toml`` name that does not exist is returned as it is: loading it then says so.

    Examples
    --------
    >>> resolve("shaker_bent_arm") == find("shaker_bent_arm")
    True
    >>> str(resolve("my/own.toml"))
    'my/own.toml'
    """
    path = validate.path_argument("scenario", scenario)
    text = str(scenario)
    bare = path.name == text and path.suffix.lower() != ".toml"
    if path.exists() or not bare:
        return path
    return find(text)


def describe(path: Path) -> str:
    """One line about a shipped scenario: its ``description``, else its first comment line.

    Parameters
    ----------
    path : Path
        A scenario (or sweep) file.

    Returns
    -------
    str
        The line, without the comment sign; empty when the file has neither.
    """
    text = path.read_text(encoding="utf-8")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        doc = {}
    if isinstance(doc.get("description"), str) and doc["description"].strip():
        return doc["description"].strip()
    for line in text.splitlines():
        if line.startswith("#") and line.lstrip("#").strip():
            return line.lstrip("#").strip()
    return ""


def referenced_files(path: Path) -> list[Path]:
    """Files beside a scenario that it names by a relative path (a sweep's base scenario, a record).

    Parameters
    ----------
    path : Path
        A scenario or sweep file.

    Returns
    -------
    list of Path
        Existing files in the scenario's folder or below that a string value of the file
        names relative to it, in the order found (each once).
    """
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError:
        return []
    found: list[Path] = []

    def walk(value) -> None:
        if isinstance(value, dict):
            for v in value.values():
                walk(v)
        elif isinstance(value, list):
            for v in value:
                walk(v)
        elif isinstance(value, str) and value and not Path(value).is_absolute() and ".." not in Path(value).parts:
            candidate = path.parent / value
            if candidate.is_file() and candidate != path and candidate not in found:
                found.append(candidate)

    walk(doc)
    return found


def copy(target: str | os.PathLike, force: bool = False) -> list[Path]:
    """Copy every shipped scenario, and the files they name, into a folder.

    Parameters
    ----------
    target : str or path-like
        The folder; it is created.
    force : bool
        Overwrite files of the same name; without it an existing file is refused before
        anything is copied.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    HavSimError
        If a file to be written exists and ``force`` is False (the message names it), or
        ``target`` is an existing file.
    """
    out = validate.output_path("--copy", target)
    force = validate.flag("force", force)
    if out.exists() and not out.is_dir():
        raise HavSimError(f"--copy: {out} is a file, not a folder")
    source = folder()
    files: list[Path] = []
    for p in sorted(source.glob("*.toml")):
        for f in [p, *referenced_files(p)]:
            if f not in files:
                files.append(f)
    targets = [out / f.relative_to(source) for f in files]
    existing = [t for t in targets if t.exists()]
    if existing and not force:
        raise HavSimError(
            f"--copy: {existing[0]} exists ({len(existing)} of the {len(targets)} files do); use --force to overwrite"
        )
    for f, t in zip(files, targets):
        t.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(f, t)
    return targets
