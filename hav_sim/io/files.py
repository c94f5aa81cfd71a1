"""Reading the project's TOML files (parameter sets, scenarios, sweeps) with one-line errors."""

from __future__ import annotations

import tomllib
from pathlib import Path

from hav_sim.errors import HavSimError
from hav_sim.validate import read_text


def read_toml(path: str | Path, what: str) -> tuple[dict, str]:
    """The parsed table and the text of a TOML file.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file is, for the error message (e.g. "scenario", "parameter file").

    Returns
    -------
    table : dict
        The parsed TOML.
    text : str
        The file's text, without a leading byte-order mark.

    Raises
    ------
    HavSimError
        If the file is missing or unreadable, too large, not UTF-8, or not valid TOML.
    """
    path = Path(path)
    text = without_bom(read_text(path, what))
    return parse_toml(text, path.name), text


def without_bom(text: str) -> str:
    """``text`` without a leading UTF-8 byte-order mark (Windows editors write one; TOML forbids it).

    Parameters
    ----------
    text : str
        Text as read from a file.

    Returns
    -------
    str
        The same text, less a leading ``\\ufeff``.

    Examples
    --------
    >>> without_bom("\\ufeffa = 1")
    'a = 1'
    """
    return text.removeprefix("\ufeff")


def parse_toml(text: str, where: str) -> dict:
    """Parse TOML text. A leading byte-order mark is ignored.

    Parameters
    ----------
    text : str
        TOML text.
    where : str
        What the text is (e.g. a file name), named in the error.

    Returns
    -------
    dict
        The parsed table.

    Raises
    ------
    HavSimError
        If the text is not valid TOML: one line, ``<where>: invalid TOML: ...``.

    Examples
    --------
    >>> parse_toml("[run]\\nduration_s = 2.0", "a.toml")
    {'run': {'duration_s': 2.0}}
    """
    try:
        return tomllib.loads(without_bom(text))
    except tomllib.TOMLDecodeError as exc:
        raise HavSimError(f"{where}: invalid TOML: {exc}") from None
