"""Studies of many runs through the runner: parameter sweeps, the calibration of a
free-running tool to measured handle vibration, and populations of hand-arm models.
"""

__all__ = [
    "population",
    "sweep",
    "tool_fit",
]
