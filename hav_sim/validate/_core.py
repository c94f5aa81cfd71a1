"""Numbers, names and files: the checks every other part of the validation layer builds on."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from hav_sim.errors import HavSimError

MAX_DURATION_S = 3600.0  # simulated time of one run
MIN_TIMESTEP_S = 1e-7
MAX_OUTPUT_RATE_HZ = 1e6
MAX_STEPS = 2_000_000_000  # integration steps of one run (duration / timestep)
#: Peak memory per output sample: the excitation and its derived signals are held at the
#: output rate for the whole run (about 16 float64 arrays).
BYTES_PER_OUTPUT_SAMPLE = 128
MAX_MEMORY_BYTES = 4 * 2**30
MAX_FRF_POINTS = 100_000
MAX_TEXT_FILE_BYTES = 8 * 2**20  # scenario, sweep, parameter and target text files
MAX_NAME_CHARS = 100
MAX_A_HV_M_S2 = 1e4
MIN_HANDLE_FN_HZ = 1.0
MAX_HANDLE_FN_HZ = 1e5
MAX_EXPOSURE_HOURS = 24.0

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+-]*")


def show(value: Any) -> str:
    """A short one-line rendering of a bad value (numpy reprs span lines).

    Parameters
    ----------
    value : Any
        The rejected value.

    Returns
    -------
    str
        Its ``repr`` on one line, cut to at most 60 characters (ending in ``...``).

    Examples
    --------
    >>> show(np.eye(2))
    'array([[1., 0.], [0., 1.]])'
    """
    text = " ".join(repr(value).split())
    return text if len(text) <= 60 else text[:57] + "..."


def is_real(value: Any) -> bool:
    """A real number, not a boolean (True m/s^2 is a typo, not a number).

    Parameters
    ----------
    value : Any
        The value to test.

    Returns
    -------
    bool
        True for a Python or numpy integer or float, False for a boolean and anything else.

    Examples
    --------
    >>> is_real(1.5), is_real(np.int64(2)), is_real(True), is_real("1")
    (True, True, False, False)
    """
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def fail(name: str, value: Any, allowed: str) -> HavSimError:
    """The one wording of a rejected value.

    Parameters
    ----------
    name : str
        The field, as the user wrote it (``simulation.duration_s``, ``--points``).
    value : Any
        The rejected value, rendered with :func:`show`.
    allowed : str
        What the field takes, in words.

    Returns
    -------
    HavSimError
        The error, for the caller to raise: ``"<name>: got <value> (allowed: <allowed>)"``.

    Examples
    --------
    >>> print(fail("grip_n", -5, "a finite number >= 0 N"))
    grip_n: got -5 (allowed: a finite number >= 0 N)
    """
    return HavSimError(f"{name}: got {show(value)} (allowed: {allowed})")


def finite(name: str, value: Any, allowed: str = "a finite number") -> float:
    """A finite real number, as a float.

    Parameters
    ----------
    name : str
        The field, for the error message.
    value : Any
        The value to check: an int or float (numpy's included), not a boolean.
    allowed : str, optional
        What the field takes, in words, for the error message.

    Returns
    -------
    float
        The value as a Python float.

    Raises
    ------
    HavSimError
        If the value is not a real number, is a boolean, or is NaN or infinite (or an integer
        beyond float's range).

    Examples
    --------
    >>> finite("x", np.float32(0.5))
    0.5
    >>> finite("x", float("nan"))
    Traceback (most recent call last):
    ...
    hav_sim.errors.HavSimError: x: got nan (allowed: a finite number)
    """
    try:
        ok = is_real(value) and math.isfinite(float(value))
    except OverflowError:  # an int beyond float's range, 10**400
        ok = False
    if not ok:
        raise fail(name, value, allowed)
    return float(value)


def positive(name: str, value: Any, unit: str = "", maximum: float | None = None) -> float:
    """A positive finite number, as a float, optionally at most ``maximum``.

    Parameters
    ----------
    name : str
        The field, for the error message.
    value : Any
        The value to check.
    unit : str, optional
        Its unit, for the error message (``"s"``, ``"Hz"``); empty for none.
    maximum : float or None, optional
        The largest value allowed, in ``unit``; None for no upper bound.

    Returns
    -------
    float
        The value as a Python float.

    Raises
    ------
    HavSimError
        If the value is not a finite real number, is <= 0, or exceeds ``maximum``.

    Examples
    --------
    >>> positive("duration_s", 2, "s", 3600.0)
    2.0
    >>> positive("duration_s", 0, "s", 3600.0)
    Traceback (most recent call last):
    ...
    hav_sim.errors.HavSimError: duration_s: got 0 (allowed: a positive finite number of s and <= 3600 s)
    """
    allowed = f"a positive finite number{' of ' + unit if unit else ''}"
    if maximum is not None:
        allowed += f" and <= {maximum:g}{' ' + unit if unit else ''}"
    x = finite(name, value, allowed)
    if x <= 0 or (maximum is not None and x > maximum):
        raise fail(name, value, allowed)
    return x


def nonnegative(name: str, value: Any, unit: str = "", maximum: float | None = None) -> float:
    """A finite number >= 0, as a float, optionally at most ``maximum``.

    Parameters
    ----------
    name : str
        The field, for the error message.
    value : Any
        The value to check.
    unit : str, optional
        Its unit, for the error message (``"N"``, ``"s"``); empty for none.
    maximum : float or None, optional
        The largest value allowed, in ``unit``; None for no upper bound.

    Returns
    -------
    float
        The value as a Python float.

    Raises
    ------
    HavSimError
        If the value is not a finite real number, is negative, or exceeds ``maximum``.

    Examples
    --------
    >>> nonnegative("settle_s", 0, "s")
    0.0
    """
    allowed = f"a finite number >= 0{' ' + unit if unit else ''}"
    if maximum is not None:
        allowed += f" and <= {maximum:g}{' ' + unit if unit else ''}"
    x = finite(name, value, allowed)
    if x < 0 or (maximum is not None and x > maximum):
        raise fail(name, value, allowed)
    return x


def count(name: str, value: Any, minimum: int, maximum: int | None = None) -> int:
    """An integer in ``[minimum, maximum]``, as a Python int.

    Parameters
    ----------
    name : str
        The field, for the error message.
    value : Any
        The value to check: a Python or numpy integer, not a boolean (2.0 is refused).
    minimum : int
        The smallest value allowed.
    maximum : int or None, optional
        The largest value allowed; None for no upper bound.

    Returns
    -------
    int
        The value as a Python int.

    Raises
    ------
    HavSimError
        If the value is not an integer, is a boolean, or lies outside the bounds.

    Examples
    --------
    >>> count("points", np.int32(10), 2, 100)
    10
    """
    allowed = f"an integer >= {minimum}" + (f" and <= {maximum}" if maximum is not None else "")
    if (
        not isinstance(value, (int, np.integer))
        or isinstance(value, (bool, np.bool_))
        or value < minimum
        or (maximum is not None and value > maximum)
    ):
        raise fail(name, value, allowed)
    return int(value)


def seed(value: Any) -> int:
    """A random seed: an integer >= 0.

    Parameters
    ----------
    value : Any
        The seed to check.

    Returns
    -------
    int
        The seed as a Python int.

    Raises
    ------
    HavSimError
        If the seed is not an integer >= 0 (a boolean is refused).
    """
    return count("seed", value, 0)


def run_size(duration_s: float, output_rate_hz: float, timestep_s: float | None, where: str) -> None:
    """Bound a run's step count and memory before anything is allocated.

    Parameters
    ----------
    duration_s : float
        Simulated time of the run, s.
    output_rate_hz : float
        Output sample rate, Hz.
    timestep_s : float or None
        Integration timestep, s; None while it is still "auto" (then only the memory is bounded).
    where : str
        The table the fields are in (``"simulation"``), for the error message.

    Returns
    -------
    None

    Raises
    ------
    HavSimError
        If ``duration_s * output_rate_hz`` samples need more than :data:`MAX_MEMORY_BYTES`, or the
        run takes more than :data:`MAX_STEPS` integration steps.
    """
    samples = duration_s * output_rate_hz
    need = samples * BYTES_PER_OUTPUT_SAMPLE
    if need > MAX_MEMORY_BYTES:
        raise HavSimError(
            f"{where}.duration_s, output_rate_hz: {duration_s:g} s at {output_rate_hz:g} Hz needs about "
            f"{need / 2**30:.3g} GiB (allowed: at most {MAX_MEMORY_BYTES / 2**30:g} GiB, i.e. duration_s * "
            f"output_rate_hz <= {MAX_MEMORY_BYTES // BYTES_PER_OUTPUT_SAMPLE:d} samples)"
        )
    if timestep_s is not None and duration_s / timestep_s > MAX_STEPS:
        raise HavSimError(
            f"{where}.timestep_s: {timestep_s:g} s over {duration_s:g} s is {duration_s / timestep_s:.3g} steps "
            f"(allowed: at most {MAX_STEPS:.3g} steps; shorten duration_s or lengthen the timestep)"
        )


def grid_memory(n_steps: int, dt_s: float, need_bytes: float) -> None:
    """Bound the drive motion held on the integration grid (``n_steps`` steps of ``dt_s``).

    Parameters
    ----------
    n_steps : int
        Integration steps of the run.
    dt_s : float
        The integration timestep, s (for the error message).
    need_bytes : float
        Bytes the drive motion on that grid takes.

    Returns
    -------
    None

    Raises
    ------
    HavSimError
        If the steps exceed :data:`MAX_STEPS` or the bytes :data:`MAX_MEMORY_BYTES`.
    """
    if n_steps > MAX_STEPS or need_bytes > MAX_MEMORY_BYTES:
        raise HavSimError(
            f"simulation.timestep_s: {n_steps:.3g} steps of {dt_s:.3g} s need about {need_bytes / 2**30:.3g} GiB "
            f"for the drive motion (allowed: at most {MAX_STEPS:.3g} steps and {MAX_MEMORY_BYTES / 2**30:g} GiB; "
            "a very stiff model makes the auto timestep tiny: check its stiffness values, or shorten duration_s)"
        )


def name(field: str, value: Any) -> str:
    """A name used in file names: letters, digits and ._+- only, so it cannot leave its folder.

    Parameters
    ----------
    field : str
        The field, for the error message.
    value : Any
        The name to check: a str of 1 to :data:`MAX_NAME_CHARS` characters, starting with a
        letter or digit.

    Returns
    -------
    str
        The name, unchanged.

    Raises
    ------
    HavSimError
        If the value is not such a string (``../x``, ``""``, a path separator, a space).

    Examples
    --------
    >>> name("name", "bent_arm-1.5")
    'bent_arm-1.5'
    """
    if not isinstance(value, str) or len(value) > MAX_NAME_CHARS or not _NAME.fullmatch(value):
        raise fail(
            field,
            value,
            f"1 to {MAX_NAME_CHARS} letters, digits and . _ + - , starting with a "
            "letter or digit (it names the output file)",
        )
    return value


def output_path(field: str, path: str | Path) -> Path:
    """An output path given on the command line: non-empty, no control characters.

    Parameters
    ----------
    field : str
        The option, for the error message (``--out``).
    path : str or pathlib.Path
        The path as given.

    Returns
    -------
    pathlib.Path
        The path.

    Raises
    ------
    HavSimError
        If the path is empty, blank, or holds a control character.
    """
    text = str(path)
    if not text.strip() or any(ord(c) < 32 or ord(c) == 127 for c in text):
        raise fail(field, text, "a non-empty path without control characters")
    return Path(text)


def read_text(path: str | Path, what: str, limit: int = MAX_TEXT_FILE_BYTES) -> str:
    """A UTF-8 text file, read no further than ``limit`` bytes (``/dev/zero`` never ends).

    Parameters
    ----------
    path : str or pathlib.Path
        The file to read.
    what : str
        What the file is, for the error message (``"scenario"``, ``--params``).
    limit : int, optional
        The most bytes the file may hold; :data:`MAX_TEXT_FILE_BYTES` (8 MiB) by default.

    Returns
    -------
    str
        The file's text.

    Raises
    ------
    HavSimError
        If the file is missing, unreadable, too large, or not UTF-8 text.
    """
    path = Path(path)
    try:
        with open(path, "rb") as f:
            data = f.read(limit + 1)
    except FileNotFoundError:
        raise HavSimError(f"{what}: file {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise HavSimError(f"{what}: {str(path)!r} is a folder, not a file") from None
    except OSError as exc:
        raise HavSimError(f"{what}: cannot read {str(path)!r}: {exc.strerror}") from None
    if len(data) > limit:
        raise HavSimError(
            f"{what}: {str(path)!r} is larger than {limit / 2**20:g} MiB (allowed: a text file "
            f"of at most {limit / 2**20:g} MiB)"
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise HavSimError(f"{what}: {str(path)!r} is not UTF-8 text (byte {exc.start}); save it as UTF-8") from None
