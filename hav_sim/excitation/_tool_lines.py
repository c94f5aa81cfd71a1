"""The band-limited spectral model of the Table 5.7 tools (:func:`hav_sim.excitation.percussion.tool_spectrum`).

Tonal lines at the operating frequency and its harmonics plus a flat broadband part on
the other lines of a band, with seeded uniform phases, calibrated to a_rms and a_hw.
"""

from __future__ import annotations

import math

import numpy as np

from hav_sim.errors import HavSimError
from hav_sim.excitation._percussion_calibration import _calibrate, _pair
from hav_sim.excitation._percussion_presets import TOOL_KIND, TOOL_PRESETS
from hav_sim.excitation.phasors import Excitation
from hav_sim.validate import count as _count
from hav_sim.validate import positive as _positive
from hav_sim.validate import seed as _seed
from hav_sim.validate import show as _show


def _tool_bins(duration: float, k_op: int, n_harm: int, band: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Bins (of 1 / duration) of the tonal lines and of the broadband lines, disjoint."""
    tonal = k_op * np.arange(1, n_harm + 1)
    k1 = max(1, math.ceil(band[0] * duration * (1 - 1e-12)))
    k2 = math.floor(band[1] * duration * (1 + 1e-12))
    broad = np.setdiff1d(np.arange(k1, k2 + 1), tonal)  # disjoint parts: the calibration needs it
    if broad.size == 0:
        raise HavSimError(
            f"broadband: {band[0]:g}-{band[1]:g} Hz holds no line k/{duration:g} s besides the tonal ones "
            f"(allowed: a band wider than the line spacing {1 / duration:g} Hz)"
        )
    return tonal, broad


def _tool_phasors(duration: float, tonal: np.ndarray, broad: np.ndarray, seed: int):
    """Frequencies, unit-level phasors (tonal 1/h) and the tonal mask, sorted by frequency."""
    n_harm = tonal.size
    rng = np.random.default_rng(seed)
    tonal_x = np.exp(1j * rng.uniform(-np.pi, np.pi, n_harm)) / np.arange(1, n_harm + 1)
    broad_x = np.exp(1j * rng.uniform(-np.pi, np.pi, broad.size))
    bins = np.concatenate([tonal, broad])
    order = np.argsort(bins)
    low = np.concatenate([np.ones(n_harm, bool), np.zeros(broad.size, bool)])[order]
    return bins[order] / duration, np.concatenate([tonal_x, broad_x])[order], low


def _tool(preset_name, duration_s, operating_hz, a_hw, a_rms, seed, harmonics, broadband) -> Excitation:
    """:func:`hav_sim.excitation.percussion.tool_spectrum`, recording ``preset_name`` (None: user parameters)."""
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
    tonal, broad = _tool_bins(duration, k_op, n_harm, band)
    freqs, x, low = _tool_phasors(duration, tonal, broad, seed)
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
