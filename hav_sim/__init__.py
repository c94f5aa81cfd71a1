"""hav-sim: multibody time- and frequency-domain simulation of the human hand-arm system.

Data flow: scenario -> assembled model (:mod:`hav_sim.assembly`) -> excitation ->
simulation -> log -> analysis (:mod:`hav_sim.linear`, :mod:`hav_sim.modal`,
:mod:`hav_sim.biodynamics`, :mod:`hav_sim.vpa`) -> report (:mod:`hav_sim.cli`).
"""

__version__ = "0.1.0"

from hav_sim.errors import HavSimError  # noqa: E402

__all__ = ["HavSimError", "__version__"]
