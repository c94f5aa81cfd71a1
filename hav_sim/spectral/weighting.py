"""ISO 5349-1 hand-arm frequency weighting W_h, applied exactly in the frequency domain.

W_h is the product of the band-limiting and the transition filters of ISO 5349-1 /
ISO 8041 in their analogue form. Applying it to spectra (rather than with a bilinear
IIR filter at the sampling rate, which is off by about 1 dB near 1250 Hz at 10 kHz)
keeps weighted values exact.
"""

from __future__ import annotations

import numpy as np

from hav_sim import validate
from hav_sim.errors import HavSimError

F1_HZ = 10**0.8  # high-pass corner, 6.31 Hz
F2_HZ = 10**3.1  # low-pass corner, 1258.9 Hz
F3_HZ = F4_HZ = 100.0 / (2.0 * np.pi)  # transition, 15.915 Hz
Q1 = Q2 = 1.0 / np.sqrt(2.0)
Q4 = 0.64


def w_h(freqs_hz: np.ndarray) -> np.ndarray:
    """Complex W_h weighting at the given frequencies (Hz).

    Parameters
    ----------
    freqs_hz : array_like
        Frequencies, Hz.

    Returns
    -------
    numpy.ndarray
        The complex weighting (dimensionless), shaped like ``freqs_hz``.

    Examples
    --------
    >>> round(float(abs(w_h(79.577))), 4)
    0.202
    """
    s = 2j * np.pi * np.asarray(freqs_hz, dtype=float)
    w1, w2, w3, w4 = (2.0 * np.pi * f for f in (F1_HZ, F2_HZ, F3_HZ, F4_HZ))
    high = s**2 / (s**2 + w1 / Q1 * s + w1**2)
    low = w2**2 / (s**2 + w2 / Q2 * s + w2**2)
    transition = (1.0 + s / w3) / (1.0 + s / (Q4 * w4) + (s / w4) ** 2)
    return high * low * transition


def a_hw_of_psd(freqs_hz: np.ndarray, psd: np.ndarray) -> float:
    """Weighted rms acceleration a_hw (m/s^2) of a one-sided acceleration PSD.

    Parameters
    ----------
    freqs_hz : ndarray
        Frequency grid, Hz (ascending).
    psd : ndarray
        One-sided acceleration PSD on that grid, (m/s^2)^2/Hz.

    Returns
    -------
    float
        a_hw, m/s^2: the square root of the trapezoidal integral of ``|W_h|^2 psd``.

    Examples
    --------
    >>> f = np.geomspace(2.5, 2500.0, 20_001)  # the thesis's constant PSD (flat_psd_for_a_hw)
    >>> round(a_hw_of_psd(f, np.full_like(f, 1.118)), 2)
    5.25
    """
    return float(np.sqrt(np.trapezoid(np.abs(w_h(freqs_hz)) ** 2 * psd, freqs_hz)))


def flat_psd_for_a_hw(a_hw: float, f_lo: float, f_hi: float, points: int = 200_001) -> float:
    """Level G of a flat band [f_lo, f_hi] whose weighted rms is ``a_hw``.

    For a_hw = 5.25 m/s^2 over 2.5-2500 Hz this is G = 1.118 (m/s^2)^2/Hz, the
    thesis's "constant PSD" of Ch. 5 (models_mjcf/README.md).

    Parameters
    ----------
    a_hw : float
        The weighted rms acceleration wanted, m/s^2.
    f_lo, f_hi : float
        The band's edges, Hz.
    points : int, optional
        Points of the geometric grid the weighting is integrated on.

    Returns
    -------
    float
        The flat PSD level G, (m/s^2)^2/Hz.

    Examples
    --------
    >>> round(flat_psd_for_a_hw(5.25, 2.5, 2500.0), 3)
    1.118
    """
    f = np.geomspace(f_lo, f_hi, points)
    return a_hw**2 / float(np.trapezoid(np.abs(w_h(f)) ** 2, f))


def a_hw_of_lines(freqs_hz: np.ndarray, phasors: np.ndarray) -> tuple[float, float]:
    """Unweighted rms and W_h-weighted rms (m/s^2) of a line spectrum of phasors.

    Parameters
    ----------
    freqs_hz : ndarray
        The lines' frequencies, Hz.
    phasors : ndarray
        Their complex amplitudes (peak), m/s^2.

    Returns
    -------
    a_rms : float
        Unweighted rms acceleration, m/s^2.
    a_hw : float
        W_h-weighted rms acceleration, m/s^2.

    Examples
    --------
    >>> a, a_w = a_hw_of_lines(np.array([16.0]), np.array([np.sqrt(2.0)]))
    >>> round(a, 3), round(a_w, 3)
    (1.0, 0.892)
    """
    ms = np.abs(phasors) ** 2 / 2.0
    return float(np.sqrt(ms.sum())), float(np.sqrt((np.abs(w_h(freqs_hz)) ** 2 * ms).sum()))


def vibration_total_value(a_hwx: float, a_hwy: float, a_hwz: float) -> float:
    """ISO 5349-1 vibration total value a_hv = sqrt(a_hwx^2 + a_hwy^2 + a_hwz^2), m/s^2.

    Parameters
    ----------
    a_hwx, a_hwy, a_hwz : float
        The weighted rms accelerations along the three axes, m/s^2.

    Returns
    -------
    float
        a_hv, m/s^2.

    Examples
    --------
    >>> vibration_total_value(3.0, 0.0, 4.0)
    5.0
    """
    return float(np.sqrt(a_hwx**2 + a_hwy**2 + a_hwz**2))


def daily_exposure(tasks: list[tuple[float, float]]) -> float:
    """Daily vibration exposure A(8), m/s^2, from (a_hv in m/s^2, duration in hours) per task.

    A_i(8) = a_hv,i sqrt(T_i / 8 h) and A(8) = sqrt(sum A_i(8)^2) (ISO 5349-1, Eqs. 2-3).

    Parameters
    ----------
    tasks : list of (float, float)
        ``(a_hv, hours)`` per task: the vibration total value, m/s^2, and the daily exposure
        time, h.

    Returns
    -------
    float
        A(8), m/s^2.

    Raises
    ------
    HavSimError
        If there is no task, an a_hv is negative or above :data:`hav_sim.validate.MAX_A_HV_M_S2`,
        a duration is not positive, or the hours add up to more than a day.

    Examples
    --------
    >>> round(daily_exposure([(7.4, 2.5)]), 2)          # ISO 5349-2 worked example
    4.14
    >>> round(daily_exposure([(4.6, 2.0), (6.0, 1.0), (3.6, 2.0)]), 2)
    3.61
    """
    checked = [
        (
            validate.nonnegative(f"tasks[{i}].a_hv", a, "m/s^2", validate.MAX_A_HV_M_S2),
            validate.positive(f"tasks[{i}].hours", h, "h", validate.MAX_EXPOSURE_HOURS),
        )
        for i, (a, h) in enumerate(tasks)
    ]
    if not checked:
        raise HavSimError("tasks: got none (allowed: at least one (a_hv, hours) pair)")
    total = sum(h for _, h in checked)
    if total > validate.MAX_EXPOSURE_HOURS:
        raise HavSimError(
            f"tasks: the hours add up to {total:g} h (allowed: at most {validate.MAX_EXPOSURE_HOURS:g} h in a day)"
        )
    return float(np.sqrt(sum(a**2 * hours / 8.0 for a, hours in checked)))


#: Directive 2002/44/EC, hand-arm vibration: daily exposure action and limit values (m/s^2).
EU_ACTION_VALUE = 2.5
EU_LIMIT_VALUE = 5.0


def eu_verdict(a8: float) -> str:
    """Which side of the 2002/44/EC action (2.5 m/s^2) and limit (5 m/s^2) values A(8) lies.

    Parameters
    ----------
    a8 : float
        The daily exposure A(8), m/s^2.

    Returns
    -------
    str
        The verdict in words.

    Examples
    --------
    >>> eu_verdict(3.61)
    'at or above the exposure action value (2.5 m/s^2), below the limit value'
    """
    if a8 >= EU_LIMIT_VALUE:
        return f"at or above the exposure limit value ({EU_LIMIT_VALUE:g} m/s^2)"
    if a8 >= EU_ACTION_VALUE:
        return f"at or above the exposure action value ({EU_ACTION_VALUE:g} m/s^2), below the limit value"
    return f"below the exposure action value ({EU_ACTION_VALUE:g} m/s^2)"
