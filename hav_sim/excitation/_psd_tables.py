"""PSD tables and Gaussian random lines, for :func:`hav_sim.excitation.signals.random` and ``psd_table``.

A table [(f_hz, G), ...] is interpolated log-log between its points and is zero outside
them; each line k / duration gets an independent complex Gaussian phasor whose expected
mean square is G(f_k) / duration.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from hav_sim.errors import HavSimError
from hav_sim.excitation._signal_lines import _grid_lines
from hav_sim.validate import is_real as _is_real
from hav_sim.validate import show as _show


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
