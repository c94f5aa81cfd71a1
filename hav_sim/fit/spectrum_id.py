"""Handle-acceleration spectra identified from published overall values (chipping hammer, Ch. 5).

Adewusi (2009) measured the BOSCH 11313 EVS chipping hammer's handle acceleration (z_h)
under four conditions and published, per condition, only overall values: a_rms and
a_hw (Table 5.1) and the VPA per substructure that the measured spectra produce in the
bent-arm model (Table 5.6, Table 4.4's 30 N / 50 N set after sensitivity analysis, over
2.5-1000 Hz). The spectra themselves are printed only as a figure. Each of those nine
numbers is linear in the handle PSD G(f):

    VPA_s = integral D_s(f) G(f) df,   a_rms^2 = integral G df,   a_hw^2 = integral |W_h|^2 G df,

where D_s is the power substructure s absorbs per unit mean-square handle acceleration
(:func:`hav_sim.frequency.vpa.power_density` on the compiled model). :func:`identify` finds a
non-negative spectrum that reproduces them: lines at every multiple of half the blow
rate (the blow harmonics and the sub-harmonics of alternating blows) plus a broadband
floor, flat within each one-third-octave band, fitted by non-negative least squares.

This module loads the model layers (MuJoCo, SciPy) only inside the functions that fit or
evaluate VPA, so that :mod:`hav_sim.excitation.percussion` can read the shipped spectra cheaply.

The rows of the least-squares system are relative residuals (each equation divided by
its target, a zero target by 1e-5 of the summed VPA targets), weighted 1 for each VPA
and 10 for a_rms and a_hw: the overall accelerations are the measurement itself, the
VPA values a model's reading of it (the thesis's own implementation of the same model
gives other numbers under the flat PSD of Table 5.4), so the fit meets a_rms and a_hw
to a few tenths of a percent and spreads what cannot be met over the VPA shares.

Nine equations leave most of the spectrum undetermined; plain NNLS then returns a
vertex solution of a few lines. With a ``prior`` line spectrum (the command line and
:func:`hav_sim.excitation.percussion.identify_hammer` use the parametric pulse train at the same
levels), rows sqrt(lambda) (x_j - p_j) / s_j are added, which pick, among the spectra that
fit nearly as well, one close to the prior's shape: blow-rate line, harmonics, floor.
lambda = 1e-6 moves the residuals by less than 5 percentage points (tested; 3.9 at most,
the wrist at high speed, 78 N).

:data:`TARGETS` holds the four published conditions (the one copy of Tables 5.1 and 5.6 in
hav-sim; :data:`hav_sim.excitation.percussion.CHIPPING_HAMMER_PRESETS` takes its levels
from it); :func:`load_identified` reads the
identified spectra shipped in ``models_mjcf/chipping_hammer/spectra/<condition>.toml``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import tomli_w

from hav_sim import validate
from hav_sim.io import files, outputs
from hav_sim.model import registry
from hav_sim.spectral import metrics
from hav_sim.errors import HavSimError
from hav_sim.spectral.weighting import w_h

if TYPE_CHECKING:
    from hav_sim.model.assembly import Assembly

SOURCE = "Adewusi 2009, Ph.D. thesis, Concordia University"
TOOL = "BOSCH 11313 EVS electro-pneumatic chipping hammer"
BAND_HZ = (2.5, 1000.0)  # Table 5.6's band; the spectrum is identified inside it
DEFAULT_WEIGHTS = {"a_rms": 10.0, "a_hw": 10.0}  # every VPA row: 1
DEFAULT_REGULARIZATION = 1e-6
ZERO_TARGET_FRACTION = 1e-5  # a zero target's row is scaled by this fraction of the summed VPA targets
PRIOR_FLOOR = 1e-6  # prior scale floor, as a fraction of the target a_rms^2
QUADRATURE_POINTS = 64  # Gauss-Legendre points per band: the bent arm's widest resonance spans many bands
NARROWBAND_HZ = 0.25  # resolution of the narrowband PSD view (.freqs_hz, .psd)
CONDITIONS = ("low_speed_78N", "low_speed_118N", "high_speed_78N", "high_speed_118N")
SPECTRA_FOLDER = ("chipping_hammer", "spectra")


@dataclass(frozen=True)
class Targets:
    """Overall values a handle spectrum must reproduce.

    Attributes
    ----------
    name : str
        Condition name.
    blow_rate_hz : float
        Blow rate f_b, Hz; lines sit at multiples of f_b / 2.
    a_rms, a_hw : float
        Unweighted and ISO 5349-1 W_h-weighted rms handle acceleration, m/s^2.
    vpa_mw : dict
        Substructure -> absorbed power, mW, in the hand-arm model the fit uses.
    band_hz : (float, float)
        Band of the spectrum and of the VPA values, Hz.
    source : str
        Where the values come from.
    push_n : float or None
        Push force of the measurement, N (documentation only).
    """

    name: str
    blow_rate_hz: float
    a_rms: float
    a_hw: float
    vpa_mw: dict[str, float]
    band_hz: tuple[float, float] = BAND_HZ
    source: str = "user targets"
    push_n: float | None = None


def _table(speed: str, push: float, a_rms: float, a_hw: float, vpa_mw: tuple[float, ...]) -> Targets:
    names = ("fingers", "palm", "hand_back", "wrist", "elbow", "shoulder", "trunk")
    rate = {"low": 30.5, "high": 43.75}[speed]  # measured operating frequencies, Sec. 5.2.2
    return Targets(
        f"{speed}_speed_{push:g}N",
        rate,
        a_rms,
        a_hw,
        dict(zip(names, vpa_mw)),
        source="Table 5.1 (a_rms, a_hw), Table 5.6 (VPA per substructure, 2.5-1000 Hz)",
        push_n=push,
    )


#: The four measured conditions. Table 5.6 prints a_rms = 21.27 m/s^2 for low speed,
#: 118 N, where Table 5.1 gives 21.37: the measurement table is used.
TARGETS: dict[str, Targets] = {
    t.name: t
    for t in (
        _table("low", 78, 23.49, 4.55, (31.21, 61.58, 4.61, 184.27, 52.79, 7.10, 0.02)),
        _table("low", 118, 21.37, 3.80, (27.02, 40.24, 2.95, 135.03, 39.33, 5.29, 0.01)),
        _table("high", 78, 41.33, 8.84, (79.56, 307.37, 20.09, 853.90, 177.88, 25.65, 0.04)),
        _table("high", 118, 37.69, 6.53, (88.52, 168.30, 11.97, 390.71, 81.54, 11.78, 0.04)),
    )
}
#: Table 5.6's printed totals, mW (the sums of its rows to rounding), for comparison.
TABLE_5_6_TOTAL_MW = {
    "low_speed_78N": 341.56,
    "low_speed_118N": 249.87,
    "high_speed_78N": 1464.48,
    "high_speed_118N": 752.86,
}


# --------------------------------------------------------------------------- the basis


@dataclass(frozen=True)
class Basis:
    """The unknowns: line mean squares at ``line_hz`` and flat floor PSD levels per band."""

    half_hz: float  # line spacing f_b / 2
    line_hz: np.ndarray
    band_lo_hz: np.ndarray
    band_hi_hz: np.ndarray
    band_centre_hz: np.ndarray

    @property
    def size(self) -> int:
        return self.line_hz.size + self.band_lo_hz.size


def basis(blow_rate_hz: float, band_hz: tuple[float, float] = BAND_HZ) -> Basis:
    """Lines m f_b / 2 (m = 1, 2, ...) and one-third-octave bands (exact centres 10^(n/10)),
    all clipped to ``band_hz``.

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
    """Each row's value per unit line mean square (lines) or per unit PSD level (bands)."""
    return np.hstack([rows(b.line_hz), _band_integral(rows, b.band_lo_hz, b.band_hi_hz)])


def split_lines(b: Basis, freqs_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which lines of a line spectrum fall on basis lines (and which), and which band holds the rest.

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
    """
    ms = np.asarray(mean_squares, dtype=float)
    line, band = split_lines(b, freqs_hz)
    out = np.zeros(b.size)
    np.add.at(out, line[line >= 0], ms[line >= 0])
    np.add.at(out, b.line_hz.size + band[band >= 0], ms[band >= 0])
    out[b.line_hz.size :] /= b.band_hi_hz - b.band_lo_hz
    return out


# --------------------------------------------------------------------------- targets


def check_targets(t: Targets, substructures: list[str] | None = None, model: str = "the model") -> Targets:
    """Validate targets (finite, positive levels, VPA >= 0) against a model's substructures.

    Raises
    ------
    HavSimError
        One line naming the field: a non-finite or negative value, a_hw > a_rms, an
        empty VPA table, or a substructure the model does not have.

    Examples
    --------
    >>> check_targets(TARGETS["low_speed_78N"]).a_hw
    4.55
    """
    validate.positive("blow_rate_hz", t.blow_rate_hz, "Hz")
    # the same level bound as every excitation (a_rms^2 must not overflow either)
    a_rms = validate.positive("a_rms", t.a_rms, "m/s^2", validate.MAX_A_HV_M_S2)
    a_hw = validate.positive("a_hw", t.a_hw, "m/s^2", validate.MAX_A_HV_M_S2)
    if a_hw >= a_rms:
        raise HavSimError(
            f"a_hw: got {a_hw:g} >= a_rms = {a_rms:g} m/s^2 (allowed: a_hw < a_rms; |W_h| < 1 everywhere)"
        )
    f_lo, f_hi = (validate.positive("band_hz", f, "Hz") for f in t.band_hz)
    if not f_lo < f_hi:
        raise HavSimError(f"band_hz: got {list(t.band_hz)} (allowed: [f1, f2] in Hz with 0 < f1 < f2)")
    if t.blow_rate_hz / 2 > f_hi:
        raise HavSimError(
            f"blow_rate_hz: got {t.blow_rate_hz:g} (allowed: at most 2 x the band's upper edge {f_hi:g} Hz)"
        )
    if 2 * f_hi / t.blow_rate_hz > validate.MAX_SPECTRUM_LINES:
        # one unknown per line at m f_b / 2: bounded before the design matrix is built
        raise HavSimError(
            f"blow_rate_hz: got {t.blow_rate_hz:g} Hz, {2 * f_hi / t.blow_rate_hz:.3g} lines up to {f_hi:g} Hz "
            f"(allowed: at least {2 * f_hi / validate.MAX_SPECTRUM_LINES:g} Hz, i.e. at most "
            f"{validate.MAX_SPECTRUM_LINES} lines)"
        )
    if not isinstance(t.vpa_mw, dict) or not t.vpa_mw:
        raise HavSimError("vpa_mw: empty (allowed: substructure = absorbed power in mW, at least one)")
    for name, value in t.vpa_mw.items():
        # bounded: a physical absorbed power (validate.MAX_VPA_MW says why), and no overflow below
        validate.nonnegative(f"vpa_mw.{name}", value, "mW", validate.MAX_VPA_MW)
        if substructures is not None and name not in substructures:
            raise HavSimError(
                f"vpa_mw.{name}: {model} has no substructure {name!r} (allowed: {', '.join(substructures)})"
            )
    if not any(t.vpa_mw.values()):
        # a handle vibrating at a_rms > 0 always loses power into the arm's dampers
        raise HavSimError(
            f"vpa_mw: every target is 0 mW (allowed: at least one substructure > 0 mW; a handle "
            f"vibrating at a_rms = {a_rms:g} m/s^2 always delivers power to the arm)"
        )
    return t


def target(condition: Any) -> Targets:
    """One of the built-in published conditions (:data:`TARGETS`).

    Raises
    ------
    HavSimError
        For an unknown condition; the message lists them.
    """
    if not isinstance(condition, str) or condition not in TARGETS:
        raise HavSimError(f"condition: got {validate.show(condition)} (allowed: {', '.join(TARGETS)})")
    return TARGETS[condition]


def targets_from_table(table: dict, where: str) -> Targets:
    """Targets from a TOML table: ``blow_rate_hz``, ``a_rms``, ``a_hw``, ``[vpa_mw]``,
    optional ``name``, ``band_hz``, ``source``, ``push_n``."""
    keys = ("name", "blow_rate_hz", "a_rms", "a_hw", "vpa_mw", "band_hz", "source", "push_n")
    for key in table:
        if key not in keys:
            raise HavSimError(f"{where}.{key}: unknown key (allowed: {', '.join(keys)})")
    for key in ("blow_rate_hz", "a_rms", "a_hw", "vpa_mw"):
        if key not in table:
            raise HavSimError(f"{where}.{key}: required (allowed: {', '.join(keys)})")
    vpa_mw = table["vpa_mw"]
    if not isinstance(vpa_mw, dict):
        raise HavSimError(f"{where}.vpa_mw: got {validate.show(vpa_mw)} (allowed: a table substructure = mW)")
    band = table.get("band_hz", list(BAND_HZ))
    if not isinstance(band, list) or len(band) != 2:
        raise HavSimError(f"{where}.band_hz: got {validate.show(band)} (allowed: [f1, f2] in Hz)")
    try:
        return check_targets(
            Targets(
                validate.name(f"{where}.name", table.get("name", "targets")),
                table["blow_rate_hz"],
                table["a_rms"],
                table["a_hw"],
                dict(vpa_mw),
                (band[0], band[1]),
                str(table.get("source", "user targets")),
                table.get("push_n"),
            )
        )
    except HavSimError as exc:
        raise HavSimError(f"{where}.{exc}") from None


def load_targets(path: str | Path) -> Targets:
    """Targets from a TOML file (a ``[targets]`` table, see :func:`targets_from_table`)."""
    doc, _ = files.read_toml(path, "targets file")
    if not isinstance(doc.get("targets"), dict):
        raise HavSimError(f"targets: {Path(path).name} has no [targets] table (allowed: blow_rate_hz, a_rms, ...)")
    return targets_from_table(doc["targets"], "targets")


# --------------------------------------------------------------------------- the identified spectrum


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
        """Floor mean square per band, (m/s^2)^2."""
        return self.floor_psd * (self.band_hi_hz - self.band_lo_hz)

    def narrowband(self, resolution_hz: float = NARROWBAND_HZ) -> tuple[np.ndarray, np.ndarray]:
        """PSD on bins of ``resolution_hz`` over the band: the floor level plus each line's
        mean square / resolution in its bin; it integrates back to a_rms^2 exactly."""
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
        """VPA per substructure (mW) of this spectrum in another model, with ``total``."""
        names = list(asm.annotations.substructures)
        per_sub = design_matrix(self.basis, _vpa_rows(asm, names)) @ self.coefficients
        out = dict(zip(names, per_sub.tolist()))
        out["total"] = float(per_sub.sum())
        return out

    def residuals(self) -> dict[str, dict[str, float]]:
        """Per fitted quantity: target, identified value, relative residual and target share.

        ``share`` is the substructure's part of the summed VPA targets (None for the
        accelerations); ``total`` compares the sums.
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


# --------------------------------------------------------------------------- the fit


def _weights(weights: dict | None, names: list[str]) -> np.ndarray:
    """Row weights: VPA rows (``names``) then a_rms, a_hw; defaults 1 and :data:`DEFAULT_WEIGHTS`."""
    given = dict(weights or {})
    allowed = [*names, "a_rms", "a_hw"]
    for key, value in given.items():
        if key not in allowed:
            raise HavSimError(f"weights.{key}: not a fitted quantity (allowed: {', '.join(allowed)})")
        validate.positive(f"weights.{key}", value)
    merged = {**{n: 1.0 for n in names}, **DEFAULT_WEIGHTS, **given}
    return np.array([float(merged[k]) for k in allowed])


def _regularized(
    b: Basis, a: np.ndarray, rhs: np.ndarray, rms_row: np.ndarray, prior: np.ndarray, lam: float, a_rms2: float
) -> tuple[np.ndarray, np.ndarray]:
    """Append rows sqrt(lam) (x_j - p_j) / s_j: each unknown's relative departure from the prior,
    with s_j its prior mean square (floored at PRIOR_FLOOR a_rms^2) in the unknown's units."""
    s = np.maximum(prior * rms_row, PRIOR_FLOOR * a_rms2) / rms_row
    r = math.sqrt(lam)
    return np.vstack([a, r * np.diag(1.0 / s)]), np.concatenate([rhs, r * prior / s])


def _method(b: Basis, weights: dict[str, float]) -> dict:
    """The fit's record: solver, unknowns, row scaling, weights, where the VPA comes from."""
    return {
        "solver": "scipy.optimize.nnls",
        "unknowns": f"{b.line_hz.size} line mean squares at m x f_b/2 and {b.band_lo_hz.size} flat "
        "one-third-octave floor levels, all >= 0",
        "rows": "relative residuals: each equation divided by its target (a zero VPA target by "
        f"{ZERO_TARGET_FRACTION:g} x the summed VPA targets)",
        "weights": weights,
        "vpa": "hav_sim.frequency.vpa.power_density on the compiled model, Gauss-Legendre "
        f"({QUADRATURE_POINTS} points) over each floor band",
    }


def identify(
    targets: Targets,
    asm: Assembly,
    *,
    weights: dict | None = None,
    prior: tuple[np.ndarray, np.ndarray] | None = None,
    prior_label: str = "none",
    regularization: float = DEFAULT_REGULARIZATION,
) -> Identified:
    """The non-negative handle spectrum that best reproduces a set of overall values.

    Parameters
    ----------
    targets : Targets
        Blow rate, a_rms, a_hw and VPA per substructure (any subset of the model's).
    asm : Assembly
        The handle-driven hand-arm model the VPA values refer to
        (:func:`hav_sim.model.assembly.handle_driven`).
    weights : dict, optional
        Row weights by name (substructures, ``a_rms``, ``a_hw``); default 1 for each
        VPA and 10 for a_rms and a_hw (module docstring).
    prior : (freqs_hz, mean_squares), optional
        A line spectrum whose shape the fit keeps where the targets leave it free;
        None: plain NNLS.
    prior_label : str
        What the prior is, for the record.
    regularization : float
        lambda of the prior rows (ignored without a prior).

    Returns
    -------
    Identified

    Raises
    ------
    HavSimError
        Bad targets or weights, or a target substructure the model lacks.

    Examples
    --------
    >>> from hav_sim.model import assembly
    >>> arm = assembly.handle_driven("bent_arm")
    >>> s = identify(TARGETS["low_speed_78N"], arm)
    >>> abs(s.a_rms / 23.49 - 1) < 0.003, abs(s.a_hw / 4.55 - 1) < 0.003
    (True, True)
    """
    from scipy.optimize import nnls

    from hav_sim.model.assembly import parameter_sources

    all_names = list(asm.annotations.substructures)
    t = check_targets(targets, all_names, asm.name)
    lam = validate.nonnegative("regularization", regularization)
    names = list(t.vpa_mw)
    b = basis(t.blow_rate_hz, t.band_hz)
    a_vpa = design_matrix(b, _vpa_rows(asm, all_names))
    a_lvl = design_matrix(b, _level_rows)
    a = np.vstack([a_vpa[[all_names.index(n) for n in names]], a_lvl])
    want = np.array([*(t.vpa_mw[n] for n in names), t.a_rms**2, t.a_hw**2])
    scale = np.concatenate([np.maximum(want[:-2], ZERO_TARGET_FRACTION * float(sum(t.vpa_mw.values()))), want[-2:]])
    w = _weights(weights, names) / scale
    a_w, rhs = a * w[:, None], want * w
    regularized = prior is not None and lam > 0
    if regularized:
        a_w, rhs = _regularized(b, a_w, rhs, a_lvl[0], project(b, *prior), lam, t.a_rms**2)
    try:
        x, _ = nnls(a_w, rhs, maxiter=100 * b.size)
    except RuntimeError as exc:  # scipy: iteration limit reached
        raise HavSimError(f"identify: the NNLS solver stopped ({exc}); check the targets and weights") from None
    per_sub = a_vpa @ x
    vpa_mw = dict(zip(all_names, per_sub.tolist()))
    vpa_mw["total"] = float(per_sub.sum())
    n_lines = b.line_hz.size
    method = _method(b, dict(zip([*names, "a_rms", "a_hw"], _weights(weights, names).tolist())))
    method.update(prior=prior_label if regularized else "none", regularization=lam if regularized else 0.0)
    model = {"hand_arm": asm.name, "parameters": parameter_sources(asm)}
    return Identified(
        name=t.name,
        blow_rate_hz=t.blow_rate_hz,
        band_hz=tuple(t.band_hz),
        line_hz=b.line_hz,
        line_ms=x[:n_lines],
        band_lo_hz=b.band_lo_hz,
        band_hi_hz=b.band_hi_hz,
        band_centre_hz=b.band_centre_hz,
        floor_psd=x[n_lines:],
        targets=t,
        vpa_mw=vpa_mw,
        model=model,
        method=method,
    )


# --------------------------------------------------------------------------- data files


def document(s: Identified, command: str, date: str, version: str) -> dict:
    """The TOML document of an identified spectrum, with its provenance."""
    t = s.targets
    return {
        "source": {
            "document": SOURCE,
            "tables": t.source,
            "tool": TOOL,
            "note": "identified from published overall values; the measured spectra are not published as data",
        },
        "condition": {"name": s.name, "blow_rate_hz": s.blow_rate_hz, "push_n": t.push_n},
        "inputs": {
            "a_rms_m_s2": t.a_rms,
            "a_hw_m_s2": t.a_hw,
            "band_hz": list(s.band_hz),
            "vpa_mw": dict(t.vpa_mw),
        },
        "model": {"hand_arm": s.model.get("hand_arm"), "parameters": s.model.get("parameters", {})},
        "method": s.method,
        "result": {"a_rms_m_s2": s.a_rms, "a_hw_m_s2": s.a_hw, "vpa_mw": dict(s.vpa_mw)},
        "residuals": {k: {kk: vv for kk, vv in v.items() if vv is not None} for k, v in s.residuals().items()},
        "provenance": {"date": date, "hav_sim_version": version, "command": command},
        "lines": {"frequency_hz": s.line_hz.tolist(), "rms_m_s2": np.sqrt(s.line_ms).tolist()},
        "floor": {
            "centre_hz": s.band_centre_hz.tolist(),
            "lo_hz": s.band_lo_hz.tolist(),
            "hi_hz": s.band_hi_hz.tolist(),
            "psd_m2_s4_hz": s.floor_psd.tolist(),
        },
    }


def _array(doc: dict, table: str, key: str, where: str, size: int | None = None) -> np.ndarray:
    values = doc.get(table, {}).get(key) if isinstance(doc.get(table), dict) else None
    ok = isinstance(values, list) and all(validate.is_real(v) and math.isfinite(v) and v >= 0 for v in values)
    if not ok or (size is not None and len(values) != size):
        what = f"{size} " if size is not None else ""
        raise HavSimError(f"{where}: [{table}].{key} must be a list of {what}finite numbers >= 0")
    return np.array(values, dtype=float)


def from_document(doc: dict, where: str) -> Identified:
    """An :class:`Identified` from its TOML document (:func:`document`)."""
    try:
        cond, inputs = doc["condition"], doc["inputs"]
        t = Targets(
            validate.name(f"{where}: condition.name", cond["name"]),
            cond["blow_rate_hz"],
            inputs["a_rms_m_s2"],
            inputs["a_hw_m_s2"],
            dict(inputs["vpa_mw"]),
            tuple(inputs["band_hz"]),
            doc["source"]["tables"],
            cond.get("push_n"),
        )
        check_targets(t)
        vpa_mw = {k: float(v) for k, v in doc["result"]["vpa_mw"].items()}
    except (KeyError, TypeError, ValueError) as exc:
        raise HavSimError(f"{where}: missing or malformed entry {exc} (allowed: a file written by hav-sim)") from None
    lines = _array(doc, "lines", "frequency_hz", where)
    b = basis(t.blow_rate_hz, t.band_hz)
    if lines.size != b.line_hz.size or not np.allclose(lines, b.line_hz, rtol=1e-12):
        raise HavSimError(f"{where}: [lines].frequency_hz are not the multiples of blow_rate_hz / 2 in band_hz")
    return Identified(
        name=t.name,
        blow_rate_hz=t.blow_rate_hz,
        band_hz=t.band_hz,
        line_hz=b.line_hz,
        line_ms=_array(doc, "lines", "rms_m_s2", where, b.line_hz.size) ** 2,
        band_lo_hz=b.band_lo_hz,
        band_hi_hz=b.band_hi_hz,
        band_centre_hz=b.band_centre_hz,
        floor_psd=_array(doc, "floor", "psd_m2_s4_hz", where, b.band_lo_hz.size),
        targets=t,
        vpa_mw=vpa_mw,
        model=dict(doc.get("model", {})),
        method=dict(doc.get("method", {})),
        provenance=dict(doc.get("provenance", {})),
    )


def load(path: str | Path) -> Identified:
    """An identified spectrum from its TOML file."""
    doc, _ = files.read_toml(path, "spectrum file")
    return from_document(doc, Path(path).name)


def spectra_dir() -> Path:
    """Folder of the shipped identified spectra (``models_mjcf/chipping_hammer/spectra``)."""
    return registry.models_dir().joinpath(*SPECTRA_FOLDER)


def load_identified(condition: str) -> Identified:
    """The shipped identified spectrum of a published condition (:data:`CONDITIONS`).

    Examples
    --------
    >>> s = load_identified("high_speed_78N")
    >>> round(s.a_rms, 1), round(s.a_hw, 2)
    (41.3, 8.86)
    """
    target(condition)
    return load(spectra_dir() / f"{condition}.toml")


def write(s: Identified, path: str | Path, force: bool, command: str, date: str, version: str) -> Path:
    """Write an identified spectrum's TOML file atomically (never over a file without ``force``)."""
    header = f"# Handle-acceleration spectrum identified by hav-sim ({s.name}); regenerate with:\n#   {command}\n"
    return outputs.write_text(path, header + tomli_w.dumps(document(s, command, date, version)), force, "spectrum")


# --------------------------------------------------------------------------- reporting


def summary(s: Identified) -> dict:
    """JSON-serializable result: targets, residuals, the spectrum (lines, floor, bands) and the record."""
    bands = s.third_octave_rms()
    return {
        "condition": s.name,
        "blow_rate_hz": s.blow_rate_hz,
        "band_hz": list(s.band_hz),
        "a_rms_m_s2": s.a_rms,
        "a_hw_m_s2": s.a_hw,
        "vpa_mw": dict(s.vpa_mw),
        "residuals": s.residuals(),
        "model": s.model,
        "method": s.method,
        "lines": {"frequency_hz": s.line_hz.tolist(), "rms_m_s2": np.sqrt(s.line_ms).tolist()},
        "floor": {"centre_hz": s.band_centre_hz.tolist(), "psd_m2_s4_hz": s.floor_psd.tolist()},
        "third_octave": {"nominal_hz": bands["nominal_hz"].tolist(), "rms_m_s2": bands["rms_m_s2"].tolist()},
    }


def text(s: Identified) -> str:
    """A plain-text report: residual table (small shares flagged), then the strongest lines and bands."""
    model = s.model.get("hand_arm", "?")
    files_ = ", ".join(p.get("file", "?") for p in s.model.get("parameters", {}).values()) or "MJCF defaults"
    out = [
        f"{s.name}: blow rate {s.blow_rate_hz:g} Hz, {s.band_hz[0]:g}-{s.band_hz[1]:g} Hz, {model} ({files_}), "
        f"prior {s.method.get('prior', 'none')}",
        f"{'quantity':<10} {'target':>10} {'identified':>11} {'residual':>9} {'share':>7}",
    ]
    for name, r in s.residuals().items():
        share = "" if r["share"] is None else f"{100 * r['share']:6.1f}%"
        small = "  (share < 5 %)" if r["share"] is not None and r["share"] < 0.05 else ""
        out.append(
            f"{name:<10} {r['target']:10.4g} {r['identified']:11.4g} {100 * r['residual']:+8.2f}% {share:>7}{small}"
        )
    strongest = np.argsort(s.line_ms)[::-1][:6]
    out.append("strongest lines (Hz: rms m/s^2): " + ", ".join(
        f"{s.line_hz[i]:g}: {math.sqrt(s.line_ms[i]):.3g}" for i in strongest if s.line_ms[i] > 0
    ))  # fmt: skip
    bands = s.third_octave_rms()
    out.append("one-third-octave rms (nominal Hz: m/s^2): " + ", ".join(
        f"{n:g}: {r:.3g}" for n, r in zip(bands["nominal_hz"], bands["rms_m_s2"]) if r > 0
    ))  # fmt: skip
    return "\n".join(out)
