"""The model: MJCF files, their ``hav:`` annotations, parameter sets, the assembled
compiled model and its linearization.

The MJCF files and parameter files define the physics; :mod:`hav_sim.model.assembly`
compiles them into one MuJoCo model and :mod:`hav_sim.model.linear` linearizes that same
model for the frequency domain.
"""

__all__ = [
    "annotations",
    "assembly",
    "glove",
    "handle",
    "linear",
    "modal",
    "params",
    "registry",
]
