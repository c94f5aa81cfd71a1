"""Checks of logs, fits, spectra, bands and API arguments."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from hav_sim.errors import HavSimError
from hav_sim.validate._core import MAX_FRF_POINTS, MAX_MEMORY_BYTES, fail, finite, is_real, positive, show

# --- robustness round 3: logs ---

#: A block may start this many sample periods off the end of the block before it (float
#: rounding of t0 + n / fs is ~1e-12 of a period; a dropped, doubled or shifted block is
#: at least one sample off).
BLOCK_TIME_TOLERANCE = 1e-3
#: The blocks' dt_s and the channel's sample_rate_hz agree to rounding (the writer stores 1 / fs).
SAMPLE_RATE_RTOL = 1e-9
#: The SI unit hav-sim logs each quantity in, by the suffix of the channel name
#: (hav_sim.engine.simulate.channel_groups, hav_sim.engine.coupled.TOOL_CHANNELS): the analysis takes
#: every value as SI, so a unit edited to ``g`` would be read as m/s^2.
LOG_UNITS = (
    (re.compile(r".+_acc_[xyz]"), ("m/s^2",)),
    (re.compile(r".+_vel_[xyz]"), ("m/s",)),
    (re.compile(r".+_disp_[xyz]"), ("m",)),
    (re.compile(r".+_force_[xyz]"), ("N",)),
    (re.compile(r".+_rel_vel"), ("m/s", "rad/s")),  # a rotational damper's stretch rate is rad/s
    (re.compile(r".+_(power|w)"), ("W",)),
    (re.compile(r".+_j"), ("J",)),
    (re.compile(r".+_n"), ("N",)),
    (re.compile(r".+_m_s"), ("m/s",)),
    (re.compile(r".+_m"), ("m",)),
    (re.compile(r".+_pa"), ("Pa",)),
)
#: Fewer Welch segments (or periods) than this leave coherence biased towards 1 (exactly 1
#: for one segment) and say next to nothing about an FRF's scatter.
MIN_SEGMENTS = 8


def log_units(channel: str) -> tuple[str, ...]:
    """The SI units a hav-sim channel of this name is logged in; ``()`` for a name hav-sim does not define.

    Parameters
    ----------
    channel : str
        The channel name (``grip_acc_z``).

    Returns
    -------
    tuple of str
        The units that channel may carry, from :data:`LOG_UNITS`; empty for an unknown name.

    Examples
    --------
    >>> log_units("grip_acc_z"), log_units("elbow_rot_rel_vel"), log_units("temperature")
    (('m/s^2',), ('m/s', 'rad/s'), ())
    """
    for pattern, units in LOG_UNITS:
        if pattern.fullmatch(channel):
            return units
    return ()


# --- robustness round 3: fits, spectra and plots ---
#: Starts of one ``hav-sim fit``: each is a full least-squares run (up to 600 residual
#: evaluations, about a second on the bent arm), so 1000 is already a long afternoon.
MAX_FIT_STARTS = 1000
#: Frequency rows of a fit target: the most ``hav-sim frf --points`` writes.
MAX_TARGET_ROWS = MAX_FRF_POINTS
#: Peak bytes of the fit's analytic Jacobian per frequency, fitted parameter and dof^2:
#: dD = dK - w^2 dM + i w dC is complex with real temporaries of the same shape.
BYTES_PER_FIT_TERM = 64
#: Measured characteristic (damped) frequencies given to ``fit``: at most this many, Hz.
MAX_CHARACTERISTIC = 100
MAX_CHARACTERISTIC_HZ = 1e4
#: A VPA target, mW: 100 W is about a resting adult's whole metabolic rate and ~70 times
#: the largest total the thesis measured (1464 mW, Table 5.6, high speed, 78 N); a hand-arm
#: system absorbing more would be burnt, not vibrated.
MAX_VPA_MW = 1e5
#: Lines of an identified tool spectrum (multiples of half the blow rate up to the band's
#: top): 20 000 lines up to 1000 Hz is a blow rate of 0.1 Hz, far below any percussive tool.
MAX_SPECTRUM_LINES = 20_000
#: Exit status of ``hav-sim validate --strict`` when a band lies outside the ISO range
#: (1 is an internal error, 2 bad input).
EXIT_OUTSIDE_RANGE = 3


def pairs(text: str | None, what: str) -> dict[str, float]:
    """``KEY=NUMBER,...`` as a dict: finite numbers, each key once (no silent "last one wins").

    Parameters
    ----------
    text : str or None
        The comma-separated items; None or empty for none.
    what : str
        The option, for the error message (``--set``).

    Returns
    -------
    dict of str to float
        Each key with its number.

    Raises
    ------
    HavSimError
        On an item that is not KEY=NUMBER, an empty key, a non-finite number or a repeated key.

    Examples
    --------
    >>> pairs("k=1e4, c=20", "--set")
    {'k': 10000.0, 'c': 20.0}
    """
    out: dict[str, float] = {}
    for item in (text or "").split(","):
        if not item.strip():
            continue
        key, sep, value = (s.strip() for s in item.partition("="))
        try:
            number = float(value)
        except ValueError:
            number = None
        if not sep or not key or number is None:
            raise fail(what, item, "KEY=NUMBER items separated by commas")
        if key in out:
            raise HavSimError(f"{what}: key {key!r} given twice (allowed: each key once)")
        out[key] = finite(f"{what}: {key}", number)
    return out


def frequencies(what: str, values: Any, maximum: float, most: int) -> tuple[float, ...]:
    """Distinct positive finite frequencies (Hz), at most ``most`` of them, each <= ``maximum``.

    Parameters
    ----------
    what : str
        The field, for the error message.
    values : iterable of float
        The frequencies, Hz.
    maximum : float
        The highest frequency allowed, Hz.
    most : int
        The most frequencies allowed.

    Returns
    -------
    tuple of float
        The frequencies, Hz, in the order given.

    Raises
    ------
    HavSimError
        If ``values`` is not iterable, holds more than ``most`` values, a value that is not a
        positive finite number <= ``maximum``, or a frequency twice.

    Examples
    --------
    >>> frequencies("characteristic", [12, 40.5], 1e4, 100)
    (12.0, 40.5)
    """
    try:
        values = tuple(values)
    except TypeError:
        raise fail(what, values, "a list of frequencies in Hz") from None
    if len(values) > most:
        raise fail(what, f"{len(values)} frequencies", f"at most {most}")
    out = tuple(positive(what, f, "Hz", maximum) for f in values)
    if len(set(out)) != len(out):
        twice = next(f for f in out if out.count(f) > 1)
        raise HavSimError(f"{what}: {twice:g} Hz given twice (allowed: each frequency once)")
    return out


def fit_memory(n_freq: int, n_params: int, n_dof: int) -> None:
    """Bound the fit's Jacobian (frequencies x parameters x dof^2) before it is allocated.

    Parameters
    ----------
    n_freq : int
        Frequencies of the fit target.
    n_params : int
        Fitted parameters.
    n_dof : int
        Degrees of freedom of the model.

    Returns
    -------
    None

    Raises
    ------
    HavSimError
        If the Jacobian needs more than :data:`MAX_MEMORY_BYTES`.
    """
    need = float(n_freq) * n_params * n_dof**2 * BYTES_PER_FIT_TERM
    if need > MAX_MEMORY_BYTES:
        most = int(MAX_MEMORY_BYTES // (n_params * n_dof**2 * BYTES_PER_FIT_TERM))
        raise HavSimError(
            f"targets: {n_freq} frequencies x {n_params} parameters of a {n_dof}-dof model need about "
            f"{need / 2**30:.3g} GiB (allowed: at most {MAX_MEMORY_BYTES / 2**30:g} GiB, i.e. {most} "
            "frequencies for this model; thin the target or fix some parameters with --fixed)"
        )


def checked_psd(psd: Any, what: str = "psd"):
    """``psd(f)`` wrapped so every value it returns is checked finite and >= 0, shaped like ``f``.

    A negative PSD would give negative absorbed power and a NaN one a NaN result, both
    silently; the wrapper names the first bad value and its frequency instead.

    Parameters
    ----------
    psd : callable
        ``psd(f)``: the acceleration PSD, (m/s^2)^2/Hz, at the frequencies ``f``, Hz.
    what : str, optional
        What the function is, for the error messages.

    Returns
    -------
    callable
        ``checked(f) -> numpy.ndarray``: the PSD broadcast to the shape of ``f``; it raises
        :class:`HavSimError` on a value that is not one number per frequency, not finite, or negative.

    Raises
    ------
    HavSimError
        If ``psd`` is not callable.

    Examples
    --------
    >>> checked_psd(lambda f: 1.0)(np.array([10.0, 20.0]))
    array([1., 1.])
    """
    if not callable(psd):
        raise fail(what, psd, "a function of frequency (Hz) returning (m/s^2)^2/Hz")

    def checked(f: np.ndarray) -> np.ndarray:
        value = psd(f)
        try:
            g = np.broadcast_to(np.asarray(value, dtype=float), np.shape(f))
        except (TypeError, ValueError):
            raise HavSimError(
                f"{what}: returned {show(value)} for {np.size(f)} frequencies "
                "(allowed: one number per frequency, in (m/s^2)^2/Hz)"
            ) from None
        bad = ~np.isfinite(g) | (g < 0)
        if np.any(bad):
            i = np.flatnonzero(bad.ravel())[0]
            raise HavSimError(
                f"{what}: returned {g.ravel()[i]:g} at {np.ravel(f)[i]:g} Hz "
                "(allowed: finite values >= 0 in (m/s^2)^2/Hz)"
            )
        return g

    return checked


# --- robustness round 3: scenarios, API and properties ---

#: Highest frequency an FRF, a VPA band or an API frequency may ask for: above the
#: Nyquist frequency of the highest output rate, and far below where w^2 overflows.
MAX_FREQUENCY_HZ = 1e6
#: Lowest such frequency: the line spacing of a 1000 s window, below every body mode
#: (and above where 1 / w overflows).
MIN_FREQUENCY_HZ = 1e-3
#: Output samples a run must hold after its settle time: the fewest ``analyze`` takes.
MIN_WINDOW_SAMPLES = 64


def band(field: str, lo: Any, hi: Any) -> tuple[float, float]:
    """A frequency band, Hz: finite, MIN_FREQUENCY_HZ <= lo < hi <= MAX_FREQUENCY_HZ.

    Parameters
    ----------
    field : str
        The field, for the error message.
    lo : Any
        The lower edge, Hz.
    hi : Any
        The upper edge, Hz.

    Returns
    -------
    tuple of float
        ``(lo, hi)``, Hz, as floats.

    Raises
    ------
    HavSimError
        If an edge is not a finite number or the band is empty, reversed or outside
        [:data:`MIN_FREQUENCY_HZ`, :data:`MAX_FREQUENCY_HZ`].

    Examples
    --------
    >>> band("band", 6.3, 1250)
    (6.3, 1250.0)
    """
    allowed = f"{MIN_FREQUENCY_HZ:g} <= f1 < f2 <= {MAX_FREQUENCY_HZ:g} Hz"
    f1, f2 = finite(field, lo, allowed), finite(field, hi, allowed)
    if not MIN_FREQUENCY_HZ <= f1 < f2 <= MAX_FREQUENCY_HZ:
        raise fail(field, [lo, hi], allowed)
    return f1, f2


def is_integer(value: Any) -> bool:
    """An integer, numpy's included, not a boolean.

    Parameters
    ----------
    value : Any
        The value to test.

    Returns
    -------
    bool
        True for a Python or numpy integer that is not a boolean.

    Examples
    --------
    >>> is_integer(3), is_integer(np.uint8(3)), is_integer(3.0), is_integer(False)
    (True, True, False, False)
    """
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def plain(value: Any) -> Any:
    """A numpy scalar as the Python value it holds (``np.float32(1)`` -> ``1.0``); anything else as it is.

    Parameters
    ----------
    value : Any
        The value to convert.

    Returns
    -------
    Any
        A Python bool, int or float for a numpy (or Python) scalar of that kind; otherwise
        ``value`` itself.

    Examples
    --------
    >>> plain(np.float32(1)), plain(np.int64(2)), plain(np.bool_(True)), plain("x")
    (1.0, 2, True, 'x')
    """
    if isinstance(value, np.bool_):
        return bool(value)
    if is_integer(value):
        return int(value)
    if is_real(value):
        return float(value)
    return value


def path_argument(field: str, value: Any) -> Path:
    """A path given to the API: a non-empty ``str`` or ``os.PathLike`` without NUL characters.

    Parameters
    ----------
    field : str
        The argument, for the error message.
    value : Any
        The path as given.

    Returns
    -------
    pathlib.Path
        The path.

    Raises
    ------
    HavSimError
        If the value is not a str or path-like, is blank, or holds a NUL character.
    """
    import os

    text = os.fspath(value) if isinstance(value, (str, os.PathLike)) else None
    if not isinstance(text, str) or not text.strip() or "\0" in text:
        raise fail(field, value, "a file path (str or pathlib.Path)")
    return Path(text)


def flag(field: str, value: Any) -> bool:
    """A yes/no argument: ``True`` or ``False`` (``"no"`` is truthy, so strings are refused).

    Parameters
    ----------
    field : str
        The argument, for the error message.
    value : Any
        The value: a Python or numpy boolean.

    Returns
    -------
    bool
        The value as a Python bool.

    Raises
    ------
    HavSimError
        If the value is not a boolean.

    Examples
    --------
    >>> flag("plot", np.bool_(False))
    False
    """
    if not isinstance(value, (bool, np.bool_)):
        raise fail(field, value, "True or False")
    return bool(value)
