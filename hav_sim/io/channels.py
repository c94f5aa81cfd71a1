"""The one channel type: what a logged signal is called, its SI unit and its meaning."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Channel:
    """One sensor channel.

    Parameters
    ----------
    name : str
        snake_case, unique over all groups of a log (it is the protobuf field name).
    unit : str
        SI unit, e.g. ``"m/s^2"``, ``"N"``, ``"W"``.
    description : str
        Free text, kept in the channel metadata.
    """

    name: str
    unit: str
    description: str = ""
