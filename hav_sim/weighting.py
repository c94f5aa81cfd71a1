"""ISO 5349-1 hand-arm frequency weighting W_h, applied exactly in the frequency domain.

W_h is the product of the band-limiting and the transition filters of ISO 5349-1 /
ISO 8041 in their analogue form. Applying it to spectra (rather than with a bilinear
IIR filter at the sampling rate, which is off by about 1 dB near 1250 Hz at 10 kHz)
keeps weighted values exact.
"""

from __future__ import annotations

import numpy as np

F1_HZ = 10**0.8  # high-pass corner, 6.31 Hz
F2_HZ = 10**3.1  # low-pass corner, 1258.9 Hz
F3_HZ = F4_HZ = 100.0 / (2.0 * np.pi)  # transition, 15.915 Hz
Q1 = Q2 = 1.0 / np.sqrt(2.0)
Q4 = 0.64


def w_h(freqs_hz: np.ndarray) -> np.ndarray:
    """Complex W_h weighting at the given frequencies (Hz).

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
    """
    return float(np.sqrt(np.trapezoid(np.abs(w_h(freqs_hz)) ** 2 * psd, freqs_hz)))


def flat_psd_for_a_hw(a_hw: float, f_lo: float, f_hi: float, points: int = 200_001) -> float:
    """Level G of a flat band [f_lo, f_hi] whose weighted rms is ``a_hw``.

    For a_hw = 5.25 m/s^2 over 2.5-2500 Hz this is G = 1.118 (m/s^2)^2/Hz, the
    thesis's "constant PSD" of Ch. 5 (MODEL_NOTES).
    """
    f = np.geomspace(f_lo, f_hi, points)
    return a_hw**2 / float(np.trapezoid(np.abs(w_h(f)) ** 2, f))
