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
    what : str
        What the file is, for the error message (e.g. "scenario", "parameter file").

    Raises
    ------
    HavSimError
        If the file is missing or unreadable, too large, not UTF-8, or not valid TOML.
    """
    path = Path(path)
    text = without_bom(read_text(path, what))
    return parse_toml(text, path.name), text


def without_bom(text: str) -> str:
    """``text`` without a leading UTF-8 byte-order mark (Windows editors write one; TOML forbids it)."""
    return text.removeprefix("\ufeff")


def parse_toml(text: str, where: str) -> dict:
    """Parse TOML text; ``where`` names it in the one-line error. A leading BOM is ignored."""
    try:
        return tomllib.loads(without_bom(text))
    except tomllib.TOMLDecodeError as exc:
        raise HavSimError(f"{where}: invalid TOML: {exc}") from None
