"""Frequency-domain results of an assembled model: biodynamic responses, VPA,
sensitivity, and the bare handle on the fixture.
"""

__all__ = [
    "biodynamics",
    "fixture",
    "glove",
    "population",
    "sensitivity",
    "vpa",
]
