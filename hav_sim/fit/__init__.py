"""Identification: hand-arm parameters from measured responses, handle spectra from
published overall values, and comparison with the ISO 10068:2012 reference.
"""

__all__ = [
    "identify",
    "iso10068",
    "spectrum_id",
]
