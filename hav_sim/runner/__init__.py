"""The runner: scenario -> assembly -> excitation -> simulation -> MCAP log."""

__all__ = [
    "glove",
    "pipeline",
]
