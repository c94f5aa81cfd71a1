"""The excitation as phasors: handle acceleration as a sum of sinusoids (:class:`Excitation`).

:mod:`hav_sim.excitation` (shaker signals, records, the ``[excitation]`` table) and
:mod:`hav_sim.excitation.percussion` (impacts and tool spectra) both build on this module, so
neither needs the other.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hav_sim import validate
from hav_sim.validate import count, finite, positive, show
from hav_sim.errors import HavSimError
from hav_sim.spectral.weighting import w_h

__all__ = [
    "KINDS",
    "PERCUSSION_KINDS",
    "DIRECT_MAX_COMPONENTS",
    "INTEGER_PERIOD_RTOL",
    "KEEP_FRACTION",
    "jsonable",
    "Excitation",
    "config_kind",
]

KINDS = ("random", "multisine", "sine", "sweep", "psd_table", "record", "chipping_hammer", "tool")
#: Kinds built by :mod:`hav_sim.excitation.percussion` (impact trajectories and tool spectra).
PERCUSSION_KINDS = ("chipping_hammer", "tool")

DIRECT_MAX_COMPONENTS = 64  # beyond this, direct summation costs more than an FFT period
INTEGER_PERIOD_RTOL = 1e-9  # period_s / dt counts as an integer within this
#: Synthesized signals keep lines only up to this fraction of their sample rate: a margin
#: below Nyquist that resampling and the solver's step can live with.
KEEP_FRACTION = 0.45
_CHUNK_ELEMENTS = 1 << 18  # direct summation: bound on the (samples x components) block


def jsonable(value: Any) -> Any:
    """Plain JSON types for a description (numpy scalars, tuples and paths are not).

    Parameters
    ----------
    value : object
        A description or any part of one.

    Returns
    -------
    object
        The same content as dicts with string keys, lists, bool, int, float, str and
        None; anything else as its ``str``.

    Examples
    --------
    >>> jsonable({"band": (np.float64(2.5), 10), "path": Path("a.csv")})
    {'band': [2.5, 10], 'path': 'a.csv'}
    """
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in (value.tolist() if isinstance(value, np.ndarray) else value)]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    if isinstance(value, Path):
        return str(value)
    if value is None or isinstance(value, str):
        return value
    return str(value)


@dataclass(frozen=True, eq=False)  # eq=False: array fields make field-wise == ambiguous
class Excitation:
    """Handle acceleration as a sum of sinusoids, with exactly consistent z, v, a.

    Attributes
    ----------
    kind : str
        One of ``KINDS``.
    frequencies_hz : ndarray, shape (K,)
        Component frequencies f_k > 0, Hz.
    phasors : ndarray, shape (K,), complex
        Acceleration phasors X_k at t = 0, m/s^2: a(t) = sum Re(X_k exp(j 2 pi f_k t)).
    period_s : float or None
        Every f_k is an integer multiple of 1/period_s; None for arbitrary frequencies
        (few components, evaluated by direct summation).
    duration_s : float
        Intended duration of the run, s.
    description : dict
        JSON-serializable provenance: kind, parameters, seed, band, targets.
    """

    kind: str
    frequencies_hz: np.ndarray
    phasors: np.ndarray
    period_s: float | None
    duration_s: float
    description: dict

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise HavSimError(f"kind: got {show(self.kind)} (allowed: {', '.join(KINDS)})")
        f = np.array(self.frequencies_hz, dtype=float, ndmin=1)
        x = np.array(self.phasors, dtype=complex, ndmin=1)
        if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
            raise HavSimError("frequencies_hz: need a non-empty 1-D array (allowed: finite frequencies > 0 Hz)")
        if x.shape != f.shape or not np.all(np.isfinite(x)):
            raise HavSimError(f"phasors: need {f.size} finite complex values (allowed: one per frequency, m/s^2)")
        period = None if self.period_s is None else positive("period_s", self.period_s, "s")
        if period is not None:
            bins = f * period
            if np.max(np.abs(bins - np.round(bins))) > 1e-6:
                raise HavSimError("frequencies_hz: not all integer multiples of 1/period_s (allowed: k / period_s)")
        duration = positive("duration_s", self.duration_s, "s")
        if not isinstance(self.description, dict):
            raise HavSimError(f"description: got {show(self.description)} (allowed: a dict)")
        f.setflags(write=False)
        x.setflags(write=False)
        object.__setattr__(self, "frequencies_hz", f)
        object.__setattr__(self, "phasors", x)
        object.__setattr__(self, "period_s", period)
        object.__setattr__(self, "duration_s", duration)
        object.__setattr__(self, "description", jsonable(self.description))

    # ---- motion

    def motion_on_grid(self, dt: float, n: int, offset: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Displacement, velocity and acceleration at t_i = offset + i dt, i = 0..n-1.

        Parameters
        ----------
        dt : float
            Grid step, s.
        n : int
            Number of samples.
        offset : float, optional
            Time of the first sample, s (e.g. h/2 for RK4 midpoints).

        Returns
        -------
        z, v, a : ndarray, shape (n,)
            m, m/s, m/s^2; exact samples of the closed-form motion.

        Raises
        ------
        HavSimError
            A bad step, count or offset; a grid too large for memory; a band that
            reaches the grid's Nyquist frequency; or, without an integer period per
            step, more components than direct summation allows.

        Notes
        -----
        If ``period_s`` is set and ``period_s / dt`` is an integer N (to 1e-9 relative),
        one period is made by an inverse real FFT of length N, with the offset applied as
        the phase shift exp(j w_k offset), and tiled; this needs max(f_k) < 0.5 / dt.
        Otherwise the sum is evaluated directly, in chunks, which is allowed for at most
        64 components.
        """
        dt = positive("dt", dt, "s")
        n = count("n", n, 1)
        offset = finite("offset", offset, "a finite time in s")
        n_period = self._fft_length(dt)
        # z, v, a on the grid, and the FFT's spectrum and period: bounded before allocating.
        validate.grid_memory(n, dt, 72 * n + (48 * n_period if n_period else 0))
        if n_period is not None:
            self._check_nyquist(dt)
            return self._motion_fft(n_period, n, offset)
        if self.frequencies_hz.size > DIRECT_MAX_COMPONENTS:
            ratio = "no period" if self.period_s is None else f"period_s/dt = {self.period_s / dt:.10g}, not an integer"
            raise HavSimError(
                f"dt: {dt:g} s gives {ratio}, and direct summation is limited to {DIRECT_MAX_COMPONENTS} "
                f"components (this excitation has {self.frequencies_hz.size}; allowed: dt = period_s / N)"
            )
        return self._motion_direct(dt, n, offset)

    def _fft_length(self, dt: float) -> int | None:
        if self.period_s is None:
            return None
        ratio = self.period_s / dt
        n_period = round(ratio)
        return n_period if n_period >= 1 and abs(ratio - n_period) <= INTEGER_PERIOD_RTOL * ratio else None

    def _check_nyquist(self, dt: float) -> None:
        f_max, nyquist = float(self.frequencies_hz.max()), 0.5 / dt
        if f_max >= nyquist:
            raise HavSimError(
                f"dt: the band reaches {f_max:g} Hz, not below the Nyquist frequency {nyquist:g} Hz of dt = {dt:g} s "
                f"(allowed: dt < {0.5 / f_max:g} s)"
            )

    def _motion_phasors(self, shift: np.ndarray) -> np.ndarray:
        """Phasors of z, v, a (rows) after multiplying by ``shift``."""
        jw = 2j * np.pi * self.frequencies_hz
        x = self.phasors * shift
        return np.stack([x / jw**2, x / jw, x])

    def _motion_fft(self, n_period: int, n: int, offset: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        bins = np.round(self.frequencies_hz * self.period_s).astype(np.int64)
        # only the offset modulo the period matters; reducing it keeps the phase accurate
        frac = math.fmod(offset, self.period_s) / self.period_s
        shift = np.exp(2j * np.pi * bins * frac)
        spectrum = np.zeros((3, n_period // 2 + 1), dtype=complex)
        # irfft's 1/N and the two-sided sum: Re(X e^{j...}) needs a bin value of X N / 2
        for row, values in zip(spectrum, self._motion_phasors(shift) * (0.5 * n_period)):
            np.add.at(row, bins, values)
        one_period = np.fft.irfft(spectrum, n=n_period, axis=-1)
        z, v, a = (_tile(p, n) for p in one_period)
        return z, v, a

    def _motion_direct(self, dt: float, n: int, offset: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        zva = self._motion_phasors(np.ones(1))
        out = np.empty((3, n))
        chunk = max(1, _CHUNK_ELEMENTS // self.frequencies_hz.size)
        for i0 in range(0, n, chunk):
            t = offset + dt * np.arange(i0, min(n, i0 + chunk))
            e = np.exp(2j * np.pi * np.outer(t, self.frequencies_hz))
            out[:, i0 : i0 + t.size] = (e @ zva.T).real.T
        return out[0], out[1], out[2]

    # ---- levels and spectra

    @property
    def a_rms(self) -> float:
        """Unweighted rms acceleration, m/s^2: sqrt(sum |X_k|^2 / 2)."""
        return float(np.sqrt(np.sum(np.abs(self.phasors) ** 2) / 2.0))

    @property
    def a_hw(self) -> float:
        """ISO 5349-1 W_h-weighted rms acceleration, m/s^2: sqrt(sum |W_h(f_k) X_k|^2 / 2)."""
        return float(np.sqrt(np.sum(np.abs(w_h(self.frequencies_hz) * self.phasors) ** 2) / 2.0))

    def psd(self) -> tuple[np.ndarray, np.ndarray]:
        """One-sided acceleration PSD on the component lines.

        Returns
        -------
        f : ndarray
            Line frequencies, Hz, ascending.
        G : ndarray
            (|X_k|^2 / 2) / df in (m/s^2)^2/Hz, with df = 1 / period_s, or 1 / duration_s
            for an excitation without a period (a line spectrum).
        """
        df = 1.0 / (self.period_s if self.period_s is not None else self.duration_s)
        order = np.argsort(self.frequencies_hz, kind="stable")
        return self.frequencies_hz[order], np.abs(self.phasors[order]) ** 2 / 2.0 / df

    def summary(self) -> dict:
        """JSON-serializable levels and provenance of the excitation.

        Returns
        -------
        dict
            ``kind``, ``a_rms_m_s2``, ``a_hw_m_s2``, ``band_hz``, ``duration_s``,
            ``period_s``, ``n_components`` and ``description``.
        """
        f = self.frequencies_hz
        return {
            "kind": self.kind,
            "a_rms_m_s2": self.a_rms,
            "a_hw_m_s2": self.a_hw,
            "band_hz": [float(f.min()), float(f.max())],
            "duration_s": self.duration_s,
            "period_s": self.period_s,
            "n_components": int(f.size),
            "description": self.description,
        }

    def scaled(self, factor: float) -> Excitation:
        """The same excitation with every phasor multiplied by ``factor`` (a real number).

        Parameters
        ----------
        factor : float
            Finite scale factor; the description's ``scale_factor`` accumulates it.

        Returns
        -------
        Excitation
            The scaled copy.

        Raises
        ------
        HavSimError
            If ``factor`` is not a finite number.
        """
        factor = finite("factor", factor)
        description = dict(self.description, scale_factor=self.description.get("scale_factor", 1.0) * factor)
        return dataclasses.replace(self, phasors=self.phasors * factor, description=description)


def _tile(one_period: np.ndarray, n: int) -> np.ndarray:
    """``n`` samples of a periodic signal given by one period."""
    out = np.empty(n)
    for i0 in range(0, n, one_period.size):
        m = min(one_period.size, n - i0)
        out[i0 : i0 + m] = one_period[:m]
    return out


def config_kind(cfg: Any, config_keys: dict[str, tuple[str, ...]]) -> tuple[str, tuple[str, ...]]:
    """Check an ``[excitation]`` table's type and keys; return the type and its keys.

    Parameters
    ----------
    cfg : dict
        The ``[excitation]`` table.
    config_keys : dict
        Type -> the keys it takes (besides ``type``).

    Returns
    -------
    kind : str
        The table's ``type``.
    allowed : tuple of str
        The keys that type takes.

    Raises
    ------
    HavSimError
        For a non-table, an unknown type or a key the type does not take.
    """
    if not isinstance(cfg, dict):
        raise HavSimError(f"excitation: got {show(cfg)} (allowed: a table with a 'type' key)")
    kind = cfg.get("type")
    if not isinstance(kind, str) or kind not in config_keys:
        raise HavSimError(f"excitation.type: got {show(kind)} (allowed: {', '.join(KINDS)})")
    allowed = config_keys[kind]
    for key in cfg:
        if key != "type" and key not in allowed:
            raise HavSimError(f"excitation.{key}: unknown key for type {kind!r} (allowed: type, {', '.join(allowed)})")
    return kind, allowed
