"""Checks and the two-part calibration shared by the percussion signals.

The lines of a signal are split into two disjoint parts, a low part scaled by A and a
high part scaled by B; since the parts share no line, a_rms^2 and a_hw^2 are linear in
A^2 and B^2 and both targets hold exactly (:mod:`hav_sim.excitation.percussion`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hav_sim.errors import HavSimError
from hav_sim.spectral.weighting import w_h
from hav_sim.validate import finite as _finite
from hav_sim.validate import is_real as _is_real
from hav_sim.validate import show as _show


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
    """Frequency of the largest line below ``below_hz``, Hz."""
    sel = freqs < below_hz
    return float(freqs[sel][np.argmax(np.abs(phasors[sel]))])
