"""Spectral estimates and the ISO 5349-1 frequency weighting, on plain arrays.

:mod:`hav_sim.spectral.weighting` (W_h, exact in the frequency domain) and
:mod:`hav_sim.spectral.metrics` (H1, coherence, line spectra, band values).
"""

__all__ = [
    "metrics",
    "weighting",
]
