"""Percussive and rotary power-tool handle accelerations: the chipping hammer and Table 5.7 tools.

Two parametric signals, both returned as :class:`hav_sim.excitation.Excitation` periodic
over the run (lines k / duration_s, no DC), so the virtual shaker uses them unchanged:

- :func:`chipping_hammer`: an electro-pneumatic chipping hammer (BOSCH 11313 EVS in
  Adewusi 2009, Ch. 5), synthesized blow by blow in the time domain: a half-sine impact
  pulse, the decaying ringing of the tool's modes, the housing's smooth recoil at the blow
  rate, alternating blow strengths (a sub-harmonic at half the blow rate) and seeded
  cycle-to-cycle jitter. Calibrated to a_rms and a_hw only.
- :func:`identified_hammer`: a blow train (seeded jitter, alternating strengths) whose
  line powers are a spectrum identified from published overall values
  (:mod:`hav_sim.fit.spectrum_id`): a_rms, a_hw and the VPA per substructure. The presets of
  the four conditions of Tables 5.1 and 5.6 (:data:`CHIPPING_HAMMER_PRESETS`) use the
  shipped identified spectra by default, the pulse train with ``spectrum = "pulse"``;
  :func:`identify_hammer` regenerates them (``hav-sim tool-spectrum``).
- :func:`tool_spectrum`: a band-limited spectral model of the tools of Table 5.7: lines at
  the operating frequency and its harmonics plus a flat broadband part
  (:data:`TOOL_PRESETS`).

The two parametric signals meet a_rms and a_hw (ISO 5349-1 W_h) at the same time, exactly on the discrete
phasors: the lines are split into two disjoint parts, a low (tonal) part scaled by A and
a high (broadband) part scaled by B, and since the parts share no line

    a_rms^2 = A^2 L_rms^2 + B^2 H_rms^2,    a_hw^2 = A^2 L_hw^2 + B^2 H_hw^2,

a 2x2 linear system in A^2 and B^2. A pair of targets is reachable exactly when the ratio
a_hw / a_rms lies strictly between the two parts' own ratios; otherwise one part would
need negative power and a one-line :class:`HavSimError` says which.

:func:`from_config` builds either from a scenario's ``[excitation]`` table
(``type = "chipping_hammer"`` or ``"tool"``).

Both kinds are listed in :data:`hav_sim.excitation.KINDS`; the analysis treats them as
deterministic excitations (their line powers are fixed by the pulse shape or preset).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from hav_sim.validate import count as _count
from hav_sim.validate import finite as _finite
from hav_sim.validate import is_real as _is_real
from hav_sim.validate import nonnegative as _nonnegative
from hav_sim.validate import positive as _positive
from hav_sim.validate import seed as _seed
from hav_sim.validate import show as _show
from hav_sim.fit import spectrum_id
from hav_sim.errors import HavSimError
from hav_sim.excitation.phasors import KEEP_FRACTION, Excitation, config_kind
from hav_sim.spectral.weighting import w_h

HAMMER_KIND = "chipping_hammer"
TOOL_KIND = "tool"

# The thesis hammer's speed range (models_mjcf/README.md, "Chipping hammer and tools").
BLOWS_PER_MIN_RANGE = (1300.0, 2600.0)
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

HAMMER_SOURCE = "Adewusi 2009, Table 5.1"
TOOL_SOURCE = "Adewusi 2009, Table 5.7"
HAMMER_TOOL = "BOSCH 11313 EVS electro-pneumatic chipping hammer"


# --------------------------------------------------------------------------- presets


@dataclass(frozen=True)
class HammerPreset:
    """One chipping-hammer condition of Table 5.1.

    Attributes
    ----------
    blow_rate_hz : float
        Measured operating (blow) frequency, Hz.
    dial : int
        Speed dial setting of the BOSCH 11313 EVS.
    speed : str
        ``"low"`` or ``"high"``.
    push_n : float
        Push force, N.
    a_rms, a_hw : float
        Unweighted and W_h-weighted rms handle acceleration, m/s^2.
    total_vpa_mw : float
        The thesis's total VPA of the bent arm under this condition (Tables 5.5-5.6),
        for comparison only.
    source : str
        Where the levels come from.
    """

    blow_rate_hz: float
    dial: int
    speed: str
    push_n: float
    a_rms: float
    a_hw: float
    total_vpa_mw: float
    source: str = HAMMER_SOURCE


@dataclass(frozen=True)
class ToolPreset:
    """One tool of Table 5.7.

    Attributes
    ----------
    operating_hz : float
        Operating frequency, Hz.
    a_hw, a_rms : float
        W_h-weighted and unweighted rms handle acceleration, m/s^2.
    broadband : (float, float)
        Band of the flat broadband part, Hz. Table 5.7 gives no spectra; the band is
        chosen so that the two targets are reachable with margin (a flat band's
        a_hw / a_rms is fixed by its edges; see the module docstring).
    label : str
        The tool's name in Table 5.7.
    source : str
        Where the levels come from.
    """

    operating_hz: float
    a_hw: float
    a_rms: float
    broadband: tuple[float, float]
    label: str
    source: str = TOOL_SOURCE


#: Preset name -> the published condition (:data:`hav_sim.fit.spectrum_id.TARGETS`) it stands for.
PRESET_CONDITIONS = {
    "low_78N": "low_speed_78N",
    "low_118N": "low_speed_118N",
    "high_78N": "high_speed_78N",
    "high_118N": "high_speed_118N",
}
_DIALS = {"low": 3, "high": 6}  # speed dial settings of the two measured speeds (Sec. 5.2.1)


def _hammer_preset(condition: str) -> HammerPreset:
    t = spectrum_id.TARGETS[condition]
    speed = condition.split("_")[0]
    total = spectrum_id.TABLE_5_6_TOTAL_MW[condition]
    return HammerPreset(t.blow_rate_hz, _DIALS[speed], speed, float(t.push_n), t.a_rms, t.a_hw, total)


CHIPPING_HAMMER_PRESETS: dict[str, HammerPreset] = {
    name: _hammer_preset(condition) for name, condition in PRESET_CONDITIONS.items()
}

# Broadband bands (the only choice made here; Table 5.7 gives levels only). With six
# harmonics of amplitude 1/h the tonal part's a_hw / a_rms is about 0.32, 0.18, 0.20,
# 0.05 and 0.19 for the five tools; a flat band's ratio falls as its edges rise. The
# targets' ratios 0.079, 0.217, 0.027, 0.033 and 0.096 need, respectively: a band from
# 20 Hz (0.072); a low band up to 300 Hz (0.265: the zip gun's ratio exceeds even
# |W_h| at its 78 Hz fundamental, so it must have strong content below it); bands from
# 200 Hz (0.021) for the sander and the die grinder; and the default 10-2500 Hz (0.092).
TOOL_PRESETS: dict[str, ToolPreset] = {
    "impact_wrench": ToolPreset(43.75, 4.71, 59.42, (20.0, 2500.0), "impact wrench"),
    "zip_gun": ToolPreset(78.13, 8.68, 39.91, (10.0, 300.0), "zip gun"),
    "sander": ToolPreset(68.16, 1.31, 47.71, (200.0, 2500.0), "sander"),
    "die_grinder": ToolPreset(264.8, 1.85, 55.64, (200.0, 2500.0), "die grinder"),
    "air_ratchet": ToolPreset(72.16, 2.19, 22.71, (10.0, 2500.0), "air ratchet"),
}


# --------------------------------------------------------------------------- helpers


def blow_rate_from_speed(blows_per_min: float) -> float:
    """Blow rate in Hz of a BOSCH 11313 EVS speed given in blows per minute.

    Parameters
    ----------
    blows_per_min : float
        1300 to 2600 blows/min, the tool's range.

    Returns
    -------
    float
        blows_per_min / 60, Hz.

    Raises
    ------
    HavSimError
        Outside 1300-2600 blows/min, or not a number.

    Examples
    --------
    >>> round(blow_rate_from_speed(1300), 2)
    21.67
    """
    lo, hi = BLOWS_PER_MIN_RANGE
    allowed = f"{lo:g} to {hi:g} blows/min, the BOSCH 11313 EVS range"
    bpm = _finite("blows_per_min", blows_per_min, allowed)
    if not lo <= bpm <= hi:
        raise HavSimError(f"blows_per_min: got {_show(blows_per_min)} (allowed: {allowed})")
    return bpm / 60.0


def _preset(table: dict, name: Any, what: str) -> Any:
    if not isinstance(name, str) or name not in table:
        raise HavSimError(f"preset: got {_show(name)} for {what} (allowed: {', '.join(table)})")
    return table[name]


def _pair(name: str, value: Any) -> tuple[float, float]:
    """A band (f1, f2) in Hz with 0 < f1 < f2."""
    allowed = "[f1, f2] in Hz with 0 < f1 < f2"
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
        raise HavSimError(f"{name}: got {_show(value)} (allowed: {allowed})")
    f1, f2 = (_finite(name, f, allowed) for f in value)
    if not 0 < f1 < f2:
        raise HavSimError(f"{name}: got {_show(list(value))} (allowed: {allowed})")
    return f1, f2


def _ringing(value: Any) -> tuple[tuple[float, float, float], ...]:
    """Tool modes as ((freq_hz, damping_ratio, relative_amplitude), ...), validated."""
    allowed = "a list of [freq_hz > 0, 0 < damping_ratio < 1, relative_amplitude >= 0] triples"
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise HavSimError(f"ringing: got {_show(value)} (allowed: {allowed})")
    modes = []
    for mode in value:
        if (
            isinstance(mode, (str, bytes))
            or not hasattr(mode, "__len__")
            or len(mode) != 3
            or not all(_is_real(v) and math.isfinite(float(v)) for v in mode)
        ):
            raise HavSimError(f"ringing: got {_show(mode)} (allowed: {allowed})")
        f, zeta, rel = (float(v) for v in mode)
        if not (f > 0 and 0 < zeta < 1 and rel >= 0):
            raise HavSimError(f"ringing: got {_show(list(mode))} (allowed: {allowed})")
        modes.append((f, zeta, rel))
    return tuple(modes)


def _parts_ratio(freqs: np.ndarray, phasors: np.ndarray) -> tuple[float, float]:
    """Mean-square (unweighted, W_h-weighted) of a set of lines, (m/s^2)^2."""
    p = np.abs(phasors) ** 2 / 2.0
    return float(p.sum()), float((np.abs(w_h(freqs)) ** 2 * p).sum())


def _calibrate(
    freqs: np.ndarray,
    phasors: np.ndarray,
    low: np.ndarray,
    a_rms: float,
    a_hw: float,
    *,
    who: str,
    low_name: str,
    high_name: str,
    shape: str,
    allowed: str,
) -> tuple[np.ndarray, float, float]:
    """Scale the low lines by A and the others by B so that a_rms and a_hw hold exactly.

    Returns the scaled phasors and (A, B). For the error message: ``who`` starts it, the
    names describe the two parts, ``shape`` what cannot reach the targets and
    ``allowed`` what to change.
    """
    l_rms2, l_hw2 = _parts_ratio(freqs[low], phasors[low])
    h_rms2, h_hw2 = _parts_ratio(freqs[~low], phasors[~low])
    ratio = a_hw / a_rms
    r_low = math.sqrt(l_hw2 / l_rms2) if l_rms2 > 0 else float("nan")
    r_high = math.sqrt(h_hw2 / h_rms2) if h_rms2 > 0 else float("nan")
    det = l_rms2 * h_hw2 - l_hw2 * h_rms2
    a2 = b2 = -1.0
    # Cramer's rule; the determinant vanishes only if both parts have the same ratio
    if l_rms2 > 0 and h_rms2 > 0 and det != 0.0:
        a2 = (a_rms**2 * h_hw2 - a_hw**2 * h_rms2) / det
        b2 = (l_rms2 * a_hw**2 - l_hw2 * a_rms**2) / det
    if not (a2 > 0 and b2 > 0):
        if det == 0.0 or not (l_rms2 > 0 and h_rms2 > 0):
            why = f"the {low_name} and the {high_name} have the same a_hw/a_rms (or one is empty)"
        else:
            part = low_name if not a2 > 0 else high_name
            why = f"else the {part} would need negative power"
        raise HavSimError(
            f"{who}: a_rms/a_hw = {a_rms:g}/{a_hw:g} m/s^2 cannot be reached with this {shape}; "
            f"a_hw/a_rms = {ratio:.4g} must lie strictly between that of the {low_name} ({r_low:.4g}) "
            f"and that of the {high_name} ({r_high:.4g}), {why} (allowed: {allowed})"
        )
    scale = np.where(low, math.sqrt(a2), math.sqrt(b2))
    return phasors * scale, math.sqrt(a2), math.sqrt(b2)


def _largest_line_hz(freqs: np.ndarray, phasors: np.ndarray, below_hz: float) -> float:
    sel = freqs < below_hz
    return float(freqs[sel][np.argmax(np.abs(phasors[sel]))])


# --------------------------------------------------------------------------- chipping hammer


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


def chipping_hammer(
    duration_s: float,
    *,
    blow_rate_hz: float,
    a_rms: float,
    a_hw: float,
    seed: int,
    jitter: float = 0.02,
    sample_rate_hz: float = 20000.0,
    ringing: Any = ((1400.0, 0.04, 1.0), (3100.0, 0.03, 0.5)),
    pulse_ms: float = 0.6,
    subharmonic: float = 0.15,
) -> Excitation:
    """Handle acceleration of an electro-pneumatic chipping hammer, periodic over the run.

    Each blow is a half-sine impact pulse of width ``pulse_ms`` followed by the decaying
    ringing of the tool's modes; the housing adds a smooth recoil at the blow rate and
    its first two harmonics, blow strengths alternate (the sub-harmonic at half the blow
    rate), and blow instants and strengths jitter from cycle to cycle. The signal is
    synthesized at ``sample_rate_hz``, real-FFT'd over the duration, DC and lines above
    0.45 sample_rate_hz dropped, then calibrated to both targets exactly.

    Parameters
    ----------
    duration_s : float
        Duration and period, s; at least two blows long.
    blow_rate_hz : float
        Nominal blow rate, Hz. round(duration_s * blow_rate_hz) blows fit the period,
        so the effective rate is that count / duration_s (the nominal period is
        re-scaled to make the signal periodic); it is the description's ``blow_rate_hz``.
    a_rms, a_hw : float
        Unweighted and ISO 5349-1 W_h-weighted rms, m/s^2; both met to rounding.
    seed : int
        Seed of the numpy Generator for the jitter.
    jitter : float
        Relative cycle-to-cycle jitter, 0 <= jitter <= 0.1: blow instants get a normal
        offset with std jitter / blow rate, blow strengths a relative one with std
        jitter (both clipped at 3 std so blows never swap order).
    sample_rate_hz : float
        Synthesis rate, Hz; adjusted so the duration is a whole number of samples. The
        lines reach 0.45 of it, so for a scenario logged at ``output_rate_hz`` pass at
        most that rate (the output grid needs every line below its Nyquist frequency).
    ringing : sequence of (freq_hz, damping_ratio, relative_amplitude)
        Tool modes excited by each blow: rel * exp(-zeta w_n tau) sin(w_d tau) from the
        blow instant, rel relative to the pulse's peak.
    pulse_ms : float
        Width of the half-sine impact pulse, ms; at most half a blow period and at
        least 4 samples.
    subharmonic : float
        Relative strength alternation, 0 <= subharmonic < 1: blow strengths 1 +-
        subharmonic (impacts and their momentum return; the piston recoil does not
        alternate). It puts a line at half the blow rate of about 0.2 x subharmonic of
        the blow-rate line (0.03 at the default 0.15); with an odd blow count it is
        split over the two lines next to half the blow rate.

    Returns
    -------
    Excitation
        Period and duration ``duration_s``; ``kind`` is ``HAMMER_KIND``. The description
        holds kind ``"chipping_hammer"``, preset, source, blow rates, targets, seed,
        shape parameters and the calibration factors.

    Raises
    ------
    HavSimError
        Bad parameters; targets that this pulse shape cannot reach (a_hw / a_rms must
        lie between that of the lines at or above 10 x blow rate and that of the lines
        below); or a shape whose largest line below 200 Hz is not the blow-rate line.

    Notes
    -----
    Calibration: the lines below f_split = 10 x blow rate (recoil, blow harmonics,
    sub-harmonics, jitter noise) are scaled by A, the rest (the pulse's high harmonics
    and the ringing) by B; the two parts share no line, so a_rms^2 and a_hw^2 are
    linear in A^2 and B^2 and both targets hold exactly. The low part is scaled as a
    whole, so its shape, and with it the recoil-made peak at the blow rate, survives.
    """
    return _hammer(
        None, duration_s, blow_rate_hz, a_rms, a_hw, seed, jitter, sample_rate_hz, ringing, pulse_ms, subharmonic
    )


def _hammer(
    preset_name, duration_s, blow_rate_hz, a_rms, a_hw, seed, jitter, sample_rate_hz, ringing, pulse_ms, subharmonic
) -> Excitation:
    """:func:`chipping_hammer`, recording ``preset_name`` (None: user parameters)."""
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
    f_blow = n_blows / duration
    period = 1.0 / f_blow
    n = round(duration * fs_nominal)
    fs = n / duration  # a whole number of samples per period keeps the lines at k / duration
    f_split = SPLIT_FACTOR * f_blow
    if KEEP_FRACTION * fs <= f_split:
        raise HavSimError(
            f"sample_rate_hz: {fs_nominal:g} Hz keeps lines only up to {KEEP_FRACTION * fs:g} Hz "
            f"(allowed: > {f_split / KEEP_FRACTION:g} Hz, so that lines above 10 x blow rate = {f_split:g} Hz exist)"
        )
    if pulse_s > period / 2:
        raise HavSimError(
            f"pulse_ms: got {_show(pulse_ms)} (allowed: 0 < pulse_ms <= half a blow period = {500 * period:g} ms)"
        )
    if pulse_s * fs < MIN_PULSE_SAMPLES:
        raise HavSimError(
            f"pulse_ms: got {_show(pulse_ms)}, {pulse_s * fs:.3g} samples at {fs:g} Hz "
            f"(allowed: pulse_ms >= {1e3 * MIN_PULSE_SAMPLES / fs:g} ms, or a higher sample_rate_hz)"
        )

    rng = np.random.default_rng(seed)
    instants, strengths = _blow_train(n_blows, period, duration, jit, sub, rng)
    t = np.arange(n) / fs
    impacts = _impacts(t, fs, duration, instants, strengths, pulse_s, modes)
    # each blow's impulse I and first moment M about its instant, per unit strength:
    # the half-sine's 2 w / pi and (2 w / pi)(w / 2), each mode's integrals of
    # rel e^{-zeta w_n tau} sin(w_d tau): rel w_d / w_n^2 and rel 2 zeta w_n w_d / w_n^4
    impulse = 2.0 * pulse_s / np.pi
    moment = impulse * pulse_s / 2.0
    for f, zeta, rel in modes:
        wn = 2.0 * np.pi * f
        wd = wn * math.sqrt(1.0 - zeta**2)
        impulse += rel * wd / wn**2
        moment += rel * 2.0 * zeta * wn * wd / wn**4
    # the impact train's line level 2 f_b I below the modes sizes the piston recoil
    level = 2.0 * f_blow * impulse * float(np.mean(strengths))
    y = impacts + _recoil(t, duration, instants, strengths * impulse, strengths * moment, RECOIL_GAIN * level)

    spectrum = np.fft.rfft(y)
    k = np.arange(spectrum.size)
    keep = (k > 0) & (k < n / 2) & (k / duration <= KEEP_FRACTION * fs)
    freqs, x = k[keep] / duration, 2.0 * spectrum[keep] / n
    low = freqs < f_split * (1 - 1e-12)  # the 10th harmonic itself belongs to the high part
    x, scale_low, scale_high = _calibrate(
        freqs,
        x,
        low,
        a_rms,
        a_hw,
        who="chipping_hammer",
        low_name=f"lines below {f_split:g} Hz",
        high_name=f"lines at or above {f_split:g} Hz",
        shape="pulse shape",
        allowed="a_hw/a_rms in that range, or change pulse_ms, ringing or blow_rate_hz",
    )
    peak = _largest_line_hz(freqs, x, PEAK_SEARCH_HZ)
    if abs(peak - f_blow) > 0.5 / duration:
        raise HavSimError(
            f"chipping_hammer: the largest line below {PEAK_SEARCH_HZ:g} Hz is at {peak:g} Hz, not at the blow "
            f"rate {f_blow:g} Hz (allowed: parameters whose spectrum peaks at the blow rate; lower subharmonic, "
            f"or raise blow_rate_hz above {PEAK_SEARCH_HZ / SPLIT_FACTOR:g} Hz)"
        )

    preset = None if preset_name is None else CHIPPING_HAMMER_PRESETS[preset_name]
    description = {
        "kind": "chipping_hammer",
        "spectrum": "pulse",
        "preset": preset_name,
        "source": preset.source if preset else "user parameters",
        "tool": HAMMER_TOOL,
        "condition": None
        if preset is None
        else {k: v for k, v in asdict(preset).items() if k not in ("a_rms", "a_hw", "source")},
        "blow_rate_hz": f_blow,
        "blow_rate_nominal_hz": rate,
        "blows_per_min": 60.0 * f_blow,
        "n_blows": n_blows,
        "target": {"a_rms_m_s2": a_rms, "a_hw_m_s2": a_hw},
        "seed": seed,
        "duration_s": duration,
        "jitter": jit,
        "pulse_ms": pulse_s * 1e3,
        "ringing": [list(m) for m in modes],
        "subharmonic": sub,
        "recoil": {"gain": RECOIL_GAIN, "harmonics": list(RECOIL_HARMONICS)},
        "sample_rate_hz": fs,
        "f_split_hz": f_split,
        "scale_low": scale_low,
        "scale_high": scale_high,
    }
    return Excitation(HAMMER_KIND, freqs, x, duration, duration, description)


SPECTRA = ("identified", "pulse")
_PULSE_SHAPE = {"sample_rate_hz": 20000.0, "ringing": ((1400.0, 0.04, 1.0), (3100.0, 0.03, 0.5)), "pulse_ms": 0.6}


def chipping_hammer_preset(
    name: str,
    duration_s: float,
    seed: int,
    *,
    spectrum: str = "identified",
    jitter: float = 0.02,
    subharmonic: float = 0.15,
    **pulse_shape: Any,
) -> Excitation:
    """A Table 5.1 chipping-hammer condition (:data:`CHIPPING_HAMMER_PRESETS`).

    Parameters
    ----------
    name : str
        ``"low_78N"``, ``"low_118N"``, ``"high_78N"`` or ``"high_118N"``.
    duration_s : float
        Duration and period, s.
    seed : int
        Jitter seed.
    spectrum : str
        ``"identified"`` (default): a blow train carrying the condition's identified
        spectrum (:func:`identified_hammer`, ``models_mjcf/chipping_hammer/spectra``), which
        reproduces Table 5.6's VPA as well as a_rms and a_hw. ``"pulse"``: the parametric
        pulse train (:func:`chipping_hammer`), which meets a_rms and a_hw only.
    jitter, subharmonic
        Cycle-to-cycle jitter and blow-strength alternation.
    **pulse_shape
        ``sample_rate_hz``, ``ringing``, ``pulse_ms`` of :func:`chipping_hammer`; the last
        two with ``spectrum = "pulse"`` only. For the identified spectrum
        ``sample_rate_hz`` is checked only: its lines (up to 1 kHz) must lie below 0.45 of it.

    Returns
    -------
    Excitation
        Blow rate and a_rms, a_hw of the preset (the identified spectrum's: within 0.2 %
        of Table 5.1; the pulse train's: exact).

    Examples
    --------
    >>> exc = chipping_hammer_preset("high_78N", 8.0, 1)
    >>> exc.description["spectrum"], round(exc.a_rms, 2), round(exc.a_hw, 2)
    ('identified', 41.33, 8.86)
    """
    p = _preset(CHIPPING_HAMMER_PRESETS, name, "chipping_hammer")
    if spectrum not in SPECTRA:
        raise HavSimError(f"spectrum: got {_show(spectrum)} (allowed: {', '.join(SPECTRA)})")
    for key in pulse_shape:
        if key not in _PULSE_SHAPE:
            raise TypeError(f"chipping_hammer_preset() got an unexpected keyword argument {key!r}")
    if spectrum == "pulse":
        shape = {**_PULSE_SHAPE, **pulse_shape}
        return _hammer(
            name, duration_s, p.blow_rate_hz, p.a_rms, p.a_hw, seed, jitter, shape["sample_rate_hz"],
            shape["ringing"], shape["pulse_ms"], subharmonic,
        )  # fmt: skip
    rate = pulse_shape.pop("sample_rate_hz", None)
    if pulse_shape:
        key = next(iter(pulse_shape))
        raise HavSimError(f"{key}: a pulse-train shape parameter (allowed: only with spectrum = 'pulse')")
    identified = spectrum_id.load_identified(PRESET_CONDITIONS[name])
    if rate is not None and identified.band_hz[1] >= KEEP_FRACTION * _positive("sample_rate_hz", rate, "Hz"):
        raise HavSimError(
            f"sample_rate_hz: got {_show(rate)}; the identified spectrum reaches {identified.band_hz[1]:g} Hz "
            f"(allowed: > {identified.band_hz[1] / KEEP_FRACTION:g} Hz)"
        )
    return identified_hammer(identified, duration_s, seed, jitter=jitter, subharmonic=subharmonic, preset_name=name)


# --------------------------------------------------------------------------- identified spectra

PRIOR_PERIOD_S = 8.0  # the pulse-train prior's period (rounded to whole blow pairs)
PRIOR_SEED = 1
PRIORS = ("pulse", "none")


def pulse_prior(targets: spectrum_id.Targets) -> tuple[np.ndarray, np.ndarray]:
    """The parametric pulse train at the targets' blow rate and levels: (line Hz, mean squares).

    The shape prior of :func:`identify_hammer`: :func:`chipping_hammer` with its default
    shape, seed 1, over a period of about 8 s that holds whole blow pairs (so that its
    blow harmonics and sub-harmonics fall on the identification's lines).

    Raises
    ------
    HavSimError
        If the pulse shape cannot reach the targets' a_hw / a_rms (then fit without a prior).
    """
    fb = spectrum_id.check_targets(targets).blow_rate_hz
    period = 2 * max(1, round(PRIOR_PERIOD_S * fb / 2)) / fb
    try:
        exc = chipping_hammer(period, blow_rate_hz=fb, a_rms=targets.a_rms, a_hw=targets.a_hw, seed=PRIOR_SEED)
    except HavSimError as exc:
        raise HavSimError(f"prior: the pulse train cannot serve as prior ({exc}); allowed: prior 'none'") from None
    return exc.frequencies_hz, np.abs(exc.phasors) ** 2 / 2.0


def identify_hammer(
    targets: spectrum_id.Targets,
    asm,
    *,
    prior: str = "pulse",
    regularization: float = spectrum_id.DEFAULT_REGULARIZATION,
    weights: dict | None = None,
) -> spectrum_id.Identified:
    """:func:`hav_sim.fit.spectrum_id.identify` with the pulse-train prior (or none).

    Parameters
    ----------
    targets : spectrum_id.Targets
    asm : hav_sim.model.assembly.Assembly
        Handle-driven hand-arm model the VPA targets refer to.
    prior : str
        ``"pulse"`` (:func:`pulse_prior`) or ``"none"`` (plain NNLS).
    regularization, weights
        As :func:`hav_sim.fit.spectrum_id.identify`.

    Examples
    --------
    >>> from hav_sim.model import assembly
    >>> s = identify_hammer(spectrum_id.TARGETS["high_speed_118N"], assembly.handle_driven("bent_arm"))
    >>> s.method["prior"], abs(s.residuals()["total"]["residual"]) < 0.05
    ('pulse train (hav_sim.excitation.percussion.chipping_hammer defaults, seed 1)', True)
    """
    if prior not in PRIORS:
        raise HavSimError(f"prior: got {_show(prior)} (allowed: {', '.join(PRIORS)})")
    spectrum_id.check_targets(targets, list(asm.annotations.substructures), asm.name)
    shape = pulse_prior(targets) if prior == "pulse" else None
    label = f"pulse train (hav_sim.excitation.percussion.chipping_hammer defaults, seed {PRIOR_SEED})"
    return spectrum_id.identify(
        targets, asm, weights=weights, prior=shape, prior_label=label, regularization=regularization
    )


def _blow_phases(k: np.ndarray, period: float, n_blows: int, jitter: float, alternation: float, rng) -> np.ndarray:
    """Phases of the jittered, alternating blow train sum_n s_n delta(t - t_n) at lines k / period.

    Blow n lands at t_n = (n + jitter u_n) period / n_blows with strength
    s_n = (1 + alternation (-1)^n)(1 + jitter v_n), u and v standard normal clipped at
    3 std: the blow harmonics come out in phase at the blows, the odd multiples of half
    the blow rate in phase at the stronger (even) blows, and the lines in between with the
    phases the jitter gives them.
    """
    u = np.clip(rng.standard_normal(n_blows), -JITTER_CLIP, JITTER_CLIP)
    v = np.clip(rng.standard_normal(n_blows), -JITTER_CLIP, JITTER_CLIP)
    n = np.arange(n_blows)
    instants = (n + jitter * u) / n_blows  # in periods
    strengths = (1.0 + alternation * (-1.0) ** n) * (1.0 + jitter * v)
    out = np.empty(k.size, dtype=complex)
    chunk = max(1, _BLOCK_ELEMENTS // n_blows)
    for i0 in range(0, k.size, chunk):
        kk = k[i0 : i0 + chunk]
        out[i0 : i0 + chunk] = np.exp(-2j * np.pi * np.outer(kk, instants)) @ strengths
    return np.exp(1j * np.angle(out))


def _free_bin_near(k0: int, n_pairs: int) -> int:
    """The bin nearest to k0 (>= 1) that is not a line bin m n_pairs."""
    for d in range(n_pairs + 1):
        for k in (k0 - d, k0 + d):
            if k >= 1 and k % n_pairs != 0:
                return k
    raise AssertionError("unreachable: n_pairs + 1 consecutive bins hold a free one")  # pragma: no cover


def _identified_lines(s: spectrum_id.Identified, period: float, n_pairs: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Line bins k (of 1 / period) and their mean squares, and how many floor bands were moved.

    The spectrum's lines go on the bins m n_pairs; each floor band's power is spread
    evenly over its other bins. A band too narrow for the line spacing 1 / period to hold
    a free bin (a short run) gives its power to the free bin nearest to its centre.
    """
    m = np.round(s.line_hz / (s.blow_rate_hz / 2.0)).astype(np.int64)
    k_lo = np.ceil(s.band_lo_hz * period - 1e-9).astype(np.int64)
    k_hi = np.ceil(s.band_hi_hz * period - 1e-9).astype(np.int64)
    acc = np.zeros(int(max(k_hi.max(), m.max() * n_pairs)) + n_pairs + 2)
    np.add.at(acc, m * n_pairs, s.line_ms)
    moved = 0
    for b, (a, c) in enumerate(zip(k_lo, k_hi)):
        power = s.floor_psd[b] * (s.band_hi_hz[b] - s.band_lo_hz[b])
        k = np.arange(a, c)
        k = k[k % n_pairs != 0]
        if power > 0 and k.size == 0:
            k, moved = np.array([_free_bin_near(round(s.band_centre_hz[b] * period), n_pairs)]), moved + 1
        acc[k] += power / max(k.size, 1)
    k = np.flatnonzero(acc > 0)
    return k, acc[k], moved


def identified_hammer(
    s: spectrum_id.Identified,
    duration_s: float,
    seed: int,
    *,
    jitter: float = 0.02,
    subharmonic: float = 0.15,
    preset_name: str | None = None,
) -> Excitation:
    """A blow train that carries an identified spectrum, periodic over the run.

    The magnitudes are the identified spectrum's: every line at m f_b / 2 with its
    identified power, and each floor band's power spread evenly over the other lines
    k / duration_s inside it (an exactly flat floor; in a run too short for a band to
    hold such a line, the band's power goes to the free line nearest to its centre, and
    the description's ``floor_bands_moved`` counts them). The phases are those of a seeded
    blow train (:func:`_blow_phases`): blows at the blow rate with cycle-to-cycle timing
    and strength jitter, strengths alternating 1 +- subharmonic, so the signal keeps the
    impact character (pulses at the blows, the stronger every other one) while its
    spectrum, a_rms, a_hw and VPA are the identified ones up to the floor's sampling.

    Parameters
    ----------
    s : hav_sim.fit.spectrum_id.Identified
        The spectrum (:func:`hav_sim.fit.spectrum_id.load_identified`).
    duration_s : float
        Duration and period, s. It must hold a whole number of blow pairs: the blow rate
        is re-scaled to 2 round(duration_s f_b / 2) / duration_s (exact for 8 s at 30.5
        and 43.75 Hz), moving the lines with it.
    seed : int
        Seed of the jitter.
    jitter : float
        Relative cycle-to-cycle jitter, 0 to 0.1 (timing in blow periods and strength).
    subharmonic : float
        Alternation of blow strengths, 0 <= subharmonic < 1 (sets phases only; the line
        powers are the identified ones).
    preset_name : str, optional
        Recorded in the description.

    Returns
    -------
    Excitation
        ``kind = "chipping_hammer"``, period and duration ``duration_s``.

    Examples
    --------
    >>> exc = identified_hammer(spectrum_id.load_identified("low_speed_78N"), 8.0, seed=1)
    >>> round(exc.a_rms, 2), round(exc.a_hw, 2), exc.description["n_blows"]
    (23.49, 4.56, 244)
    """
    duration = _positive("duration_s", duration_s, "s")
    seed = _seed(seed)
    jit = _nonnegative("jitter", jitter, maximum=MAX_JITTER)
    sub = _nonnegative("subharmonic", subharmonic)
    if sub >= 1:
        raise HavSimError(f"subharmonic: got {_show(subharmonic)} (allowed: 0 <= subharmonic < 1)")
    n_pairs = round(duration * s.blow_rate_hz / 2.0)
    if n_pairs < 1:
        raise HavSimError(
            f"duration_s: {duration:g} s holds no blow pair at {s.blow_rate_hz:g} Hz "
            f"(allowed: duration_s >= {1.5 / s.blow_rate_hz:.4g} s)"
        )
    k, ms, moved = _identified_lines(s, duration, n_pairs)
    phases = _blow_phases(k, duration, 2 * n_pairs, jit, sub, np.random.default_rng(seed))
    x = np.sqrt(2.0 * ms) * phases
    description = _identified_description(s, duration, n_pairs, seed, jit, sub, preset_name)
    description["floor_bands_moved"] = moved
    return Excitation(HAMMER_KIND, k / duration, x, duration, duration, description)


def _identified_description(s, duration, n_pairs, seed, jitter, sub, preset_name) -> dict:
    t = s.targets
    return {
        "kind": "chipping_hammer",
        "spectrum": "identified",
        "preset": preset_name,
        "condition": s.name,
        "source": t.source,
        "tool": HAMMER_TOOL,
        "blow_rate_hz": 2 * n_pairs / duration,
        "blow_rate_nominal_hz": s.blow_rate_hz,
        "n_blows": 2 * n_pairs,
        "target": {"a_rms_m_s2": t.a_rms, "a_hw_m_s2": t.a_hw},
        "identified": {"a_rms_m_s2": s.a_rms, "a_hw_m_s2": s.a_hw, "band_hz": list(s.band_hz)},
        "model": s.model.get("hand_arm"),
        "method": s.method.get("solver"),
        "provenance": s.provenance,
        "seed": seed,
        "duration_s": duration,
        "jitter": jitter,
        "subharmonic": sub,
    }


# --------------------------------------------------------------------------- tools


def tool_spectrum(
    duration_s: float,
    *,
    operating_hz: float,
    a_hw: float,
    a_rms: float,
    seed: int,
    harmonics: int = 6,
    broadband: Any = (10.0, 2500.0),
) -> Excitation:
    """Band-limited spectral model of a power tool: tonal lines plus flat broadband.

    Parameters
    ----------
    duration_s : float
        Duration and period, s.
    operating_hz : float
        Operating frequency, Hz; placed on the nearest line round(operating_hz x
        duration_s) / duration_s (the description's ``operating_hz``).
    a_hw, a_rms : float
        W_h-weighted and unweighted rms, m/s^2; both met to rounding.
    seed : int
        Seed of the numpy Generator for all phases.
    harmonics : int
        Number of tonal lines h x operating frequency, h = 1..harmonics, amplitudes 1/h
        before calibration, uniform random phases.
    broadband : (float, float)
        Band of the broadband part, Hz: every other line in it, flat amplitude (an
        exactly flat PSD) and uniform random phases (a random-phase multisine, close to
        Gaussian for many lines).

    Returns
    -------
    Excitation
        Period and duration ``duration_s``; ``kind`` is ``TOOL_KIND``. The description
        holds kind ``"tool"``, preset, source, frequencies, targets, seed, band and the
        calibration factors.

    Raises
    ------
    HavSimError
        Bad parameters, or targets that cannot be reached: a_hw / a_rms must lie strictly
        between that of the tonal lines and that of the broadband part (which depends on
        the band's edges only); the message says which part would need negative power.
    """
    return _tool(None, duration_s, operating_hz, a_hw, a_rms, seed, harmonics, broadband)


def _tool(preset_name, duration_s, operating_hz, a_hw, a_rms, seed, harmonics, broadband) -> Excitation:
    """:func:`tool_spectrum`, recording ``preset_name`` (None: user parameters)."""
    duration = _positive("duration_s", duration_s, "s")
    f_op_nominal = _positive("operating_hz", operating_hz, "Hz")
    a_hw = _positive("a_hw", a_hw, "m/s^2")
    a_rms = _positive("a_rms", a_rms, "m/s^2")
    seed = _seed(seed)
    n_harm = _count("harmonics", harmonics, 1)
    band = _pair("broadband", broadband)
    k_op = round(f_op_nominal * duration)
    if k_op < 1:
        raise HavSimError(
            f"operating_hz: got {_show(operating_hz)} (allowed: >= {0.5 / duration:g} Hz, one line 1/duration_s)"
        )
    tonal = k_op * np.arange(1, n_harm + 1)
    k1 = max(1, math.ceil(band[0] * duration * (1 - 1e-12)))
    k2 = math.floor(band[1] * duration * (1 + 1e-12))
    broad = np.setdiff1d(np.arange(k1, k2 + 1), tonal)  # disjoint parts: the calibration needs it
    if broad.size == 0:
        raise HavSimError(
            f"broadband: {band[0]:g}-{band[1]:g} Hz holds no line k/{duration:g} s besides the tonal ones "
            f"(allowed: a band wider than the line spacing {1 / duration:g} Hz)"
        )
    rng = np.random.default_rng(seed)
    tonal_x = np.exp(1j * rng.uniform(-np.pi, np.pi, n_harm)) / np.arange(1, n_harm + 1)
    broad_x = np.exp(1j * rng.uniform(-np.pi, np.pi, broad.size))
    bins = np.concatenate([tonal, broad])
    order = np.argsort(bins)
    freqs = bins[order] / duration
    x = np.concatenate([tonal_x, broad_x])[order]
    low = np.concatenate([np.ones(n_harm, bool), np.zeros(broad.size, bool)])[order]
    f_op = k_op / duration
    x, scale_tonal, scale_broad = _calibrate(
        freqs,
        x,
        low,
        a_rms,
        a_hw,
        who="tool",
        low_name=f"tonal lines ({n_harm} x {f_op:g} Hz)",
        high_name=f"broadband part ({band[0]:g}-{band[1]:g} Hz)",
        shape="tonal/broadband split",
        allowed="a_hw/a_rms in that range, or move the broadband edges (a higher band lowers its "
        "a_hw/a_rms) or change harmonics",
    )

    preset = None if preset_name is None else TOOL_PRESETS[preset_name]
    description = {
        "kind": "tool",
        "preset": preset_name,
        "tool": preset.label if preset else None,
        "source": preset.source if preset else "user parameters",
        "operating_hz": f_op,
        "operating_nominal_hz": f_op_nominal,
        "blow_rate_hz": f_op,  # the same quantity under the hammer's name, for tables
        "harmonics": n_harm,
        "broadband_hz": list(band),
        "target": {"a_rms_m_s2": a_rms, "a_hw_m_s2": a_hw},
        "seed": seed,
        "duration_s": duration,
        "scale_tonal": scale_tonal,
        "scale_broadband": scale_broad,
    }
    return Excitation(TOOL_KIND, freqs, x, duration, duration, description)


def tool_preset(name: str, duration_s: float, seed: int, *, harmonics: int = 6, broadband: Any = None) -> Excitation:
    """A Table 5.7 tool (:data:`TOOL_PRESETS`).

    Parameters
    ----------
    name : str
        ``"impact_wrench"``, ``"zip_gun"``, ``"sander"``, ``"die_grinder"`` or ``"air_ratchet"``.
    duration_s : float
        Duration and period, s.
    seed : int
        Phase seed.
    harmonics : int
        Number of tonal lines.
    broadband : (float, float), optional
        Broadband band, Hz; default the preset's.

    Returns
    -------
    Excitation
        Operating frequency, a_hw and a_rms of the preset, met exactly.
    """
    p = _preset(TOOL_PRESETS, name, "tool")
    return _tool(
        name,
        duration_s,
        p.operating_hz,
        p.a_hw,
        p.a_rms,
        seed,
        harmonics,
        p.broadband if broadband is None else broadband,
    )


# --------------------------------------------------------------------------- configuration

_HAMMER_SHAPE = ("jitter", "pulse_ms", "subharmonic", "ringing", "sample_rate_hz", "seed")
_TOOL_SHAPE = ("harmonics", "broadband", "seed")
CONFIG_KEYS = {
    "chipping_hammer": ("preset", "spectrum", "blow_rate_hz", "blows_per_min", "a_rms", "a_hw", *_HAMMER_SHAPE),
    "tool": ("preset", "operating_hz", "a_hw", "a_rms", *_TOOL_SHAPE),
}
_EXPLICIT = {
    "chipping_hammer": ("blow_rate_hz", "blows_per_min", "a_rms", "a_hw"),
    "tool": ("operating_hz", "a_hw", "a_rms"),
}


def from_config(cfg: dict, duration_s: float, seed: int) -> Excitation:
    """Chipping hammer or tool from a scenario's ``[excitation]`` table.

    Parameters
    ----------
    cfg : dict
        ``{"type": "chipping_hammer", "preset": "low_78N"}`` (the identified spectrum;
        ``spectrum = "pulse"`` for the parametric pulse train at the preset's levels), or explicit
        ``blow_rate_hz`` or ``blows_per_min`` (1300-2600), ``a_rms`` and ``a_hw``; optional
        ``jitter``, ``pulse_ms``, ``subharmonic``, ``ringing``, ``sample_rate_hz``, ``seed``
        (also with a preset). ``{"type": "tool", "preset": "sander"}``, or explicit
        ``operating_hz``, ``a_hw`` and ``a_rms``; optional ``harmonics``, ``broadband``,
        ``seed``.
    duration_s : float
        Run duration (the period), s.
    seed : int
        Scenario seed, used unless ``cfg`` gives its own ``seed``.

    Returns
    -------
    Excitation

    Raises
    ------
    HavSimError
        ``"excitation.<key>: ... (allowed: ...)"`` for an unknown key, a preset mixed
        with explicit levels, a missing level, an unknown preset (the message lists the
        presets) or a bad value.
    """
    kind, allowed = config_kind(cfg, CONFIG_KEYS)
    explicit = _EXPLICIT[kind]
    if "preset" in cfg:
        for key in explicit:
            if key in cfg:
                raise HavSimError(
                    f"excitation.{key}: given together with preset (allowed: either preset or {', '.join(explicit)})"
                )
    else:
        if "spectrum" in cfg:
            raise HavSimError(
                "excitation.spectrum: selects a preset's spectrum (allowed: with preset; explicit levels "
                "always use the pulse train)"
            )
        required = ("a_rms", "a_hw") if kind == "chipping_hammer" else explicit
        if kind == "chipping_hammer" and ("blow_rate_hz" in cfg) == ("blows_per_min" in cfg):
            raise HavSimError(
                "excitation.blow_rate_hz: give exactly one of blow_rate_hz, blows_per_min "
                f"(allowed: with a_rms and a_hw, or a preset: {', '.join(CHIPPING_HAMMER_PRESETS)})"
            )
        for key in required:
            if key not in cfg:
                presets = CHIPPING_HAMMER_PRESETS if kind == "chipping_hammer" else TOOL_PRESETS
                raise HavSimError(
                    f"excitation.{key}: required for type {kind!r} without a preset "
                    f"(allowed: {', '.join(explicit)}, or a preset: {', '.join(presets)})"
                )
    duration = _positive("duration_s", duration_s, "s")  # the run's, not an excitation key
    kwargs = {k: v for k, v in cfg.items() if k != "type"}
    kwargs.setdefault("seed", seed)
    try:
        if kind == "chipping_hammer":
            if "preset" in kwargs:
                return chipping_hammer_preset(kwargs.pop("preset"), duration, **kwargs)
            if "blows_per_min" in kwargs:
                kwargs["blow_rate_hz"] = blow_rate_from_speed(kwargs.pop("blows_per_min"))
            return chipping_hammer(duration, **kwargs)
        if "preset" in kwargs:
            return tool_preset(kwargs.pop("preset"), duration, **kwargs)
        return tool_spectrum(duration, **kwargs)
    except HavSimError as exc:
        raise HavSimError(f"excitation.{exc}") from None
