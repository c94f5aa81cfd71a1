"""The parametric chipping-hammer signal, blow by blow (:func:`hav_sim.excitation.percussion.chipping_hammer`).

A half-sine impact pulse per blow, the decaying ringing of the tool's modes, the
housing's smooth recoil at the blow rate, alternating blow strengths and seeded
cycle-to-cycle jitter, synthesized over one period, real-FFT'd and calibrated to a_rms
and a_hw (:func:`hav_sim.excitation._percussion_calibration._calibrate`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from hav_sim.errors import HavSimError
from hav_sim.excitation._percussion_calibration import _calibrate, _largest_line_hz, _ringing
from hav_sim.excitation._percussion_presets import CHIPPING_HAMMER_PRESETS, HAMMER_KIND, HAMMER_TOOL
from hav_sim.excitation.phasors import KEEP_FRACTION, Excitation
from hav_sim.validate import nonnegative as _nonnegative
from hav_sim.validate import positive as _positive
from hav_sim.validate import seed as _seed
from hav_sim.validate import show as _show

SPLIT_FACTOR = 10.0  # hammer calibration: low part below SPLIT_FACTOR * blow rate
PEAK_SEARCH_HZ = 200.0  # the blow-rate line must be the largest below this
MAX_JITTER = 0.1  # relative jitter allowed; with the 3-sigma clip blows can never swap order
JITTER_CLIP = 3.0  # jitter draws are clipped to +-3 std (see _blow_train)
MIN_PULSE_SAMPLES = 4.0  # a half-sine needs a few samples to be a pulse, not a spike
RINGING_FLOOR = 1e-17  # ringing tails are dropped below this fraction of their start
_BLOCK_ELEMENTS = 1 << 20  # blows x window samples evaluated at once

# Housing recoil (see _recoil): the crank-driven piston cycle shakes the housing once per
# blow. Its Fourier amplitudes at the blow rate and its first two harmonics, relative to
# the impact train's low-frequency line level 2 f_b I. With a gain of 2 the blow-rate
# line is about twice the next line below 200 Hz (the 2nd harmonic), so the spectrum
# peaks at the blow frequency as measured (Ch. 5 handle spectra).
RECOIL_GAIN = 2.0
RECOIL_HARMONICS = (1.0, 0.35, 0.12)


def _blow_train(
    n_blows: int, period: float, duration: float, jitter: float, subharmonic: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Blow instants in [0, duration) and blow strengths.

    Timing and strength jitter are normal draws with std ``jitter`` (times in units of
    the period), clipped at 3 std so that, with jitter <= 0.1, consecutive blows stay
    at least 0.4 periods apart and never swap order. Strengths alternate as
    1 +- subharmonic (cos(2 pi k_sub n / N) with k_sub = N // 2: exactly (-1)^n for an
    even number of blows; for an odd number, nearly alternating with one slip per
    period, which keeps the signal periodic).
    """
    timing = np.clip(rng.standard_normal(n_blows), -JITTER_CLIP, JITTER_CLIP)
    strength = np.clip(rng.standard_normal(n_blows), -JITTER_CLIP, JITTER_CLIP)
    n = np.arange(n_blows)
    instants = np.mod(n * period + jitter * period * timing, duration)
    alternation = 1.0 + subharmonic * np.cos(2.0 * np.pi * (n_blows // 2) * n / n_blows)
    return instants, alternation * (1.0 + jitter * strength)


def _impacts(
    t: np.ndarray,
    fs: float,
    duration: float,
    instants: np.ndarray,
    strengths: np.ndarray,
    pulse_s: float,
    modes: tuple[tuple[float, float, float], ...],
) -> np.ndarray:
    """Periodic sum of the blows' half-sine pulses and modal ringing, sampled at ``t``."""
    n = t.size
    y = np.zeros(n)
    # each blow's window starts at its first sample at or after its instant; indices wrap mod n
    first = np.ceil(instants * fs - 1e-9).astype(np.int64)

    def pulse(tau: np.ndarray) -> np.ndarray:
        return np.where(tau < pulse_s, np.sin(np.pi * np.clip(tau, 0.0, pulse_s) / pulse_s), 0.0)

    _add_windows(y, fs, first, instants, strengths, pulse_s, pulse)
    for f, zeta, rel in modes:
        if rel == 0:
            continue
        wn = 2.0 * np.pi * f
        s = complex(-zeta * wn, wn * math.sqrt(1.0 - zeta**2))
        # the infinite sum of the response's wraps, sum_m e^{s (tau + m T)} = e^{s tau} / (1 - e^{s T}),
        # makes the ringing exactly periodic even when it outlasts the period
        wrap = 1.0 / (1.0 - np.exp(s * duration))
        length = min(duration, -math.log(RINGING_FLOOR) / (zeta * wn))

        def ring(
            tau: np.ndarray, s: complex = s, wrap: complex = wrap, rel: float = rel, length: float = length
        ) -> np.ndarray:
            return np.where(tau < length, rel * (np.exp(s * tau) * wrap).imag, 0.0)

        _add_windows(y, fs, first, instants, strengths, length, ring)
    return y


def _add_windows(
    y: np.ndarray, fs: float, first: np.ndarray, instants: np.ndarray, strengths: np.ndarray, length_s: float, shape
) -> None:
    """Add strength x shape(tau) over each blow's window of ``length_s`` into ``y``, in place."""
    n = y.size
    m = min(n, int(math.ceil(length_s * fs)) + 1)
    per_block = max(1, _BLOCK_ELEMENTS // m)  # bounds memory for long runs or light damping
    for b0 in range(0, first.size, per_block):
        sl = slice(b0, b0 + per_block)
        idx = first[sl, None] + np.arange(m)[None, :]
        tau = idx / fs - instants[sl, None]  # >= 0 and unwrapped, so it runs past the period end
        np.add.at(y, idx % n, strengths[sl, None] * shape(tau))


def _recoil(
    t: np.ndarray, duration: float, instants: np.ndarray, impulses: np.ndarray, moments: np.ndarray, amplitude: float
) -> np.ndarray:
    """The housing's smooth recoil over each blow interval, sampled at ``t``.

    Within the interval D from a blow to the next, with phase phi = 2 pi tau / D:

    - the return -(I / D) (1 - cos phi) + g sin phi, g = 2 pi (M - I D / 2) / D^2: the
      operator's push brings the housing back after each blow. It cancels the blow's
      impulse I (the handle gains no net velocity per cycle) and its first moment M (no
      net displacement), exactly in continuous time and for any D. A blow's whole
      waveform then has no content at f -> 0 to second order, so strength and timing
      jitter leave little below the blow rate (the thesis measured 0.004-0.03 m/s^2 in 2.5-10 Hz).
    - the crank-driven piston cycle, amplitude x sum_h c_h cos(h phi): it follows the
      jittered timing but not the blow strengths (the striker's energy varies, the
      piston's stroke does not); each cos(h phi) has zero area and zero first moment
      over the interval for any D, for the same reason.

    Both are continuous across blows (each cycle starts and ends at the same value).
    """
    order = np.argsort(instants)
    start = instants[order]
    impulse, moment = impulses[order], moments[order]
    interval = np.append(start[1:], start[0] + duration) - start
    # a sample before the first blow belongs to the last interval (j = -1), wrapped
    j = np.searchsorted(start, t, side="right") - 1
    tau = np.where(j >= 0, t - start[np.maximum(j, 0)], t + duration - start[-1])
    d = interval[j]
    phase = 2.0 * np.pi * tau / d
    piston = amplitude * sum(c * np.cos((h + 1) * phase) for h, c in enumerate(RECOIL_HARMONICS))
    g = 2.0 * np.pi * (moment[j] - impulse[j] * d / 2.0) / d**2
    return piston - impulse[j] / d * (1.0 - np.cos(phase)) + g * np.sin(phase)


def _blow_moments(pulse_s: float, modes: tuple[tuple[float, float, float], ...]) -> tuple[float, float]:
    """A blow's impulse I and first moment M about its instant, per unit strength.

    The half-sine's 2 w / pi and (2 w / pi)(w / 2); each mode's integrals of
    rel e^{-zeta w_n tau} sin(w_d tau): rel w_d / w_n^2 and rel 2 zeta w_n w_d / w_n^4.
    """
    impulse = 2.0 * pulse_s / np.pi
    moment = impulse * pulse_s / 2.0
    for f, zeta, rel in modes:
        wn = 2.0 * np.pi * f
        wd = wn * math.sqrt(1.0 - zeta**2)
        impulse += rel * wd / wn**2
        moment += rel * 2.0 * zeta * wn * wd / wn**4
    return impulse, moment


@dataclass(frozen=True)
class _PulseTrain:
    """The checked parameters of one pulse train and the sampling grid they fix."""

    duration: float
    rate: float  # nominal blow rate, Hz
    a_rms: float
    a_hw: float
    seed: int
    jitter: float
    modes: tuple[tuple[float, float, float], ...]
    pulse_s: float
    subharmonic: float
    n_blows: int
    n: int  # samples per period
    fs: float  # synthesis rate: a whole number of samples per period keeps the lines at k / duration

    @property
    def f_blow(self) -> float:
        return self.n_blows / self.duration

    @property
    def period(self) -> float:
        return 1.0 / self.f_blow

    @property
    def f_split(self) -> float:
        return SPLIT_FACTOR * self.f_blow


def _checked(
    duration_s, blow_rate_hz, a_rms, a_hw, seed, jitter, sample_rate_hz, ringing, pulse_ms, subharmonic
) -> _PulseTrain:
    """The parameters of :func:`hav_sim.excitation.percussion.chipping_hammer`, checked in its order."""
    duration = _positive("duration_s", duration_s, "s")
    rate = _positive("blow_rate_hz", blow_rate_hz, "Hz")
    a_rms = _positive("a_rms", a_rms, "m/s^2")
    a_hw = _positive("a_hw", a_hw, "m/s^2")
    seed = _seed(seed)
    jit = _nonnegative("jitter", jitter)
    if jit > MAX_JITTER:
        raise HavSimError(f"jitter: got {_show(jitter)} (allowed: 0 <= jitter <= {MAX_JITTER:g})")
    fs_nominal = _positive("sample_rate_hz", sample_rate_hz, "Hz")
    modes = _ringing(ringing)
    pulse_s = _positive("pulse_ms", pulse_ms, "ms") * 1e-3
    sub = _nonnegative("subharmonic", subharmonic)
    if sub >= 1:
        raise HavSimError(f"subharmonic: got {_show(subharmonic)} (allowed: 0 <= subharmonic < 1)")
    n_blows = round(duration * rate)
    if n_blows < 2:
        raise HavSimError(
            f"duration_s: {duration:g} s holds {duration * rate:.3g} blows at {rate:g} Hz "
            f"(allowed: at least 2 blow periods, duration_s >= {1.5 / rate:.4g} s)"
        )
    n = round(duration * fs_nominal)
    p = _PulseTrain(duration, rate, a_rms, a_hw, seed, jit, modes, pulse_s, sub, n_blows, n, n / duration)
    _check_grid(p, fs_nominal, pulse_ms)
    return p


def _check_grid(p: _PulseTrain, fs_nominal: float, pulse_ms) -> None:
    """The synthesis rate leaves a high part, and the pulse fits a blow period and the grid."""
    if KEEP_FRACTION * p.fs <= p.f_split:
        raise HavSimError(
            f"sample_rate_hz: {fs_nominal:g} Hz keeps lines only up to {KEEP_FRACTION * p.fs:g} Hz "
            f"(allowed: > {p.f_split / KEEP_FRACTION:g} Hz, so that lines above 10 x blow rate = {p.f_split:g} Hz "
            "exist)"
        )
    if p.pulse_s > p.period / 2:
        raise HavSimError(
            f"pulse_ms: got {_show(pulse_ms)} (allowed: 0 < pulse_ms <= half a blow period = {500 * p.period:g} ms)"
        )
    if p.pulse_s * p.fs < MIN_PULSE_SAMPLES:
        raise HavSimError(
            f"pulse_ms: got {_show(pulse_ms)}, {p.pulse_s * p.fs:.3g} samples at {p.fs:g} Hz "
            f"(allowed: pulse_ms >= {1e3 * MIN_PULSE_SAMPLES / p.fs:g} ms, or a higher sample_rate_hz)"
        )


def _waveform(p: _PulseTrain) -> np.ndarray:
    """One period of the handle acceleration: impacts, ringing and recoil, at ``p.fs``."""
    rng = np.random.default_rng(p.seed)
    instants, strengths = _blow_train(p.n_blows, p.period, p.duration, p.jitter, p.subharmonic, rng)
    t = np.arange(p.n) / p.fs
    impacts = _impacts(t, p.fs, p.duration, instants, strengths, p.pulse_s, p.modes)
    impulse, moment = _blow_moments(p.pulse_s, p.modes)
    # the impact train's line level 2 f_b I below the modes sizes the piston recoil
    level = 2.0 * p.f_blow * impulse * float(np.mean(strengths))
    return impacts + _recoil(t, p.duration, instants, strengths * impulse, strengths * moment, RECOIL_GAIN * level)


def _calibrated_lines(p: _PulseTrain, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Lines of one period (DC and those above KEEP_FRACTION fs dropped), calibrated; and (A, B)."""
    spectrum = np.fft.rfft(y)
    k = np.arange(spectrum.size)
    keep = (k > 0) & (k < p.n / 2) & (k / p.duration <= KEEP_FRACTION * p.fs)
    freqs, x = k[keep] / p.duration, 2.0 * spectrum[keep] / p.n
    low = freqs < p.f_split * (1 - 1e-12)  # the 10th harmonic itself belongs to the high part
    x, scale_low, scale_high = _calibrate(
        freqs,
        x,
        low,
        p.a_rms,
        p.a_hw,
        who="chipping_hammer",
        low_name=f"lines below {p.f_split:g} Hz",
        high_name=f"lines at or above {p.f_split:g} Hz",
        shape="pulse shape",
        allowed="a_hw/a_rms in that range, or change pulse_ms, ringing or blow_rate_hz",
    )
    peak = _largest_line_hz(freqs, x, PEAK_SEARCH_HZ)
    if abs(peak - p.f_blow) > 0.5 / p.duration:
        raise HavSimError(
            f"chipping_hammer: the largest line below {PEAK_SEARCH_HZ:g} Hz is at {peak:g} Hz, not at the blow "
            f"rate {p.f_blow:g} Hz (allowed: parameters whose spectrum peaks at the blow rate; lower subharmonic, "
            f"or raise blow_rate_hz above {PEAK_SEARCH_HZ / SPLIT_FACTOR:g} Hz)"
        )
    return freqs, x, scale_low, scale_high


def _description(p: _PulseTrain, preset_name: str | None, scale_low: float, scale_high: float) -> dict:
    """The pulse train's provenance: preset or user parameters, grid, shape and calibration."""
    preset = None if preset_name is None else CHIPPING_HAMMER_PRESETS[preset_name]
    return {
        "kind": "chipping_hammer",
        "spectrum": "pulse",
        "preset": preset_name,
        "source": preset.source if preset else "user parameters",
        "tool": HAMMER_TOOL,
        "condition": None
        if preset is None
        else {k: v for k, v in asdict(preset).items() if k not in ("a_rms", "a_hw", "source")},
        "blow_rate_hz": p.f_blow,
        "blow_rate_nominal_hz": p.rate,
        "blows_per_min": 60.0 * p.f_blow,
        "n_blows": p.n_blows,
        "target": {"a_rms_m_s2": p.a_rms, "a_hw_m_s2": p.a_hw},
        "seed": p.seed,
        "duration_s": p.duration,
        "jitter": p.jitter,
        "pulse_ms": p.pulse_s * 1e3,
        "ringing": [list(m) for m in p.modes],
        "subharmonic": p.subharmonic,
        "recoil": {"gain": RECOIL_GAIN, "harmonics": list(RECOIL_HARMONICS)},
        "sample_rate_hz": p.fs,
        "f_split_hz": p.f_split,
        "scale_low": scale_low,
        "scale_high": scale_high,
    }


def _hammer(
    preset_name, duration_s, blow_rate_hz, a_rms, a_hw, seed, jitter, sample_rate_hz, ringing, pulse_ms, subharmonic
) -> Excitation:
    """:func:`hav_sim.excitation.percussion.chipping_hammer`, recording ``preset_name`` (None: user parameters)."""
    p = _checked(duration_s, blow_rate_hz, a_rms, a_hw, seed, jitter, sample_rate_hz, ringing, pulse_ms, subharmonic)
    freqs, x, scale_low, scale_high = _calibrated_lines(p, _waveform(p))
    description = _description(p, preset_name, scale_low, scale_high)
    return Excitation(HAMMER_KIND, freqs, x, p.duration, p.duration, description)
