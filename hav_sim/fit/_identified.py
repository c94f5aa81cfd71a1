"""The identified handle spectrum (:class:`Identified`): lines plus a one-third-octave floor, with its record."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from hav_sim import validate
from hav_sim.errors import HavSimError
from hav_sim.fit._spectrum_basis import Basis, _level_rows, _vpa_rows, design_matrix
from hav_sim.fit._spectrum_targets import Targets
from hav_sim.spectral import metrics

if TYPE_CHECKING:
    from hav_sim.model.assembly import Assembly

NARROWBAND_HZ = 0.25  # resolution of the narrowband PSD view (.freqs_hz, .psd)


@dataclass(frozen=True, eq=False)  # eq=False: array fields
class Identified:
    """A handle-acceleration spectrum: lines plus a one-third-octave floor, with its fit record.

    Attributes
    ----------
    name : str
        Condition name.
    blow_rate_hz : float
        Blow rate, Hz; the lines are ``line_hz`` = m x blow_rate_hz / 2.
    band_hz : (float, float)
        Band of the spectrum, Hz.
    line_hz, line_ms : ndarray
        Line frequencies (Hz) and mean squares ((m/s^2)^2; rms = sqrt).
    band_lo_hz, band_hi_hz, band_centre_hz : ndarray
        Floor bands: edges (clipped to ``band_hz``) and exact centres 10^(n/10), Hz.
    floor_psd : ndarray
        Floor level per band, flat within it, (m/s^2)^2/Hz.
    targets : Targets
        What was fitted.
    vpa_mw : dict
        The spectrum's VPA per substructure in the fitted model (mW), with ``total``.
    model : dict
        The hand-arm model and parameter set the VPA refers to.
    method : dict
        Solver, weights, prior and regularization.
    provenance : dict
        Date, version and the command that regenerates a stored spectrum.
    """

    name: str
    blow_rate_hz: float
    band_hz: tuple[float, float]
    line_hz: np.ndarray
    line_ms: np.ndarray
    band_lo_hz: np.ndarray
    band_hi_hz: np.ndarray
    band_centre_hz: np.ndarray
    floor_psd: np.ndarray
    targets: Targets
    vpa_mw: dict[str, float]
    model: dict = field(default_factory=dict)
    method: dict = field(default_factory=dict)
    provenance: dict = field(default_factory=dict)

    @property
    def basis(self) -> Basis:
        """The spectrum's unknowns (lines and floor bands) as a :class:`Basis`."""
        return Basis(self.blow_rate_hz / 2.0, self.line_hz, self.band_lo_hz, self.band_hi_hz, self.band_centre_hz)

    @property
    def coefficients(self) -> np.ndarray:
        """Line mean squares then band levels, in the basis order."""
        return np.concatenate([self.line_ms, self.floor_psd])

    def _levels(self) -> np.ndarray:
        return design_matrix(self.basis, _level_rows) @ self.coefficients

    @property
    def a_rms(self) -> float:
        """Unweighted rms acceleration, m/s^2."""
        return float(math.sqrt(self._levels()[0]))

    @property
    def a_hw(self) -> float:
        """ISO 5349-1 W_h-weighted rms acceleration, m/s^2."""
        return float(math.sqrt(self._levels()[1]))

    def band_mean_squares(self) -> np.ndarray:
        """Floor mean square per band.

        Returns
        -------
        ndarray
            Floor level x bandwidth per band, (m/s^2)^2.
        """
        return self.floor_psd * (self.band_hi_hz - self.band_lo_hz)

    def narrowband(self, resolution_hz: float = NARROWBAND_HZ) -> tuple[np.ndarray, np.ndarray]:
        """PSD on bins of ``resolution_hz`` over the band: the floor level plus each line's
        mean square / resolution in its bin; it integrates back to a_rms^2 exactly.

        Parameters
        ----------
        resolution_hz : float
            Bin width, Hz (the last bin ends at the band's edge).

        Returns
        -------
        freqs_hz : ndarray
            Bin centres, Hz.
        psd : ndarray
            PSD per bin, (m/s^2)^2/Hz.

        Raises
        ------
        HavSimError
            If ``resolution_hz`` is not a positive number.
        """
        res = validate.positive("resolution_hz", resolution_hz, "Hz")
        f_lo, f_hi = self.band_hz
        edges = np.append(np.arange(f_lo, f_hi, res), f_hi)
        centre = 0.5 * (edges[1:] + edges[:-1])
        width = np.diff(edges)
        # floor: each bin's overlap with each band, times the band level
        overlap = np.clip(
            np.minimum(edges[1:, None], self.band_hi_hz) - np.maximum(edges[:-1, None], self.band_lo_hz), 0, None
        )
        psd = overlap @ self.floor_psd / width
        idx = np.clip(np.searchsorted(edges, self.line_hz, side="right") - 1, 0, centre.size - 1)
        np.add.at(psd, idx, self.line_ms / width[idx])
        return centre, psd

    @property
    def freqs_hz(self) -> np.ndarray:
        """Bin centres of the narrowband view (:data:`NARROWBAND_HZ`), Hz."""
        return self.narrowband()[0]

    @property
    def psd(self) -> np.ndarray:
        """Narrowband PSD at :attr:`freqs_hz`, (m/s^2)^2/Hz."""
        return self.narrowband()[1]

    def third_octave_rms(self, centres_hz=None) -> dict[str, np.ndarray]:
        """RMS acceleration per one-third-octave band (lines and floor), m/s^2.

        Parameters
        ----------
        centres_hz : sequence of float, optional
            Band centres, nominal (ISO 266: 6.3, 8, 10, ..., 1250) or exact; each is
            taken as the exact centre 10^(n/10) nearest to it. Default: the bands of
            the spectrum's own band.

        Returns
        -------
        dict
            ``centre_hz`` (exact), ``nominal_hz``, ``lo_hz``, ``hi_hz`` and ``rms_m_s2``;
            a band outside the spectrum's band has rms 0.
        """
        centres = self.band_centre_hz if centres_hz is None else _exact_centres(centres_hz)
        lo, hi = metrics.third_octave_edges(centres)
        overlap = np.clip(np.minimum(hi[:, None], self.band_hi_hz) - np.maximum(lo[:, None], self.band_lo_hz), 0, None)
        ms = overlap @ self.floor_psd
        inside = (self.line_hz[None, :] >= lo[:, None]) & (self.line_hz[None, :] < hi[:, None])
        ms += inside @ self.line_ms
        return {
            "centre_hz": centres,
            "nominal_hz": np.array([nominal_hz(c) for c in centres]),
            "lo_hz": lo,
            "hi_hz": hi,
            "rms_m_s2": np.sqrt(ms),
        }

    def vpa_in(self, asm: Assembly) -> dict[str, float]:
        """VPA per substructure (mW) of this spectrum in another model, with ``total``.

        Parameters
        ----------
        asm : hav_sim.model.assembly.Assembly
            A handle-driven hand-arm model.

        Returns
        -------
        dict
            Substructure -> absorbed power, mW, and ``total``.
        """
        names = list(asm.annotations.substructures)
        per_sub = design_matrix(self.basis, _vpa_rows(asm, names)) @ self.coefficients
        out = dict(zip(names, per_sub.tolist()))
        out["total"] = float(per_sub.sum())
        return out

    def residuals(self) -> dict[str, dict[str, float]]:
        """Per fitted quantity: target, identified value, relative residual and target share.

        ``share`` is the substructure's part of the summed VPA targets (None for the
        accelerations); ``total`` compares the sums.

        Returns
        -------
        dict
            Quantity (each VPA substructure, ``total``, ``a_rms``, ``a_hw``) -> ``target``,
            ``identified``, ``residual`` (relative) and ``share``.
        """
        t = self.targets
        total_t = sum(t.vpa_mw.values())
        out = {}
        for name, want in t.vpa_mw.items():
            got = self.vpa_mw[name]
            out[name] = _residual(want, got, want / total_t if total_t > 0 else None)
        out["total"] = _residual(total_t, sum(self.vpa_mw[n] for n in t.vpa_mw), 1.0)
        out["a_rms"] = _residual(t.a_rms, self.a_rms, None)
        out["a_hw"] = _residual(t.a_hw, self.a_hw, None)
        return out


def _residual(want: float, got: float, share: float | None) -> dict[str, float]:
    rel = (got - want) / want if want > 0 else (0.0 if got == 0 else math.inf)
    return {"target": float(want), "identified": float(got), "residual": float(rel), "share": share}


_NOMINAL_MANTISSAS = (1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0)


def nominal_hz(centre_hz: float) -> float:
    """ISO 266 nominal value of a base-10 one-third-octave band centre.

    Parameters
    ----------
    centre_hz : float
        A band centre 10^(n/10), Hz (exact or near it).

    Returns
    -------
    float
        The nominal value, e.g. 6.3 for 10^0.8.

    Examples
    --------
    >>> nominal_hz(10 ** 0.8), nominal_hz(10 ** 3.1)
    (6.3, 1250.0)
    """
    n = round(10 * math.log10(centre_hz))
    return float(_NOMINAL_MANTISSAS[n % 10] * 10 ** (n // 10))


def _exact_centres(centres_hz) -> np.ndarray:
    c = np.array(centres_hz, dtype=float, ndmin=1)
    if c.ndim != 1 or c.size == 0 or not np.all(np.isfinite(c)) or np.any(c <= 0):
        raise HavSimError(f"centres_hz: got {validate.show(centres_hz)} (allowed: band centres > 0 Hz)")
    return 10.0 ** (np.round(10 * np.log10(c)) / 10.0)
