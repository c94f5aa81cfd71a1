"""Checks, level targets and the line grid shared by the signals of :mod:`hav_sim.excitation.signals`."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hav_sim import validate
from hav_sim.errors import HavSimError
from hav_sim.spectral.weighting import w_h
from hav_sim.validate import finite as _finite
from hav_sim.validate import positive as _positive
from hav_sim.validate import show as _show


def _band(value: Any, name: str = "band_hz") -> tuple[float, float]:
    allowed = f"[f1, f2] in Hz with {validate.MIN_FREQUENCY_HZ:g} <= f1 < f2"
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
        raise HavSimError(f"{name}: got {_show(value)} (allowed: {allowed})")
    f1, f2 = (_finite(name, f, allowed) for f in value)
    if not validate.MIN_FREQUENCY_HZ <= f1 < f2:
        raise HavSimError(f"{name}: got {_show(list(value))} (allowed: {allowed})")
    return f1, f2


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


def _raised_cosine_fade(t: np.ndarray, total: float, fade: float) -> np.ndarray:
    """Window rising 0 -> 1 over ``fade`` at the start and falling back over the end."""
    w = np.ones(t.size)
    if fade > 0:
        head, tail = t < fade, t > total - fade
        w[head] = 0.5 * (1.0 - np.cos(np.pi * t[head] / fade))
        w[tail] = 0.5 * (1.0 - np.cos(np.pi * (total - t[tail]) / fade))
    return w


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
