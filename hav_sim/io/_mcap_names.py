"""Where a log ends up: the incomplete names of an output, and where its last writer left it."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

__all__ = ["FINAL_PATHS", "MAX_INCOMPLETE_NAMES", "final_path", "incomplete_names", "partial_path"]

FINAL_PATHS: dict[Path, Path] = {}  # requested output -> where its last writer left the file


#: How many incomplete names of one output are tried (``.incomplete``, ``.incomplete-2``, ...).
MAX_INCOMPLETE_NAMES = 1000


def partial_path(path: str | Path, number: int = 1) -> Path:
    """An incomplete log's name when ``path`` is taken.

    Parameters
    ----------
    path : str or Path
        The requested output.
    number : int
        Which of the incomplete names: 1 for ``<stem>.incomplete<suffix>``, then
        ``.incomplete-2``, ...

    Returns
    -------
    Path
        Beside ``path``.

    Examples
    --------
    >>> partial_path("out/run.mcap").as_posix()
    'out/run.incomplete.mcap'
    >>> partial_path("out/run.mcap", 2).name
    'run.incomplete-2.mcap'
    """
    path = Path(path)
    tail = "" if number == 1 else f"-{number}"
    return path.with_name(f"{path.stem}.incomplete{tail}{path.suffix}")


def incomplete_names(path: Path) -> Iterable[Path]:
    """Where an incomplete log may go, in order: ``path`` itself if free, then its partial names."""
    yield path
    for number in range(1, MAX_INCOMPLETE_NAMES + 1):
        yield partial_path(path, number)


def final_path(path: str | Path) -> Path:
    """Where the last LogWriter of ``path`` in this process left its file.

    Parameters
    ----------
    path : str or Path
        The output the writer was given.

    Returns
    -------
    Path
        ``path`` itself, or the incomplete name its log went to; ``path`` if no writer
        of it has closed.
    """
    return FINAL_PATHS.get(Path(path), Path(path))
