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

import numpy as np

from hav_sim.errors import HavSimError
from hav_sim.excitation import percussion
from hav_sim.excitation._psd_tables import _gaussian_lines, _loglog, _table
from hav_sim.excitation._records import (
    MIN_RECORD_SAMPLES,
    RECORD_SUFFIXES,
    UNIFORM_TIME_RTOL,
    _read_csv,
    _read_tdms,
    _read_wav,
    _record_path,
    _record_rate,
)
from hav_sim.excitation._signal_lines import (
    _band,
    _grid_lines,
    _one_target,
    _raised_cosine_fade,
    _scaled_to_target,
    _tapered,
    _target_description,
)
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
from hav_sim.validate import finite as _finite
from hav_sim.validate import nonnegative as _nonnegative
from hav_sim.validate import optional as _optional
from hav_sim.validate import positive as _positive
from hav_sim.validate import seed as _seed
from hav_sim.validate import show as _show

__all__ = [
    "PHASES",
    "RECORD_SUFFIXES",
    "MIN_RECORD_SAMPLES",
    "UNIFORM_TIME_RTOL",
    "SWEEP_KEEP_FRACTION",
    "random",
    "psd_table",
    "schroeder_phases",
    "multisine",
    "sine",
    "sweep",
    "from_samples",
    "from_record",
    "record_channels",
    "CONFIG_KEYS",
    "from_config",
]

PHASES = ("schroeder", "random")
SWEEP_KEEP_FRACTION = KEEP_FRACTION  # sweep components kept up to this fraction of the sample rate


# --------------------------------------------------------------------------- random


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

    Raises
    ------
    HavSimError
        A bad duration, band, seed or PSD table, not exactly one level target, a band
        without a line k / duration_s, or a PSD that is zero on every line.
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

    Raises
    ------
    HavSimError
        A bad duration, table or seed, two level targets, or a table that is zero on
        every line k / duration_s.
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
    """Schroeder's low-crest-factor phases -pi k (k - 1) / K, k = 1..K, for flat amplitudes.

    Parameters
    ----------
    n_lines : int
        Number of lines K.

    Returns
    -------
    ndarray, shape (K,)
        Phases, rad.

    Examples
    --------
    >>> schroeder_phases(3).round(4).tolist()
    [-0.0, -2.0944, -6.2832]
    """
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

    Raises
    ------
    HavSimError
        A bad duration, band, resolution, phases or seed (required for random phases),
        not exactly one level target, or a duration that is not a whole number of periods.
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
    period = _multisine_period(duration, resolution)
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


def _multisine_period(duration: float, resolution: float) -> float:
    """The period 1 / resolution, s, of which the duration must be a whole number."""
    period = 1.0 / resolution
    periods = duration / period
    if abs(periods - round(periods)) > INTEGER_PERIOD_RTOL * periods or round(periods) < 1:
        raise HavSimError(
            f"duration_s: {duration:g} s is {periods:.10g} periods of 1/resolution_hz = {period:g} s "
            f"(allowed: an integer number of periods)"
        )
    return period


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

    Raises
    ------
    HavSimError
        A bad duration or frequency, or not exactly one level target.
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

    Raises
    ------
    HavSimError
        A bad duration, band or fade, not exactly one level target, or a sample rate
        below f2 / 0.45.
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
    f, x, fs = _sweep_lines(duration, f1, f2, fade, fs)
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


def _sweep_lines(duration: float, f1: float, f2: float, fade: float, fs: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Lines of the unit-amplitude sweep sampled over one period, and the sample rate used."""
    # a whole number of samples per period keeps the FFT lines at k / duration
    n = max(MIN_RECORD_SAMPLES, round(duration * fs))
    fs = n / duration
    t = np.arange(n) / fs
    rate = duration / math.log(f2 / f1)
    signal = _raised_cosine_fade(t, duration, fade) * np.sin(2 * np.pi * f1 * rate * np.expm1(t / rate))
    spectrum = np.fft.rfft(signal)
    k = np.arange(spectrum.size)
    keep = (k > 0) & (k < n / 2) & (k / duration <= SWEEP_KEEP_FRACTION * fs)
    return k[keep] / duration, 2.0 * spectrum[keep] / n, fs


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
        ``kind`` as given; period and duration n / sample_rate_hz.

    Raises
    ------
    HavSimError
        Samples that are not a finite 1-D array of at least 16 numbers, a bad rate, band,
        taper, kind or description, or a band with no line below the Nyquist frequency.
    """
    x = _samples(samples)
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
    f, phasors = _record_lines(_tapered(x - x.mean(), fs, taper), fs, band)
    info = {
        "kind": kind,
        "sample_rate_hz": fs,
        "n_samples": n,
        "duration_s": duration,
        "taper_s": taper,
        "band_hz": band,
        **(description or {}),
    }
    return Excitation(kind, f, phasors, duration, duration, info)


def _samples(samples: Any) -> np.ndarray:
    """The samples as a finite 1-D float array of at least :data:`MIN_RECORD_SAMPLES`."""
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
    return x


def _record_lines(y: np.ndarray, fs: float, band: tuple[float, float] | None) -> tuple[np.ndarray, np.ndarray]:
    """Lines of one period of ``y`` below Nyquist (and inside ``band``): frequencies and phasors."""
    n = y.size
    duration = n / fs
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
    return k[keep] / duration, 2.0 * spectrum[keep] / n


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

    Raises
    ------
    HavSimError
        A missing, unreadable or unknown file type, a bad channel, scale, rate, band or
        target, a sample rate that disagrees with the file's, or too few samples.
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


def record_channels(path: str | Path) -> list[str | int]:
    """The acceleration channels a record file holds, as :func:`from_record` names them.

    CSV: the column names after the time column; WAV: the channel indices; TDMS:
    ``"group/channel"``. Only the header (CSV) or the file's metadata is read.

    Parameters
    ----------
    path : str or Path
        A ``.csv``, ``.wav`` or ``.tdms`` file.

    Returns
    -------
    list of str or int
        The channel names (CSV, TDMS) or indices (WAV).

    Raises
    ------
    HavSimError
        If the file is missing, of an unknown type or unreadable.
    """
    path = _record_path(path)
    suffix = path.suffix.lower()
    # the reader is imported before the file is read: a missing extra is not an unreadable file
    reader = {".wav": "soundfile", ".tdms": "nptdms"}.get(suffix)
    library = None if reader is None else _optional(reader, f"path: reading {path.name}")
    try:
        if suffix == ".csv":
            with path.open(newline="") as fh:
                header = next((r for r in csv.reader(fh) if r and any(c.strip() for c in r)), [])
            return [h.strip() for h in header[1:]]
        if suffix == ".wav":
            return list(range(library.info(str(path)).channels))
        return [f"{g.name}/{c.name}" for g in library.TdmsFile.read_metadata(str(path)).groups() for c in g.channels()]
    except Exception as exc:  # csv, soundfile and npTDMS raise several types for unreadable files
        reason = " ".join(str(exc).replace(str(path), path.name).split())
        raise HavSimError(f"path: cannot read {path.name}: {reason} (allowed: a readable {suffix} file)") from None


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
