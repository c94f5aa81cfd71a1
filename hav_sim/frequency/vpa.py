"""Frequency-domain vibration power absorption (VPA) of the linearized model (Ch. 5).

Each damper (a tendon with damping c) dissipates the mean power c <ds/dt^2>; under a
handle acceleration of one-sided PSD G(f) and a stretch response s(f) per unit handle
displacement, the relative velocity per unit acceleration is s / (j w), so (Eq. 5.1)

    P = integral c |s(f)|^2 G(f) / w^2 df.

Substructure values sum their dampers (``hav:substructure`` map; Eq. 5.2). The total
equals the driving-point power integral Re[DPMI] G / w^2 (Eq. 1.3), which the tests check.
Eq. 5.5's 1/B factor is not applied: G is already a density (it would lower every value by a third).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.integrate import quad_vec

from hav_sim.frequency import biodynamics
from hav_sim.model import linear, modal
from hav_sim.model.assembly import Assembly
from hav_sim.errors import HavSimError


def damper_names(asm: Assembly) -> list[str]:
    """All tendons that dissipate (positive damping), in substructure order.

    Parameters
    ----------
    asm : Assembly
        The assembled model; its ``hav:substructure`` map lists the dampers.

    Returns
    -------
    list of str
        The tendon names, each once.
    """
    names = []
    for tendons in asm.annotations.substructures.values():
        names.extend(t for t in tendons if t not in names)
    return names


def _dampers(asm: Assembly) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Damper names, their stretch coefficients (rows) and damping values."""
    names = damper_names(asm)
    coefs = np.array([linear.tendon_coefficients(asm.model, t) for t in names])
    cs = np.array([linear.tendon_stiffness_damping(asm.model, t)[1] for t in names])
    return names, coefs, cs


def _density(q: np.ndarray, grip: int, coefs: np.ndarray, cs: np.ndarray, freqs_hz: np.ndarray) -> np.ndarray:
    """c |s / z_grip|^2 / w^2 per damper (rows) and frequency: power per unit mean-square
    handle acceleration, from coordinate responses q (nf, nv)."""
    s = (q @ coefs.T) / q[:, grip, None]
    return (cs * np.abs(s) ** 2).T / (2 * np.pi * freqs_hz) ** 2


def power_density(asm: Assembly, freqs_hz: np.ndarray, psd, drive: str | None = None) -> dict[str, np.ndarray]:
    """VPA spectral density (W/Hz) of each damper for a handle-acceleration PSD.

    Parameters
    ----------
    asm : Assembly
        The handle-driven assembly (:func:`hav_sim.model.assembly.handle_driven`).
    freqs_hz : ndarray
        Frequencies, Hz, positive.
    psd : ndarray or float
        One-sided handle acceleration PSD at ``freqs_hz``, (m/s^2)^2/Hz. With ``psd = 1``
        the result is the power per unit mean-square handle acceleration (per line).
    drive : str, optional
        For a handle driven along several axes: the handle joint whose acceleration the
        PSD is (the others held; :func:`hav_sim.frequency.biodynamics.respond`).

    Returns
    -------
    dict of str to ndarray
        Damper (tendon) name -> power density, W/Hz, shaped like ``freqs_hz``.

    Raises
    ------
    HavSimError
        As :func:`hav_sim.frequency.biodynamics.respond`: a frequency that is not positive, or
        an unknown ``drive``.
    """
    freqs_hz = np.asarray(freqs_hz, dtype=float)
    names, coefs, cs = _dampers(asm)
    if freqs_hz.size == 0:
        return {t: np.zeros(0) for t in names}
    r = biodynamics.respond(asm, freqs_hz, drive)
    dens = _density(r.q, r.lin.dof_names.index(r.grip), coefs, cs, freqs_hz) * psd
    return dict(zip(names, dens))


def by_substructure(asm: Assembly, per_damper: dict[str, float]) -> dict[str, float]:
    """Sum damper values into the model's substructures, plus ``total``.

    Parameters
    ----------
    asm : Assembly
        The assembled model; its ``hav:substructure`` map groups the dampers.
    per_damper : dict of str to float
        A value per damper (a power, W), keyed by tendon name.

    Returns
    -------
    dict of str to float
        Substructure name -> the sum of its dampers' values, and ``total`` over all dampers.
    """
    out = {name: sum(per_damper[t] for t in tendons) for name, tendons in asm.annotations.substructures.items()}
    out["total"] = sum(per_damper.values())
    return out


def absorbed_power(
    asm: Assembly, psd: Callable[[np.ndarray], np.ndarray], f_lo: float, f_hi: float, epsrel: float = 1e-9
) -> dict[str, float]:
    """Mean absorbed power (W) per damper over a band, by adaptive quadrature.

    Parameters
    ----------
    asm : Assembly
        The handle-driven assembly (:func:`hav_sim.model.assembly.handle_driven`).
    psd : callable
        ``psd(f_hz) -> (m/s^2)^2/Hz``, the one-sided handle acceleration PSD.
    f_lo, f_hi : float
        Integration band, Hz.
    epsrel : float, optional
        Relative tolerance of the quadrature (:func:`scipy.integrate.quad_vec`) on each
        stretch of the band between natural frequencies.

    Returns
    -------
    dict of str to float
        Damper (tendon) name -> mean absorbed power, W.

    Raises
    ------
    HavSimError
        If the band is not 0 < f_lo < f_hi.
    """
    if not 0 < f_lo < f_hi:
        raise HavSimError(f"band: need 0 < f_lo < f_hi, got {f_lo:g}-{f_hi:g} Hz")
    names, coefs, cs = _dampers(asm)
    lin = linear.linearize(asm.model, asm.driven)
    g = lin.dof_names.index(asm.annotations.grip_joint)

    def density(f: float) -> np.ndarray:
        fa = np.array([f])
        return _density(linear.base_motion_response(lin, fa), g, coefs, cs, fa)[:, 0] * psd(fa)[0]

    # Split the band at the natural frequencies so quadrature sees each peak.
    edges = [f_lo] + sorted(m.natural_hz for m in modal.modes(lin) if f_lo < m.natural_hz < f_hi) + [f_hi]
    total = np.zeros(len(names))
    for a, b in zip(edges[:-1], edges[1:]):
        val, _ = quad_vec(density, a, b, epsrel=epsrel, limit=400)
        total += val
    return dict(zip(names, total.tolist()))


def flat_psd(level: float, f_lo: float, f_hi: float) -> Callable[[np.ndarray], np.ndarray]:
    """A flat one-sided PSD of ``level`` (m/s^2)^2/Hz inside [f_lo, f_hi], zero outside.

    Parameters
    ----------
    level : float
        The PSD level, (m/s^2)^2/Hz.
    f_lo, f_hi : float
        The band, Hz, both edges included.

    Returns
    -------
    callable
        ``psd(f) -> ndarray``, the PSD at the frequencies ``f``, Hz.

    Examples
    --------
    >>> flat_psd(1.118, 2.5, 2500.0)(np.array([1.0, 100.0]))
    array([0.   , 1.118])
    """

    def psd(f: np.ndarray) -> np.ndarray:
        f = np.asarray(f, dtype=float)
        return np.where((f >= f_lo) & (f <= f_hi), level, 0.0)

    return psd


def line_power(asm: Assembly, freqs_hz: np.ndarray, phasors: np.ndarray, f_lo: float, f_hi: float) -> dict[str, float]:
    """Mean absorbed power (W) per damper for a handle acceleration given as lines.

    For a periodic handle acceleration sum_k Re(A_k e^{j w_k t}) each line contributes
    its own steady-state power, c |s_k|^2 |A_k|^2 / (2 w_k^2); lines within [f_lo, f_hi]
    are summed (Eq. 5.1 line by line).

    Parameters
    ----------
    asm : Assembly
        The handle-driven assembly (:func:`hav_sim.model.assembly.handle_driven`).
    freqs_hz : ndarray, shape (nf,)
        The lines' frequencies, Hz.
    phasors : ndarray, complex, shape (nf,)
        The handle acceleration's phasors A_k (peak), m/s^2.
    f_lo, f_hi : float
        The band whose lines are summed, Hz, both edges included.

    Returns
    -------
    dict of str to float
        Damper (tendon) name -> mean absorbed power, W.
    """
    freqs_hz = np.asarray(freqs_hz, dtype=float)
    sel = (freqs_hz >= f_lo) & (freqs_hz <= f_hi)
    per_line = power_density(asm, freqs_hz[sel], 1.0)
    ms = np.abs(np.asarray(phasors)[sel]) ** 2 / 2.0
    return {t: float(p @ ms) for t, p in per_line.items()}
