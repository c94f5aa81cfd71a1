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

from typing import Any

import numpy as np

from hav_sim.errors import HavSimError
from hav_sim.excitation._identified_train import _blow_phases, _identified_description, _identified_lines
from hav_sim.excitation._percussion_presets import (
    CHIPPING_HAMMER_PRESETS,
    HAMMER_KIND,
    HAMMER_SOURCE,
    HAMMER_TOOL,
    PRESET_CONDITIONS,
    TOOL_KIND,
    TOOL_PRESETS,
    TOOL_SOURCE,
    HammerPreset,
    ToolPreset,
    _preset,
)
from hav_sim.excitation._pulse_train import (
    JITTER_CLIP,
    MAX_JITTER,
    MIN_PULSE_SAMPLES,
    PEAK_SEARCH_HZ,
    RECOIL_GAIN,
    RECOIL_HARMONICS,
    RINGING_FLOOR,
    SPLIT_FACTOR,
    _hammer,
)
from hav_sim.excitation._tool_lines import _tool
from hav_sim.excitation.phasors import KEEP_FRACTION, Excitation, config_kind
from hav_sim.fit import spectrum_id
from hav_sim.validate import finite as _finite
from hav_sim.validate import nonnegative as _nonnegative
from hav_sim.validate import positive as _positive
from hav_sim.validate import seed as _seed
from hav_sim.validate import show as _show

__all__ = [
    "HAMMER_KIND",
    "TOOL_KIND",
    "BLOWS_PER_MIN_RANGE",
    "SPLIT_FACTOR",
    "PEAK_SEARCH_HZ",
    "MAX_JITTER",
    "JITTER_CLIP",
    "MIN_PULSE_SAMPLES",
    "RINGING_FLOOR",
    "RECOIL_GAIN",
    "RECOIL_HARMONICS",
    "HAMMER_SOURCE",
    "TOOL_SOURCE",
    "HAMMER_TOOL",
    "HammerPreset",
    "ToolPreset",
    "PRESET_CONDITIONS",
    "CHIPPING_HAMMER_PRESETS",
    "TOOL_PRESETS",
    "blow_rate_from_speed",
    "chipping_hammer",
    "SPECTRA",
    "chipping_hammer_preset",
    "PRIOR_PERIOD_S",
    "PRIOR_SEED",
    "PRIORS",
    "pulse_prior",
    "identify_hammer",
    "identified_hammer",
    "tool_spectrum",
    "tool_preset",
    "CONFIG_KEYS",
    "from_config",
]

# The thesis hammer's speed range (models_mjcf/README.md, "Chipping hammer and tools").
BLOWS_PER_MIN_RANGE = (1300.0, 2600.0)


# --------------------------------------------------------------------------- chipping hammer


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

    Raises
    ------
    HavSimError
        An unknown preset or spectrum, a bad shape parameter, ``ringing`` or ``pulse_ms``
        with the identified spectrum, or a ``sample_rate_hz`` too low for its lines.
    TypeError
        A keyword argument that is not a pulse-shape parameter.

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
    return _identified_preset(name, duration_s, seed, jitter, subharmonic, pulse_shape)


def _identified_preset(name: str, duration_s, seed, jitter, subharmonic, pulse_shape: dict) -> Excitation:
    """The identified spectrum of preset ``name``; of the pulse shape only ``sample_rate_hz``, checked."""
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

    Parameters
    ----------
    targets : hav_sim.fit.spectrum_id.Targets
        Blow rate, a_rms and a_hw of the condition.

    Returns
    -------
    freqs_hz : ndarray
        Line frequencies of the pulse train, Hz.
    mean_squares : ndarray
        Their mean squares, (m/s^2)^2.

    Raises
    ------
    HavSimError
        Bad targets, or a pulse shape that cannot reach the targets' a_hw / a_rms (then
        fit without a prior).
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
    targets : hav_sim.fit.spectrum_id.Targets
        Blow rate, a_rms, a_hw and VPA per substructure to reproduce.
    asm : hav_sim.model.assembly.Assembly
        Handle-driven hand-arm model the VPA targets refer to.
    prior : str
        ``"pulse"`` (:func:`pulse_prior`) or ``"none"`` (plain NNLS).
    regularization, weights
        As :func:`hav_sim.fit.spectrum_id.identify`.

    Returns
    -------
    hav_sim.fit.spectrum_id.Identified
        The identified spectrum, with the prior in its ``method`` record.

    Raises
    ------
    HavSimError
        An unknown prior, bad targets or weights, a target substructure the model lacks,
        or a pulse train that cannot serve as prior.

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
    blow train: blows at the blow rate with cycle-to-cycle timing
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

    Raises
    ------
    HavSimError
        A bad duration (too short for a blow pair), seed, jitter or subharmonic.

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

    Raises
    ------
    HavSimError
        An unknown preset (the message lists them) or a bad parameter, as :func:`tool_spectrum`.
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
    kind, _ = config_kind(cfg, CONFIG_KEYS)
    _check_levels(cfg, kind)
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


def _check_levels(cfg: dict, kind: str) -> None:
    """Either a preset or the explicit levels of ``kind``, all of them, and not both."""
    explicit = _EXPLICIT[kind]
    if "preset" in cfg:
        for key in explicit:
            if key in cfg:
                raise HavSimError(
                    f"excitation.{key}: given together with preset (allowed: either preset or {', '.join(explicit)})"
                )
        return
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
