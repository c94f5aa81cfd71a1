"""The unknowns of a handle spectrum (:mod:`hav_sim.fit.spectrum_id`): lines and a one-third-octave floor.

Lines at every multiple of half the blow rate carry a mean square each; the floor is
flat within each one-third-octave band. :func:`design_matrix` turns any linear quantity
of the PSD (a_rms^2, a_hw^2, the VPA per substructure) into rows over these unknowns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from hav_sim.spectral import metrics
from hav_sim.spectral.weighting import w_h

if TYPE_CHECKING:
    from hav_sim.model.assembly import Assembly

BAND_HZ = (2.5, 1000.0)  # Table 5.6's band; the spectrum is identified inside it
QUADRATURE_POINTS = 64  # Gauss-Legendre points per band: the bent arm's widest resonance spans many bands


@dataclass(frozen=True)
class Basis:
    """The unknowns: line mean squares at ``line_hz`` and flat floor PSD levels per band.

    Attributes
    ----------
    half_hz : float
        Line spacing f_b / 2, Hz.
    line_hz : ndarray
        Line frequencies m f_b / 2 inside the band, Hz.
    band_lo_hz, band_hi_hz : ndarray
        Floor band edges, clipped to the band, Hz.
    band_centre_hz : ndarray
        Exact band centres 10^(n/10), Hz.
    """

    half_hz: float  # line spacing f_b / 2
    line_hz: np.ndarray
    band_lo_hz: np.ndarray
    band_hi_hz: np.ndarray
    band_centre_hz: np.ndarray

    @property
    def size(self) -> int:
        """Number of unknowns: lines, then bands."""
        return self.line_hz.size + self.band_lo_hz.size


def basis(blow_rate_hz: float, band_hz: tuple[float, float] = BAND_HZ) -> Basis:
    """Lines m f_b / 2 (m = 1, 2, ...) and one-third-octave bands (exact centres 10^(n/10)),
    all clipped to ``band_hz``.

    Parameters
    ----------
    blow_rate_hz : float
        Blow rate f_b, Hz.
    band_hz : (float, float)
        Band of the spectrum, Hz (default Table 5.6's 2.5-1000 Hz).

    Returns
    -------
    Basis
        The lines and the floor bands.

    Examples
    --------
    >>> b = basis(30.5)
    >>> b.line_hz[:3].tolist(), b.line_hz.size, b.band_centre_hz.size
    ([15.25, 30.5, 45.75], 65, 27)
    """
    f_lo, f_hi = band_hz
    half = blow_rate_hz / 2.0
    lines = half * np.arange(max(1, math.ceil(f_lo / half - 1e-9)), math.floor(f_hi / half + 1e-9) + 1)
    centres = metrics.third_octave_centers(f_lo, f_hi)
    lo, hi = metrics.third_octave_edges(centres)
    return Basis(half, lines, np.maximum(lo, f_lo), np.minimum(hi, f_hi), centres)


def _band_integral(fun, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Integral of ``fun(f) -> (rows, nf)`` over each band [lo_i, hi_i]: (rows, bands)."""
    x, w = np.polynomial.legendre.leggauss(QUADRATURE_POINTS)
    f = 0.5 * (hi - lo)[:, None] * x[None, :] + 0.5 * (hi + lo)[:, None]
    vals = fun(f.ravel()).reshape(-1, lo.size, x.size)
    return vals @ w * 0.5 * (hi - lo)


def _level_rows(f: np.ndarray) -> np.ndarray:
    """a_rms^2 and a_hw^2 per unit mean square at f: rows (2, nf)."""
    return np.vstack([np.ones_like(f), np.abs(w_h(f)) ** 2])


def _vpa_rows(asm: Assembly, names: list[str]):
    """f -> VPA (mW) of each named substructure per unit mean square: rows (len(names), nf)."""
    from hav_sim.frequency import vpa  # the model layers load MuJoCo: only when a fit or a VPA needs them

    def rows(f: np.ndarray) -> np.ndarray:
        per_sub = vpa.by_substructure(asm, vpa.power_density(asm, f, 1.0))
        return 1e3 * np.array([per_sub[n] for n in names])

    return rows


def design_matrix(b: Basis, rows) -> np.ndarray:
    """Each row's value per unit line mean square (lines) or per unit PSD level (bands).

    Parameters
    ----------
    b : Basis
        The unknowns.
    rows : callable
        ``f -> (n_rows, f.size)``: each quantity per unit mean square at f (e.g. a_rms^2
        and a_hw^2, or the VPA per substructure).

    Returns
    -------
    ndarray, shape (n_rows, b.size)
        The rows at the lines, then integrated over each band (Gauss-Legendre).
    """
    return np.hstack([rows(b.line_hz), _band_integral(rows, b.band_lo_hz, b.band_hi_hz)])


def split_lines(b: Basis, freqs_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which lines of a line spectrum fall on basis lines (and which), and which band holds the rest.

    Parameters
    ----------
    b : Basis
        The unknowns.
    freqs_hz : ndarray
        Frequencies of the line spectrum, Hz.

    Returns
    -------
    line : ndarray of int
        Index into ``b.line_hz`` for lines within 1e-6 relative of a basis line, else -1.
    band : ndarray of int
        Index of the band [lo, hi) holding each other line, else -1 (outside the bands).
    """
    f = np.asarray(freqs_hz, dtype=float)
    m = np.round(f / b.half_hz)
    first = round(b.line_hz[0] / b.half_hz) if b.line_hz.size else 0
    on = (np.abs(f - m * b.half_hz) <= 1e-6 * f) & (m >= first) & (m < first + b.line_hz.size)
    line = np.where(on, m - first, -1).astype(np.int64)
    band = np.searchsorted(b.band_hi_hz, f, side="right")
    inside = ~on & (band < b.band_lo_hz.size)
    inside &= f >= b.band_lo_hz[np.minimum(band, b.band_lo_hz.size - 1)]
    return line, np.where(inside, band, -1)


def project(b: Basis, freqs_hz: np.ndarray, mean_squares: np.ndarray) -> np.ndarray:
    """A line spectrum on the basis: line mean squares, then band PSD levels ((m/s^2)^2/Hz).

    Lines on basis lines add to them; every other line inside a band adds its mean
    square / bandwidth to that band's level; lines outside the band are dropped.

    Parameters
    ----------
    b : Basis
        The unknowns.
    freqs_hz : ndarray
        Frequencies of the line spectrum, Hz.
    mean_squares : ndarray
        Their mean squares, (m/s^2)^2.

    Returns
    -------
    ndarray, shape (b.size,)
        Line mean squares, then band PSD levels.

    Examples
    --------
    >>> b = basis(30.5)
    >>> x = project(b, np.array([15.25, 17.0]), np.array([1.0, 0.5]))
    >>> float(x[0]), round(float(x[b.line_hz.size :] @ (b.band_hi_hz - b.band_lo_hz)), 12)
    (1.0, 0.5)
    """
    ms = np.asarray(mean_squares, dtype=float)
    line, band = split_lines(b, freqs_hz)
    out = np.zeros(b.size)
    np.add.at(out, line[line >= 0], ms[line >= 0])
    np.add.at(out, b.line_hz.size + band[band >= 0], ms[band >= 0])
    out[b.line_hz.size :] /= b.band_hi_hz - b.band_lo_hz
    return out
