"""Studies of many runs through the runner: parameter sweeps and the calibration of a
free-running tool to measured handle vibration.
"""

__all__ = [
    "sweep",
    "tool_fit",
]
