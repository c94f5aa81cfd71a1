"""Excitation library of the virtual shaker: handle (or fixture) motion as a sum of sinusoids.

Every excitation is stored as acceleration phasors X_k at frequencies f_k > 0,

    a(t) = sum_k Re(X_k exp(j w_k t)),   w_k = 2 pi f_k,

so that displacement and velocity follow in closed form,

    z(t) = sum_k Re(X_k / (j w_k)^2 exp(j w_k t)),   v(t) = sum_k Re(X_k / (j w_k) exp(j w_k t)).

z, v and a are therefore exactly consistent at any time, on any grid (RK4 samples the
forcing at step midpoints), with no numerical integration and no drift. There is no DC
term: a constant acceleration would make the handle run away. The motion is the periodic
steady state, so z(0) and v(0) are generally not zero.

Constructors: :func:`random` (Gaussian random, flat or tabulated PSD), :func:`psd_table`,
:func:`multisine`, :func:`sine`, :func:`sweep`, :func:`from_samples`, :func:`from_record`
(CSV, WAV, TDMS) and :func:`from_config` (a scenario's ``[excitation]`` table). Targets
``a_hw`` (ISO 5349-1 weighted rms, :func:`hav_sim.spectral.weighting.w_h`) and ``a_rms`` are met
exactly on the discrete phasors.

Bad input raises :class:`hav_sim.errors.HavSimError` with a one-line message that names
the field and what is allowed.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path
from typing import Any
from collections.abc import Callable

import numpy as np

from hav_sim import validate
from hav_sim.excitation import percussion
from hav_sim.validate import finite as _finite
from hav_sim.validate import is_real as _is_real
from hav_sim.validate import nonnegative as _nonnegative
from hav_sim.validate import positive as _positive
from hav_sim.validate import seed as _seed
from hav_sim.validate import show as _show
from hav_sim.errors import HavSimError
from hav_sim.excitation.phasors import (  # noqa: F401  the excitation's own names, defined where percussion can share them
    DIRECT_MAX_COMPONENTS,
    INTEGER_PERIOD_RTOL,
    KEEP_FRACTION,
    KINDS,
    PERCUSSION_KINDS,
    Excitation,
    config_kind,
)
from hav_sim.spectral.weighting import w_h

PHASES = ("schroeder", "random")
RECORD_SUFFIXES = (".csv", ".wav", ".tdms")

MIN_RECORD_SAMPLES = 16
UNIFORM_TIME_RTOL = 1e-6  # CSV time column: allowed jitter of the step, relative
SWEEP_KEEP_FRACTION = KEEP_FRACTION  # sweep components kept up to this fraction of the sample rate


# --------------------------------------------------------------------------- validation


def _band(value: Any, name: str = "band_hz") -> tuple[float, float]:
    allowed = f"[f1, f2] in Hz with {validate.MIN_FREQUENCY_HZ:g} <= f1 < f2"
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
        raise HavSimError(f"{name}: got {_show(value)} (allowed: {allowed})")
    f1, f2 = (_finite(name, f, allowed) for f in value)
    if not validate.MIN_FREQUENCY_HZ <= f1 < f2:
        raise HavSimError(f"{name}: got {_show(list(value))} (allowed: {allowed})")
    return f1, f2


def _table(value: Any, name: str) -> np.ndarray:
    """A PSD table [(f_hz, G), ...] as an (n, 2) float array, validated."""
    allowed = "a list of at least 2 [f_hz, G] pairs, f > 0 strictly increasing, G >= 0 in (m/s^2)^2/Hz, some G > 0"
    try:
        rows = [(r[0], r[1]) for r in value if len(r) == 2]
        ok = len(rows) == len(value) >= 2 and all(_is_real(x) for r in rows for x in r)
    except (TypeError, KeyError, IndexError):
        ok = False
    if not ok:
        raise HavSimError(f"{name}: got {_show(value)} (allowed: {allowed})")
    t = np.array(rows, dtype=float)
    f, g = t[:, 0], t[:, 1]
    if not (np.all(np.isfinite(t)) and f[0] > 0 and np.all(np.diff(f) > 0) and np.all(g >= 0) and np.any(g > 0)):
        raise HavSimError(f"{name}: got {_show(value)} (allowed: {allowed})")
    return t


def _one_target(required: bool, **targets: Any) -> tuple[str, float] | None:
    """The single level target among keyword arguments (name, value), or None."""
    given = {k: v for k, v in targets.items() if v is not None}
    if len(given) > 1 or (required and not given):
        what = "exactly one" if required else "at most one"
        raise HavSimError(
            f"{'/'.join(given or targets)}: got {len(given)} level targets (allowed: {what} of {', '.join(targets)})"
        )
    if not given:
        return None
    ((key, value),) = given.items()
    # Far above any tool (a few hundred m/s^2): such a level overflows the simulation,
    # which would then blame its timestep.
    return key, _positive(key, value, "m/s^2", validate.MAX_A_HV_M_S2)


# --------------------------------------------------------------------------- the excitation


def _scaled_to_target(phasors: np.ndarray, freqs: np.ndarray, target: tuple[str, float] | None) -> np.ndarray:
    """Phasors rescaled so that the discrete a_hw or a_rms equals the target exactly."""
    if target is None:
        return phasors
    name, value = target
    weight = np.abs(w_h(freqs)) if name == "a_hw" else 1.0
    current = float(np.sqrt(np.sum(np.abs(weight * phasors) ** 2) / 2.0))
    if current == 0.0:
        raise HavSimError(f"{name}: cannot scale a signal whose {name} is 0 (allowed: a signal with content in band)")
    return phasors * (value / current)


def _target_description(target: tuple[str, float] | None) -> dict:
    return {} if target is None else {"target": {f"{target[0]}_m_s2": target[1]}}


# --------------------------------------------------------------------------- random


def _grid_lines(duration: float, band: tuple[float, float]) -> np.ndarray:
    """Harmonic numbers k of the lines k / duration inside the band (inclusive)."""
    # tolerance: a band edge that is meant to sit on a line must not lose it to rounding
    k1 = max(1, math.ceil(band[0] * duration * (1 - 1e-12)))
    k2 = math.floor(band[1] * duration * (1 + 1e-12))
    if k2 < k1 and duration * band[1] < 1:  # shorter than one period of the band's top: the duration's fault
        raise HavSimError(
            f"duration_s: {duration:g} s is shorter than one period of the band's upper edge {band[1]:g} Hz, "
            f"so no frequency line k/duration_s lies in {band[0]:g}-{band[1]:g} Hz "
            f"(allowed: at least {1 / band[1]:g} s)"
        )
    if k2 < k1:
        raise HavSimError(
            f"band_hz: no frequency line k/{duration:g} s in {band[0]:g}-{band[1]:g} Hz "
            f"(allowed: a band wider than the line spacing {1 / duration:g} Hz)"
        )
    return np.arange(k1, k2 + 1)


def _loglog(table: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Table interpolated log-log at ``f``; zero outside the table and on zero segments."""
    tf, tg = table[:, 0], table[:, 1]
    g = np.zeros(f.size)
    inside = (f >= tf[0]) & (f <= tf[-1])
    i = np.clip(np.searchsorted(tf, f[inside], side="right") - 1, 0, tf.size - 2)
    g0, g1 = tg[i], tg[i + 1]
    live = (g0 > 0) & (g1 > 0)  # a power law cannot reach zero: a zero end zeroes the segment
    slope = np.zeros(i.size)
    slope[live] = np.log(g1[live] / g0[live]) / np.log(tf[i + 1][live] / tf[i][live])
    values = np.where(live, g0 * (f[inside] / tf[i]) ** slope, 0.0)
    # a table point itself keeps its value even next to a zero segment
    exact = np.isin(f[inside], tf)
    values[exact] = tg[np.searchsorted(tf, f[inside][exact])]
    g[inside] = values
    return g


def _gaussian_lines(
    duration: float, band: tuple[float, float], level: Callable[[np.ndarray], np.ndarray], seed: int, field: str
) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies and complex Gaussian phasors whose expected PSD is ``level(f)``."""
    k = _grid_lines(duration, band)
    f = k / duration
    g = level(f)
    keep = g > 0
    if not np.any(keep):
        raise HavSimError(
            f"{field}: zero on every frequency line in {band[0]:g}-{band[1]:g} Hz (allowed: some G > 0 in band)"
        )
    f, g = f[keep], g[keep]
    rng = np.random.default_rng(seed)
    c = rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)  # E|c|^2 = 2
    # E|X|^2 / 2 / df = G  with df = 1 / duration
    return f, np.sqrt(g / duration) * c


def random(
    duration_s: float,
    band_hz: tuple[float, float] = (2.5, 2500.0),
    *,
    seed: int,
    psd: list | None = None,
    a_hw: float | None = None,
    a_rms: float | None = None,
) -> Excitation:
    """Gaussian random acceleration, periodic with period ``duration_s``.

    Parameters
    ----------
    duration_s : float
        Duration and period, s; the lines are k / duration_s.
    band_hz : (float, float)
        Band [f1, f2], Hz, 0 < f1 < f2, containing at least one line.
    seed : int
        Seed of the numpy Generator for the complex Gaussian coefficients.
    psd : list of (f_hz, G), optional
        PSD shape, interpolated log-log, zero outside the table's range. Flat if None.
    a_hw, a_rms : float
        Exactly one: the weighted or unweighted rms, m/s^2, met exactly by the phasors.

    Returns
    -------
    Excitation
        ``kind = "random"``. Each line has an independent complex Gaussian phasor whose
        variance follows the PSD shape, so a(t) is Gaussian with the expected PSD shape;
        one realization scatters around it (chi-square, 2 degrees of freedom per line).
    """
    duration = _positive("duration_s", duration_s, "s")
    band = _band(band_hz)
    seed = _seed(seed)
    table = None if psd is None else _table(psd, "psd")
    target = _one_target(True, a_hw=a_hw, a_rms=a_rms)
    level = (lambda f: np.ones(f.size)) if table is None else (lambda f: _loglog(table, f))
    f, x = _gaussian_lines(duration, band, level, seed, "psd")
    description = {
        "kind": "random",
        "band_hz": band,
        "seed": seed,
        "duration_s": duration,
        "psd": "flat" if table is None else table,
        **_target_description(target),
    }
    return Excitation("random", f, _scaled_to_target(x, f, target), duration, duration, description)


def psd_table(
    duration_s: float, table: list, *, seed: int, a_hw: float | None = None, a_rms: float | None = None
) -> Excitation:
    """Gaussian random acceleration with a user PSD table (e.g. ISO 10819-style M/H spectra).

    Parameters
    ----------
    duration_s : float
        Duration and period, s.
    table : list of (f_hz, G)
        PSD in (m/s^2)^2/Hz, interpolated log-log; the band is the table's range.
    seed : int
        Seed of the numpy Generator.
    a_hw, a_rms : float, optional
        At most one: rescale to this weighted or unweighted rms, m/s^2. With neither, the
        table's absolute levels are kept (in expectation).

    Returns
    -------
    Excitation
        ``kind = "psd_table"``.
    """
    duration = _positive("duration_s", duration_s, "s")
    t = _table(table, "table")
    seed = _seed(seed)
    target = _one_target(False, a_hw=a_hw, a_rms=a_rms)
    band = (float(t[0, 0]), float(t[-1, 0]))
    f, x = _gaussian_lines(duration, band, lambda f: _loglog(t, f), seed, "table")
    description = {
        "kind": "psd_table",
        "band_hz": band,
        "seed": seed,
        "duration_s": duration,
        "table": t,
        **_target_description(target),
    }
    return Excitation("psd_table", f, _scaled_to_target(x, f, target), duration, duration, description)


# --------------------------------------------------------------------------- multisine


def schroeder_phases(n_lines: int) -> np.ndarray:
    """Schroeder's low-crest-factor phases -pi k (k - 1) / K, k = 1..K, for flat amplitudes."""
    k = np.arange(1, n_lines + 1)
    return -np.pi * k * (k - 1) / n_lines


def multisine(
    duration_s: float,
    band_hz: tuple[float, float] = (2.5, 1000.0),
    *,
    resolution_hz: float = 2.5,
    seed: int | None = None,
    phases: str = "schroeder",
    a_hw: float | None = None,
    a_rms: float | None = None,
) -> Excitation:
    """Periodic multisine, leakage-free by construction.

    Parameters
    ----------
    duration_s : float
        Duration, s; an integer number of periods 1 / resolution_hz.
    band_hz : (float, float)
        Band, Hz; every multiple of resolution_hz inside it carries a line.
    resolution_hz : float
        Line spacing, Hz; the period is 1 / resolution_hz.
    seed : int, optional
        Seed for ``phases="random"`` (required there).
    phases : {"schroeder", "random"}
        Schroeder phases (crest factor about 1.7) or uniform random phases.
    a_hw, a_rms : float
        Exactly one: weighted or unweighted rms, m/s^2.

    Returns
    -------
    Excitation
        ``kind = "multisine"``, flat amplitudes, a(t) = sum A cos(w_k t + phi_k).
    """
    duration = _positive("duration_s", duration_s, "s")
    band = _band(band_hz)
    resolution = _positive("resolution_hz", resolution_hz, "Hz")
    if not isinstance(phases, str) or phases not in PHASES:
        raise HavSimError(f"phases: got {_show(phases)} (allowed: {', '.join(PHASES)})")
    if phases == "random" and seed is None:
        raise HavSimError("seed: required for phases='random' (allowed: an integer >= 0)")
    seed = None if seed is None else _seed(seed)
    target = _one_target(True, a_hw=a_hw, a_rms=a_rms)
    period = 1.0 / resolution
    periods = duration / period
    if abs(periods - round(periods)) > INTEGER_PERIOD_RTOL * periods or round(periods) < 1:
        raise HavSimError(
            f"duration_s: {duration:g} s is {periods:.10g} periods of 1/resolution_hz = {period:g} s "
            f"(allowed: an integer number of periods)"
        )
    f = _grid_lines(period, band) * resolution
    if phases == "schroeder":
        phi = schroeder_phases(f.size)
    else:
        phi = np.random.default_rng(seed).uniform(-np.pi, np.pi, f.size)
    x = _scaled_to_target(np.exp(1j * phi), f, target)
    description = {
        "kind": "multisine",
        "band_hz": band,
        "resolution_hz": resolution,
        "phases": phases,
        "seed": seed,
        "duration_s": duration,
        **_target_description(target),
    }
    return Excitation("multisine", f, x, period, duration, description)


# --------------------------------------------------------------------------- sine


def sine(
    duration_s: float,
    frequency_hz: float,
    *,
    amplitude: float | None = None,
    a_rms: float | None = None,
    a_hw: float | None = None,
) -> Excitation:
    """Sine dwell a(t) = A sin(2 pi f t).

    Parameters
    ----------
    duration_s : float
        Duration, s.
    frequency_hz : float
        Frequency f, Hz.
    amplitude, a_rms, a_hw : float
        Exactly one: the peak A, the rms A / sqrt(2), or the weighted rms
        |W_h(f)| A / sqrt(2), m/s^2.

    Returns
    -------
    Excitation
        ``kind = "sine"``, one phasor X = -j A, no period (direct summation). The motion
        is the steady state: z = -a / w^2, v = -(A / w) cos(w t).
    """
    duration = _positive("duration_s", duration_s, "s")
    f = _positive("frequency_hz", frequency_hz, "Hz")
    name, value = _one_target(True, amplitude=amplitude, a_rms=a_rms, a_hw=a_hw)
    peak = {
        "amplitude": value,
        "a_rms": value * math.sqrt(2.0),
        "a_hw": value * math.sqrt(2.0) / float(np.abs(w_h(f))),
    }[name]
    description = {
        "kind": "sine",
        "frequency_hz": f,
        "amplitude_m_s2": peak,
        "duration_s": duration,
        "target": {f"{name}_m_s2": value},
    }
    # Re(-j A e^{jwt}) = A sin(wt): the dwell starts at zero acceleration
    return Excitation("sine", np.array([f]), np.array([-1j * peak]), None, duration, description)


# --------------------------------------------------------------------------- sweep


def _raised_cosine_fade(t: np.ndarray, total: float, fade: float) -> np.ndarray:
    """Window rising 0 -> 1 over ``fade`` at the start and falling back over the end."""
    w = np.ones(t.size)
    if fade > 0:
        head, tail = t < fade, t > total - fade
        w[head] = 0.5 * (1.0 - np.cos(np.pi * t[head] / fade))
        w[tail] = 0.5 * (1.0 - np.cos(np.pi * (total - t[tail]) / fade))
    return w


def sweep(
    duration_s: float,
    band_hz: tuple[float, float],
    *,
    a_rms: float | None = None,
    a_hw: float | None = None,
    amplitude: float | None = None,
    fade_s: float = 0.05,
    sample_rate_hz: float | None = None,
) -> Excitation:
    """Logarithmic swept sine, band-limited and periodic over its duration.

    a(t) = A w(t) sin(2 pi f1 L (exp(t / L) - 1)), L = duration / ln(f2 / f1), whose
    instantaneous frequency f1 exp(t / L) rises from f1 to f2; w(t) is a raised-cosine
    fade-in and fade-out of ``fade_s`` at each end.

    Parameters
    ----------
    duration_s : float
        Sweep duration and period, s.
    band_hz : (float, float)
        Start and end frequencies f1 < f2, Hz.
    a_rms, a_hw, amplitude : float
        Exactly one: rms, weighted rms, or the sweep's peak A (before band-limiting), m/s^2.
    fade_s : float
        Fade length at each end, s, 0 <= fade_s <= duration_s / 2.
    sample_rate_hz : float, optional
        Rate at which the sweep is sampled before its FFT (default 8 f2); at least
        f2 / 0.45. It is adjusted so that the duration is a whole number of samples.

    Returns
    -------
    Excitation
        ``kind = "sweep"``: the real-FFT phasors of the sampled sweep over the whole
        duration, DC and components above 0.45 sample_rate_hz dropped.
    """
    duration = _positive("duration_s", duration_s, "s")
    f1, f2 = _band(band_hz)
    target = _one_target(True, a_rms=a_rms, a_hw=a_hw, amplitude=amplitude)
    fade = _nonnegative("fade_s", fade_s, "s")
    if fade > duration / 2:
        raise HavSimError(f"fade_s: {fade:g} s (allowed: 0 <= fade_s <= duration_s / 2 = {duration / 2:g} s)")
    fs = 8.0 * f2 if sample_rate_hz is None else _positive("sample_rate_hz", sample_rate_hz, "Hz")
    if fs * SWEEP_KEEP_FRACTION < f2:
        raise HavSimError(
            f"sample_rate_hz: {fs:g} Hz (allowed: >= f2 / {SWEEP_KEEP_FRACTION} = {f2 / SWEEP_KEEP_FRACTION:g} Hz)"
        )
    # a whole number of samples per period keeps the FFT lines at k / duration
    n = max(MIN_RECORD_SAMPLES, round(duration * fs))
    fs = n / duration
    t = np.arange(n) / fs
    rate = duration / math.log(f2 / f1)
    signal = _raised_cosine_fade(t, duration, fade) * np.sin(2 * np.pi * f1 * rate * np.expm1(t / rate))
    spectrum = np.fft.rfft(signal)
    k = np.arange(spectrum.size)
    keep = (k > 0) & (k < n / 2) & (k / duration <= SWEEP_KEEP_FRACTION * fs)
    f, x = k[keep] / duration, 2.0 * spectrum[keep] / n
    if target[0] == "amplitude":
        x = x * target[1]
    else:
        x = _scaled_to_target(x, f, target)
    description = {
        "kind": "sweep",
        "band_hz": [f1, f2],
        "fade_s": fade,
        "sample_rate_hz": fs,
        "duration_s": duration,
        "law": "logarithmic",
        **_target_description(target),
    }
    return Excitation("sweep", f, x, duration, duration, description)


# --------------------------------------------------------------------------- records


def from_samples(
    samples: Any,
    sample_rate_hz: float,
    *,
    band_hz: tuple[float, float] | None = None,
    taper_s: float = 0.05,
    kind: str = "record",
    description: dict | None = None,
) -> Excitation:
    """Excitation that reproduces sampled acceleration, band-limited, on any grid.

    The samples are mean-removed and their ends tapered with raised cosines of
    ``taper_s`` (a Tukey window), so that the periodic continuation is smooth; the DC
    that the taper leaves is removed inside the taper regions only, so the untapered
    middle is reproduced as the mean-removed samples. The real FFT gives the phasors,
    period = duration = n / sample_rate_hz; the Nyquist line is dropped. Evaluating
    them on another grid is band-limited (sinc) interpolation, i.e. exact resampling.

    Parameters
    ----------
    samples : array_like, shape (n,)
        Acceleration, m/s^2, n >= 16.
    sample_rate_hz : float
        Sampling rate, Hz.
    band_hz : (float, float), optional
        Keep only lines in this band (zero outside).
    taper_s : float
        Length of each end taper, s, 0 <= taper_s <= duration / 2.
    kind : str
        ``kind`` of the result (one of ``KINDS``).
    description : dict, optional
        Extra provenance merged into the description.

    Returns
    -------
    Excitation
    """
    try:
        x = np.asarray(samples, dtype=float)
    except (TypeError, ValueError):
        raise HavSimError("samples: non-numeric data (allowed: a 1-D array of numbers, m/s^2)") from None
    if x.ndim != 1 or x.size < MIN_RECORD_SAMPLES:
        raise HavSimError(
            f"samples: got shape {x.shape} (allowed: a 1-D array of at least {MIN_RECORD_SAMPLES} samples)"
        )
    if not np.all(np.isfinite(x)):
        raise HavSimError("samples: non-finite values (allowed: finite numbers, m/s^2)")
    fs = _positive("sample_rate_hz", sample_rate_hz, "Hz")
    band = None if band_hz is None else _band(band_hz)
    taper = _nonnegative("taper_s", taper_s, "s")
    if kind not in KINDS:
        raise HavSimError(f"kind: got {_show(kind)} (allowed: {', '.join(KINDS)})")
    if description is not None and not isinstance(description, dict):
        raise HavSimError(f"description: got {_show(description)} (allowed: a dict)")
    n = x.size
    duration = n / fs
    if taper > duration / 2:
        raise HavSimError(f"taper_s: {taper:g} s (allowed: 0 <= taper_s <= duration / 2 = {duration / 2:g} s)")
    y = _tapered(x - x.mean(), fs, taper)
    spectrum = np.fft.rfft(y)
    k = np.arange(spectrum.size)
    keep = (k > 0) & (k < n / 2)
    if band is not None:
        f_all = k / duration
        keep &= (f_all >= band[0]) & (f_all <= band[1])
        if not np.any(keep):
            raise HavSimError(
                f"band_hz: no line k/{duration:g} s in {band[0]:g}-{band[1]:g} Hz below the Nyquist frequency "
                f"{fs / 2:g} Hz (allowed: a band that overlaps 0-{fs / 2:g} Hz)"
            )
    info = {
        "kind": kind,
        "sample_rate_hz": fs,
        "n_samples": n,
        "duration_s": duration,
        "taper_s": taper,
        "band_hz": band,
        **(description or {}),
    }
    return Excitation(kind, k[keep] / duration, 2.0 * spectrum[keep] / n, duration, duration, info)


def _tapered(x: np.ndarray, fs: float, taper: float) -> np.ndarray:
    """Raised-cosine end tapers whose leftover DC is taken out within the tapers."""
    n = x.size
    t = np.arange(n) / fs
    w = _raised_cosine_fade(t, n / fs, taper)
    y = w * x
    # sin^2 bump = 4 w (1 - w): zero outside the tapers and smooth at their edges, so
    # subtracting it zeroes the mean without shifting the record's middle
    bump = 4.0 * w * (1.0 - w)
    if bump.sum() > 0:
        y -= bump * (y.sum() / bump.sum())
    return y


def _read_csv(path: Path, channel: Any) -> tuple[np.ndarray, float, str]:
    """Samples, sample rate and column name of a CSV with a time column first."""
    if channel is not None and not isinstance(channel, str):
        raise HavSimError(f"channel: got {_show(channel)} for a CSV file (allowed: a column name)")
    try:
        with path.open(newline="") as fh:
            rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        reason = " ".join(str(exc).replace(str(path), path.name).split())
        raise HavSimError(f"path: cannot read {path.name}: {reason} (allowed: a UTF-8 CSV file)") from None
    if not rows:
        raise HavSimError(f"path: {path.name} is empty (allowed: a header row, then time and acceleration columns)")
    header = [h.strip() for h in rows[0]]
    if all(_parses_as_number(h) for h in header):
        raise HavSimError(f"path: first row of {path.name} is data (allowed: a header row of column names first)")
    if len(header) < 2:
        raise HavSimError(f"path: {path.name} has {len(header)} column (allowed: time, then acceleration columns)")
    name = header[1] if channel is None else channel
    if name not in header[1:]:
        raise HavSimError(f"channel: no column {name!r} in {path.name} (allowed: {', '.join(header[1:])})")
    j = header.index(name, 1)
    time = _csv_column(rows[1:], 0, header[0], path)
    data = _csv_column(rows[1:], j, name, path)
    if time.size < MIN_RECORD_SAMPLES:
        raise HavSimError(f"path: {path.name} has {time.size} samples (allowed: at least {MIN_RECORD_SAMPLES})")
    step = (time[-1] - time[0]) / (time.size - 1)
    if not step > 0 or np.max(np.abs(np.diff(time) - step)) > UNIFORM_TIME_RTOL * step:
        raise HavSimError(
            f"path: time column {header[0]!r} of {path.name} is not uniform "
            f"(allowed: increasing, equal steps to {UNIFORM_TIME_RTOL:g} relative)"
        )
    return data, 1.0 / step, name


def _parses_as_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _csv_column(rows: list[list[str]], j: int, name: str, path: Path) -> np.ndarray:
    values = np.empty(len(rows))
    for i, row in enumerate(rows):
        try:
            values[i] = float(row[j])
        except (IndexError, ValueError):
            cell = row[j] if j < len(row) else "(missing)"
            raise HavSimError(
                f"path: non-numeric value {_show(cell)} in column {name!r}, data row {i + 1} of {path.name} "
                f"(allowed: numbers)"
            ) from None
    if not np.all(np.isfinite(values)):
        raise HavSimError(f"path: non-finite values in column {name!r} of {path.name} (allowed: finite numbers)")
    return values


def _read_wav(path: Path, channel: Any) -> tuple[np.ndarray, float, int]:
    import soundfile

    try:
        data, fs = soundfile.read(str(path), dtype="float64", always_2d=True)
    except Exception as exc:  # soundfile raises several types for unreadable files
        reason = " ".join(str(exc).replace(str(path), path.name).split())
        raise HavSimError(f"path: cannot read {path.name}: {reason} (allowed: a WAV file soundfile can read)") from None
    n_channels = data.shape[1]
    if channel is None and n_channels > 1:
        raise HavSimError(f"channel: {path.name} has {n_channels} channels (allowed: an index 0..{n_channels - 1})")
    index = 0 if channel is None else channel
    if not isinstance(index, (int, np.integer)) or isinstance(index, bool) or not 0 <= index < n_channels:
        raise HavSimError(f"channel: got {_show(channel)} for {path.name} (allowed: an index 0..{n_channels - 1})")
    return data[:, int(index)], float(fs), int(index)


def _read_tdms(path: Path, channel: Any) -> tuple[np.ndarray, float | None, str]:
    from nptdms import TdmsFile

    try:
        tdms = TdmsFile.read(str(path))
        names = {f"{g.name}/{c.name}": c for g in tdms.groups() for c in g.channels()}
    except Exception as exc:  # npTDMS raises several types for unreadable files
        reason = " ".join(str(exc).replace(str(path), path.name).split())
        raise HavSimError(f"path: cannot read {path.name}: {reason} (allowed: a TDMS file npTDMS can read)") from None
    if not names:
        raise HavSimError(f"path: {path.name} holds no channels (allowed: a TDMS file with a numeric channel)")
    listed = ", ".join(list(names)[:10]) + (", ..." if len(names) > 10 else "")
    if channel is None:
        if len(names) != 1:
            raise HavSimError(f"channel: {path.name} has {len(names)} channels (allowed: one of {listed})")
        channel = next(iter(names))
    if not isinstance(channel, str) or channel not in names:
        raise HavSimError(f"channel: got {_show(channel)} for {path.name} (allowed: 'group/channel', one of {listed})")
    ch = names[channel]
    try:
        data = np.asarray(ch[:], dtype=float)
    except (TypeError, ValueError):
        raise HavSimError(f"path: channel {channel!r} of {path.name} is not numeric (allowed: numbers)") from None
    if not np.all(np.isfinite(data)):
        raise HavSimError(f"path: non-finite values in channel {channel!r} of {path.name} (allowed: finite numbers)")
    increment = ch.properties.get("wf_increment")
    fs = None
    if increment is not None:
        if not _is_real(increment) or not float(increment) > 0:
            raise HavSimError(f"path: wf_increment {_show(increment)} of {channel!r} (allowed: a time step > 0 s)")
        fs = 1.0 / float(increment)
    return data, fs, channel


def from_record(
    path: str | Path,
    *,
    channel: str | int | None = None,
    sample_rate_hz: float | None = None,
    scale: float = 1.0,
    band_hz: tuple[float, float] | None = None,
    a_hw: float | None = None,
    a_rms: float | None = None,
) -> Excitation:
    """Measured handle acceleration from a file, reproduced band-limited on any grid.

    Parameters
    ----------
    path : str or Path
        ``.csv``: a header row, the first column time in s (e.g. ``time_s``), uniform to
        1e-6 relative; ``.wav``: read as float64 with soundfile (integer PCM comes
        normalized to full scale 1); ``.tdms``: npTDMS.
    channel : str or int, optional
        CSV: column name (default the second column). WAV: channel index (required for
        multichannel files). TDMS: ``"group/channel"`` (required unless the file has one).
    sample_rate_hz : float, optional
        Required for a TDMS channel without ``wf_increment``; otherwise, if given, it must
        agree with the file's rate to 1e-6 relative.
    scale : float
        Factor from file units to m/s^2 (default 1.0: the file is in m/s^2; for PCM WAV
        it is the acceleration at full scale).
    band_hz : (float, float), optional
        Keep only lines in this band.
    a_hw, a_rms : float, optional
        At most one: rescale to this level, m/s^2.

    Returns
    -------
    Excitation
        ``kind = "record"``, via :func:`from_samples` with end tapers of 0.05 s (a quarter
        of the record if that is shorter).
    """
    path = _record_path(path)
    suffix = path.suffix.lower()
    factor = _finite("scale", scale, "a finite nonzero number, m/s^2 per file unit")
    if factor == 0:
        raise HavSimError("scale: got 0 (allowed: a finite nonzero number, m/s^2 per file unit)")
    given_rate = None if sample_rate_hz is None else _positive("sample_rate_hz", sample_rate_hz, "Hz")
    band = None if band_hz is None else _band(band_hz)
    target = _one_target(False, a_hw=a_hw, a_rms=a_rms)
    reader = {".csv": _read_csv, ".wav": _read_wav, ".tdms": _read_tdms}[suffix]
    data, file_rate, picked = reader(path, channel)
    if data.size < MIN_RECORD_SAMPLES:
        raise HavSimError(f"path: {path.name} has {data.size} samples (allowed: at least {MIN_RECORD_SAMPLES})")
    fs = _record_rate(file_rate, given_rate, path)
    taper = min(0.05, data.size / fs / 4)  # very short records would be all taper
    info = {"path": str(path), "channel": picked, "scale": factor, **_target_description(target)}
    exc = from_samples(data * factor, fs, band_hz=band, taper_s=taper, kind="record", description=info)
    return dataclasses.replace(exc, phasors=_scaled_to_target(exc.phasors, exc.frequencies_hz, target))


def _record_path(path: Any) -> Path:
    if not isinstance(path, (str, Path)):
        raise HavSimError(f"path: got {_show(path)} (allowed: a file path, {', '.join(RECORD_SUFFIXES)})")
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in RECORD_SUFFIXES:
        raise HavSimError(
            f"path: unknown file type {path.suffix or '(none)'!r} (allowed: {', '.join(RECORD_SUFFIXES)})"
        )
    if not path.is_file():
        raise HavSimError(f"path: no such file {str(path)!r} (allowed: an existing {suffix} file)")
    return path


def record_channels(path: str | Path) -> list[str | int]:
    """The acceleration channels a record file holds, as :func:`from_record` names them.

    CSV: the column names after the time column; WAV: the channel indices; TDMS:
    ``"group/channel"``. Only the header (CSV) or the file's metadata is read.

    Raises
    ------
    HavSimError
        If the file is missing, of an unknown type or unreadable.
    """
    path = _record_path(path)
    suffix = path.suffix.lower()
    try:
        if suffix == ".csv":
            with path.open(newline="") as fh:
                header = next((r for r in csv.reader(fh) if r and any(c.strip() for c in r)), [])
            return [h.strip() for h in header[1:]]
        if suffix == ".wav":
            import soundfile

            return list(range(soundfile.info(str(path)).channels))
        from nptdms import TdmsFile

        return [f"{g.name}/{c.name}" for g in TdmsFile.read_metadata(str(path)).groups() for c in g.channels()]
    except Exception as exc:  # csv, soundfile and npTDMS raise several types for unreadable files
        reason = " ".join(str(exc).replace(str(path), path.name).split())
        raise HavSimError(f"path: cannot read {path.name}: {reason} (allowed: a readable {suffix} file)") from None


def _record_rate(file_rate: float | None, given: float | None, path: Path) -> float:
    if file_rate is None and given is None:
        raise HavSimError(f"sample_rate_hz: {path.name} gives no sample rate (allowed: a rate > 0 Hz)")
    if file_rate is not None and given is not None and abs(given - file_rate) > UNIFORM_TIME_RTOL * file_rate:
        raise HavSimError(
            f"sample_rate_hz: got {given:g} Hz but {path.name} says {file_rate:.10g} Hz (allowed: omit it or agree)"
        )
    return file_rate if file_rate is not None else given


# --------------------------------------------------------------------------- configuration

_TARGETS = ("a_hw", "a_rms")
CONFIG_KEYS = {
    "random": ("band_hz", "psd", "seed", *_TARGETS),
    "psd_table": ("table", "seed", *_TARGETS),
    "multisine": ("band_hz", "resolution_hz", "phases", "seed", *_TARGETS),
    "sine": ("frequency_hz", "amplitude", *_TARGETS),
    "sweep": ("band_hz", "amplitude", "fade_s", "sample_rate_hz", *_TARGETS),
    "record": ("path", "channel", "sample_rate_hz", "scale", "band_hz", *_TARGETS),
}
_REQUIRED = {"sine": ("frequency_hz",), "sweep": ("band_hz",), "psd_table": ("table",), "record": ("path",)}


def from_config(cfg: dict, duration_s: float, seed: int) -> Excitation:
    """Excitation from a scenario's ``[excitation]`` table.

    Parameters
    ----------
    cfg : dict
        ``type`` (one of ``KINDS``) and the constructor's keyword arguments, e.g.
        ``{"type": "random", "band_hz": [2.5, 2500], "a_hw": 5.25}``; tables as lists
        of [f, G] pairs. A relative ``path`` must already be resolved by the caller.
    duration_s : float
        Run duration, s. A record must be at least this long.
    seed : int
        Scenario seed, used unless ``cfg`` gives its own ``seed``.

    Returns
    -------
    Excitation

    Raises
    ------
    HavSimError
        ``"excitation.<key>: ... (allowed: ...)"`` for an unknown key, a wrong type or
        an out-of-range value.
    """
    duration = _positive("duration_s", duration_s, "s")
    seed = _seed(seed)
    if isinstance(cfg, dict) and cfg.get("type") in PERCUSSION_KINDS:
        return percussion.from_config(cfg, duration_s, seed)
    kind, allowed = config_kind(cfg, CONFIG_KEYS)
    for key in _REQUIRED.get(kind, ()):
        if key not in cfg:
            raise HavSimError(
                f"excitation.{key}: required for type {kind!r} (allowed keys: type, {', '.join(allowed)})"
            )
    kwargs = {k: v for k, v in cfg.items() if k != "type"}
    try:
        return _build(kind, kwargs, duration, seed)
    except HavSimError as exc:
        text = str(exc)
        if text.startswith("duration_s:"):  # a scenario has no excitation.duration_s to blame
            raise HavSimError(
                f"simulation.duration_s - settle_s = {duration:g} s does not suit the excitation "
                f"(type {kind!r}):{text[len('duration_s:') :]}"
            ) from None
        raise HavSimError(f"excitation.{text}") from None


def _build(kind: str, kwargs: dict, duration: float, seed: int) -> Excitation:
    if kind in ("random", "psd_table", "multisine"):
        kwargs.setdefault("seed", seed)
    if kind == "random":
        return random(duration, **kwargs)
    if kind == "psd_table":
        return psd_table(duration, kwargs.pop("table"), **kwargs)
    if kind == "multisine":
        return multisine(duration, **kwargs)
    if kind == "sine":
        return sine(duration, kwargs.pop("frequency_hz"), **kwargs)
    if kind == "sweep":
        return sweep(duration, kwargs.pop("band_hz"), **kwargs)
    exc = from_record(kwargs.pop("path"), **kwargs)
    if exc.duration_s < duration * (1 - 1e-9):
        raise HavSimError(
            f"path: the record is {exc.duration_s:g} s long (allowed: at least the run duration {duration:g} s)"
        )
    return exc
