"""Analysis of a log and its report: FRFs, VPA in both domains, ISO 5349-1 values,
figures, the Markdown report.

The public names of :mod:`hav_sim.analysis.results` are available here.
"""

from hav_sim.analysis.results import (  # noqa: F401 (the package's public surface)
    DEFAULT_RESOLUTION_HZ,
    DOMAIN_TOLERANCE_PCT,
    ESTIMATORS,
    PERIOD_RTOL,
    RANDOM_KINDS,
    SUBSTRUCTURE_ORDER,
    analyze,
    analyze_triaxial,
    axis_result,
    excitation_period,
    frf_estimates,
)

__all__ = [
    "SUBSTRUCTURE_ORDER",
    "RANDOM_KINDS",
    "DEFAULT_RESOLUTION_HZ",
    "ESTIMATORS",
    "PERIOD_RTOL",
    "excitation_period",
    "frf_estimates",
    "analyze",
    "DOMAIN_TOLERANCE_PCT",
    "analyze_triaxial",
    "axis_result",
    "plots",
    "report",
    "results",
    "spectrum_plots",
]
