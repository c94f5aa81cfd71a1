"""Files in and out: channels, TOML files, safe outputs and MCAP logs.

The lowest room: it knows nothing of models or runs. Every output goes through
:mod:`hav_sim.io.outputs` (locks, atomic replacement, no overwrite without force); every
log through :mod:`hav_sim.io.mcap_log`.
"""

__all__ = [
    "channels",
    "files",
    "mcap_log",
    "outputs",
]
