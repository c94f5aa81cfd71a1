"""Validation of user-given values, with one wording for every message.

Each check raises :class:`hav_sim.errors.HavSimError` with one line,
``"<name>: got <value> (allowed: <what>)"``, and returns the value converted.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hav_sim.errors import HavSimError


def show(value: Any) -> str:
    """A short one-line rendering of a bad value (numpy reprs span lines)."""
    text = " ".join(repr(value).split())
    return text if len(text) <= 60 else text[:57] + "..."


def is_real(value: Any) -> bool:
    """Whether ``value`` is a real number (int or float, numpy's included, not bool)."""
    # bool is an int subclass, but True m/s^2 is a typo, not a number
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def finite(name: str, value: Any, allowed: str = "a finite number") -> float:
    """``value`` as a float; ``allowed`` says what the message offers instead."""
    if not is_real(value) or not math.isfinite(float(value)):
        raise HavSimError(f"{name}: got {show(value)} (allowed: {allowed})")
    return float(value)


def positive(name: str, value: Any, unit: str = "") -> float:
    """A finite number > 0 (``unit`` completes the message)."""
    allowed = f"a finite number > 0{' ' + unit if unit else ''}"
    x = finite(name, value, allowed)
    if x <= 0:
        raise HavSimError(f"{name}: got {show(value)} (allowed: {allowed})")
    return x


def nonnegative(name: str, value: Any, unit: str = "") -> float:
    """A finite number >= 0 (``unit`` completes the message)."""
    allowed = f"a finite number >= 0{' ' + unit if unit else ''}"
    x = finite(name, value, allowed)
    if x < 0:
        raise HavSimError(f"{name}: got {show(value)} (allowed: {allowed})")
    return x


def count(name: str, value: Any, minimum: int) -> int:
    """An integer >= ``minimum`` (a bool is refused)."""
    if not isinstance(value, (int, np.integer)) or isinstance(value, (bool, np.bool_)) or value < minimum:
        raise HavSimError(f"{name}: got {show(value)} (allowed: an integer >= {minimum})")
    return int(value)


def seed(value: Any) -> int:
    """A random seed: an integer >= 0."""
    return count("seed", value, 0)
