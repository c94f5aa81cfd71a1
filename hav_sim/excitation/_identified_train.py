"""A blow train that carries an identified spectrum (:func:`hav_sim.excitation.percussion.identified_hammer`).

The magnitudes are the identified spectrum's (:mod:`hav_sim.fit.spectrum_id`): its lines
at multiples of half the blow rate and its one-third-octave floor spread over the other
lines of the run; the phases are those of a seeded, jittered, alternating blow train.
"""

from __future__ import annotations

import numpy as np

from hav_sim.excitation._percussion_presets import HAMMER_TOOL
from hav_sim.excitation._pulse_train import _BLOCK_ELEMENTS, JITTER_CLIP
from hav_sim.fit import spectrum_id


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


def _identified_description(s, duration, n_pairs, seed, jitter, sub, preset_name) -> dict:
    """The identified blow train's provenance: condition, targets, the identified levels and the fit."""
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
