"""Scenario files: what to simulate, validated strictly before anything runs.

The public names of :mod:`hav_sim.scenario.schema` are available here;
:mod:`hav_sim.scenario.shipped` finds the shipped example scenarios by name.
"""

from hav_sim.scenario.schema import (  # noqa: F401 (the package's public surface)
    INTEGRATORS,
    DRIVES,
    PRECISIONS,
    COMPRESSIONS,
    ModelConfig,
    ToolConfig,
    SimulationConfig,
    LogConfig,
    Scenario,
    TRIAXIAL_AXES,
    parse,
    load,
)
from hav_sim.scenario import shipped  # noqa: F401

__all__ = [
    "INTEGRATORS",
    "DRIVES",
    "PRECISIONS",
    "COMPRESSIONS",
    "ModelConfig",
    "ToolConfig",
    "SimulationConfig",
    "LogConfig",
    "Scenario",
    "TRIAXIAL_AXES",
    "parse",
    "load",
    "schema",
    "shipped",
]
